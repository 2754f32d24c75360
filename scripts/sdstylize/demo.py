"""`make demo`: stylize the sample characters into out/ with before/after pictures.

The samples are the ones `make setup` fetched and generated (build/samples): the procedural
humanoid and quadruped with their exact skeletons (the files beside them), and CGAL's Armadillo,
camel, man, Homer, cow, charging bull and rearing elephant with no skeleton file: the filter
embeds one. Each gets its SD mesh, its report and a before/after picture; out/index.png puts all
the pictures on one sheet. The rigged sample (the procedural humanoid as a Mixamo-rigged glTF
with a walk and a wave, sdstylize.rigged) goes through the rig path: out/hero_rigged_sd.glb,
animatable, and out/hero_rigged_sd.walk.png, six frames of its walk above and below the input's."""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

from . import procedural, render, rig, rigged
from .api import stylize

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "build" / "samples"


@dataclass(frozen=True)
class Sample:
    mesh: Path
    skeleton: Path | None = None  # None: the filter embeds one
    params: dict[str, float] = field(default_factory=dict)


DEMO = {
    "humanoid": Sample(SAMPLES / "procedural/humanoid_A.ply"),
    "dog": Sample(SAMPLES / "procedural/quadruped.ply", params={"head_proportion": 2.2}),
    "armadillo": Sample(SAMPLES / "cgal/armadillo.off"),
    "camel": Sample(SAMPLES / "cgal/camel.off", params={"head_proportion": 3.0}),
    "man": Sample(SAMPLES / "cgal/man.off"),
    "homer": Sample(SAMPLES / "cgal/homer.off", params={"head_proportion": 2.0}),
    "cow": Sample(SAMPLES / "cgal/cow.off"),
    "bull": Sample(SAMPLES / "cgal/bull.off"),
    "elephant": Sample(SAMPLES / "cgal/elephant.off", params={"head_proportion": 2.0}),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "out", help="output folder")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    pictures, labels = [], []
    for name, sample in DEMO.items():
        if not sample.mesh.is_file():
            raise SystemExit(f"{sample.mesh} is missing: run `make setup` first")
        picture = args.out / f"{name}.png"
        out = args.out / f"{name}.ply"
        result = stylize(
            sample.mesh,
            out,
            skeleton=sample.skeleton,
            picture=picture,
            **sample.params,
        )
        report = result.report
        report.write(args.out / f"{name}.report.json")
        measured = report.measured["output"]["head_proportion"]
        print(f"{name}: head proportion {measured:.2f} measured on the SD mesh -> {picture}")
        pictures.append(picture)
        labels.append(f"{name} (height / head = {measured:.2f})")
    sheet = render.contact_sheet(pictures, labels, args.out / "index.png", columns=2)
    print(f"all: {sheet}")
    rigged_demo(args.out)
    return 0


def rigged_demo(out: Path) -> Path:
    """The rigged sample through the rig path, and the contact sheet of its walk."""
    source = rigged.export(procedural.humanoid("A"), out / "hero_rigged.glb", "mixamo")
    converted = out / "hero_rigged_sd.glb"
    result = rig.convert(source, converted)
    result.report.write(out / "hero_rigged_sd.report.json")
    sheet = rig.animation_sheet(source, converted, out / "hero_rigged_sd.walk.png")
    print(
        f"rigged: {converted} ({result.report.convention}, {result.report.weights} weights, "
        f"{len(result.report.animations)} animations) -> {sheet}"
    )
    return sheet


if __name__ == "__main__":
    raise SystemExit(main())
