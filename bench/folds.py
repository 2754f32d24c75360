"""Folds over the parameters' range: bench/folds.md (part of `make bench`).

    .venv/bin/python bench/folds.py

Two tables of folded faces (sdstylize.quality.inverted_faces, the corpus check's measure) at
each end of each proportion parameter:
- the CGAL samples with their automatic skeletons, with the share of faces crushed to under
  5% of their scaled area at head_proportion 1.5, the low end of the paper's range (where the
  head is biggest and the body smallest);
- every corpus character, with its crushed faces at head_proportion 1.5 too;
and a third of all of them at values inside each range.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab
from sdstylize import FILTER, corpus, load, quality
from sdstylize.meshio import PYMESHLAB_ERRORS

REPO = Path(__file__).resolve().parents[1]
CGAL = REPO / "build" / "samples" / "cgal"
SAMPLES = ("armadillo", "bull", "camel", "cow", "diplodocus", "elephant", "homer", "man")
ENDS = {
    "head_proportion": (1.5, 5.0),
    "body_width_proportion": (0.2, 1.0),
    "body_to_feet_proportion": (0.3, 5.0),
}
MIDDLES = {
    "head_proportion": (1.75, 2.0, 3.0, 4.0),
    "body_width_proportion": (0.4, 0.6),
    "body_to_feet_proportion": (0.6, 1.5, 3.0),
}


def run(path: Path, **params: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Input vertices, output vertices and faces; None if the filter refused."""
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(path))
    before = meshes.current_mesh().vertex_matrix().copy()
    faces = meshes.current_mesh().face_matrix().astype(np.int64)
    try:
        meshes.apply_filter(FILTER, **params)
    except PYMESHLAB_ERRORS:
        return None
    return before, meshes.current_mesh().vertex_matrix().copy(), faces


def main() -> None:
    load()
    ends = [(p, v) for p, values in ENDS.items() for v in values]
    header = " | ".join(f"{p} {v:g}" for p, v in ends)
    lines = [
        "CGAL samples, automatic skeleton, folded faces at each end of each parameter:",
        "",
        f"| mesh | faces | {header} | crushed at head_proportion 1.5 |",
        "|---|" + "---:|" * (len(ends) + 2),
    ]
    for name in SAMPLES:
        cells, crushed, faces = [], "", 0
        for parameter, value in ends:
            result = run(CGAL / f"{name}.off", **{parameter: value})
            if result is None:
                cells.append("refused")
                continue
            faces = len(result[2])
            cells.append(str(quality.inverted_faces(*result)))
            if (parameter, value) == ("head_proportion", 1.5):
                crushed = f"{100 * quality.crushed_share(*result):.2f}%"
        lines.append(f"| {name} | {faces:,} | " + " | ".join(cells) + f" | {crushed} |")
        print(lines[-1], flush=True)
    lines += ["", "Corpus characters, folded faces at each end of each parameter:", ""]
    lines.append(f"| character | {header} | crushed at head_proportion 1.5 |")
    lines.append("|---|" + "---:|" * (len(ends) + 1))
    for character in corpus.CHARACTERS:
        cells, crushed = [], ""
        for parameter, value in ends:
            result = run(corpus.folder() / character.file, **{parameter: value})
            cells.append("refused" if result is None else str(quality.inverted_faces(*result)))
            if result is not None and (parameter, value) == ("head_proportion", 1.5):
                crushed = f"{100 * quality.crushed_share(*result):.2f}%"
        lines.append(f"| {character.name} | " + " | ".join(cells) + f" | {crushed} |")
        print(lines[-1], flush=True)
    lines += ["", "All of them at values inside each range (the corpus' refusal aside):", ""]
    lines.append("| parameter | value | runs | runs that fold | folded faces |")
    lines.append("|---|---:|---:|---:|---:|")
    meshes = [CGAL / f"{name}.off" for name in SAMPLES]
    meshes += [corpus.folder() / character.file for character in corpus.CHARACTERS]
    for parameter, values in MIDDLES.items():
        for value in values:
            folds = []
            for path in meshes:
                result = run(path, **{parameter: value})
                if result is not None:
                    folds.append(quality.inverted_faces(*result))
            folding = sum(1 for f in folds if f)
            lines.append(f"| {parameter} | {value:g} | {len(folds)} | {folding} | {sum(folds)} |")
            print(lines[-1], flush=True)
    out = REPO / "bench" / "folds.md"
    out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
