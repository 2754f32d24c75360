"""`make demo`: stylize the sample characters into out/ with before/after pictures.

The samples are the ones `make setup` fetched and generated (build/samples): the procedural
humanoid and quadruped with their exact skeletons, CGAL's Armadillo and camel with the
skeletons the project ships (data/skeletons), and CGAL's man, Homer and cow with the skeleton
the filter embeds itself (not the bull: its head bone runs into a horn, see README.md). Each
gets its SD mesh, its report and a before/after picture; out/index.png puts all the pictures
on one sheet.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import render
from .api import stylize

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "build" / "samples"
SKELETONS = REPO / "data" / "skeletons"

# name: (mesh, skeleton, filter parameters)
DEMO = {
    "humanoid": (SAMPLES / "procedural/humanoid_A.ply", None, {}),
    "dog": (SAMPLES / "procedural/quadruped.ply", None, {"head_proportion": 2.2}),
    "armadillo": (SAMPLES / "cgal/armadillo.off", SKELETONS / "armadillo.skeleton.json", {}),
    "camel": (
        SAMPLES / "cgal/camel.off",
        SKELETONS / "camel.skeleton.json",
        {"head_proportion": 3.0},
    ),
    # No skeleton file: embedded automatically.
    "man": (SAMPLES / "cgal/man.off", None, {}),
    "homer": (SAMPLES / "cgal/homer.off", None, {"head_proportion": 2.0}),
    "cow": (SAMPLES / "cgal/cow.off", None, {}),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "out", help="output folder")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    pictures, labels = [], []
    for name, (mesh, skeleton, params) in DEMO.items():
        if not mesh.is_file():
            raise SystemExit(f"{mesh} is missing: run `make setup` first")
        picture = args.out / f"{name}.png"
        out = args.out / f"{name}.ply"
        result = stylize(mesh, out, skeleton=skeleton, picture=picture, **params)
        report = result.report
        report.write(args.out / f"{name}.report.json")
        measured = report.measured["output"]["head_proportion"]
        print(f"{name}: head proportion {measured:.2f} measured on the SD mesh -> {picture}")
        pictures.append(picture)
        labels.append(f"{name} (height / head = {measured:.2f})")
    sheet = render.contact_sheet(pictures, labels, args.out / "index.png", columns=2)
    print(f"all: {sheet}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
