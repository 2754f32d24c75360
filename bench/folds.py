"""Folds over the parameters' range: bench/folds.md (part of `make bench`).

    .venv/bin/python bench/folds.py

Two tables of folded faces (sdstylize.quality.inverted_faces, the corpus check's measure):
- the CGAL samples with their automatic skeletons at head_proportion 1.5, the low end of the
  paper's range, with the share of faces crushed to under 5% of their scaled area;
- every corpus character at each end of each proportion parameter.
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
    lines = [
        "CGAL samples, automatic skeleton, head_proportion 1.5:",
        "",
        "| mesh | faces | folded | crushed |",
        "|---|---:|---:|---:|",
    ]
    for name in SAMPLES:
        result = run(CGAL / f"{name}.off", head_proportion=1.5)
        if result is None:
            lines.append(f"| {name} | | refused | |")
            continue
        before, after, faces = result
        folds = quality.inverted_faces(before, after, faces)
        crushed = quality.crushed_share(before, after, faces)
        lines.append(f"| {name} | {len(faces):,} | {folds} | {100 * crushed:.2f}% |")
        print(lines[-1], flush=True)
    ends = [(p, v) for p, values in ENDS.items() for v in values]
    lines += ["", "Corpus characters, folded faces at each end of each parameter:", ""]
    lines.append("| character | " + " | ".join(f"{p} {v:g}" for p, v in ends) + " |")
    lines.append("|---|" + "---:|" * len(ends))
    for character in corpus.CHARACTERS:
        cells = []
        for parameter, value in ends:
            result = run(corpus.folder() / character.file, **{parameter: value})
            cells.append("refused" if result is None else str(quality.inverted_faces(*result)))
        lines.append(f"| {character.name} | " + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    out = REPO / "bench" / "folds.md"
    out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
