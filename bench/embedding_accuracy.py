"""Accuracy and speed of the automatic skeleton embedding, as a markdown table for the README.

    .venv/bin/python bench/embedding_accuracy.py [--out TABLE.md] [--images docs/images/embedding]

Runs the `sdstylize_embed` tool ($SDSTYLIZE_EMBED, default build/plugin/tools/sdstylize_embed)
on characters with a known skeleton and reports, per character, the mean and largest joint
error in % of the character's height, the template and the cost, and the time. The speed line
is the median of 5 runs on the CGAL Armadillo (26k vertices).

Ground truth:
- procedural characters (`sdstylize.procedural`, exact skeletons) in several poses and
  proportions, generated once into build/embedding_cases/;
- the MakeHuman body of anny (build/samples/anny): its rig's joints mapped to the template's
  meaning, see `anny_truth`.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "build" / "samples"
CASES_DIR = REPO / "build" / "embedding_cases"
sys.path.insert(0, str(REPO / "scripts"))

from sdstylize import geometry, procedural  # noqa: E402

# Pass limits of the issue: mean and largest joint error, in % of the character's height.
MEAN_LIMIT = 3.0
MAX_LIMIT = 8.0


def embed_tool() -> Path:
    return Path(
        os.environ.get("SDSTYLIZE_EMBED", REPO / "build" / "plugin" / "tools" / "sdstylize_embed")
    )


@dataclass(frozen=True)
class Case:
    name: str
    mesh: Path
    template: str
    joints: dict[str, np.ndarray]
    height: float


PROCEDURAL: dict[str, Callable[[], procedural.Character]] = {
    **procedural.STANDARD,
    "humanoid_T_shortlegs": lambda: procedural.humanoid(arms="T", leg_length=0.6),
    "humanoid_down_bighead": lambda: procedural.humanoid(arms="down", head_scale=1.6),
    "humanoid_A_longneck": lambda: procedural.humanoid(arms="A", neck_length=1.8),
    "humanoid_T_longlegs": lambda: procedural.humanoid(arms="T", leg_length=1.6),
    "quadruped_notail": lambda: procedural.quadruped(tail=False),
    "quadruped_longlegs": lambda: procedural.quadruped(leg_length=1.6),
    "quadruped_short": lambda: procedural.quadruped(leg_length=0.8, neck_length=0.7),
}


def procedural_case(name: str) -> Case:
    """The procedural character `name`, written to build/embedding_cases/ on first use."""
    directory = SAMPLES / "procedural" if name in procedural.STANDARD else CASES_DIR
    mesh = directory / f"{name}.ply"
    skeleton = directory / f"{name}.skeleton.json"
    truth = directory / f"{name}.truth.json"
    if not (mesh.is_file() and skeleton.is_file() and truth.is_file()):
        PROCEDURAL[name]().save(directory, name)
    joints = json.loads(skeleton.read_text())["joints"]
    document = json.loads(truth.read_text())
    return Case(
        name,
        mesh,
        document["template"],
        {k: np.array(v) for k, v in joints.items()},
        float(document["height"]),
    )


def _slab_centre(vertices: np.ndarray, height: float, mask: np.ndarray, axis: int) -> float:
    """Middle of the extent along `axis` of the vertices in `mask` within 6 mm of `height`."""
    near = mask & (np.abs(vertices[:, 1] - height) < 0.006)
    values = vertices[near, axis]
    return float((values.min() + values.max()) / 2)


def anny_truth(obj: Path, rig: Path) -> dict[str, np.ndarray]:
    """anny's skeleton in the template's meaning.

    The rig (MakeHuman's, as anny ships it) gives joints as "default_position"s in MakeHuman's
    Z-up frame; the OBJ is Y-up, so a rig point (x, y, z) is (x, z, -y) in the mesh. (Its
    VERTEX/MEAN/CUBE strategies name vertices of MakeHuman's full base mesh with its helper
    geometry, 19158 vertices, not of this retopologized 12272-vertex body, so the positions are
    the usable data; they lie within about a centimetre of the matching surface points.)
    Mapping, joint by joint (.L is the character's left, +X; the body faces +Z):
    - hip, knee, ankle, shoulder, elbow, wrist: the heads of upperleg01, lowerleg01, foot,
      upperarm01, lowerarm01, wrist;
    - hand: the tail of finger3-3, the tip of the middle finger;
    - pelvis: midway between the hips ("between the hip joints");
    - neck: at the height of the rig's neck joint (the head of neck01, at the base of the neck),
      centred front to back in the neck;
    - head: at chin level (the lowest point of the chin on the mid-plane), on the neck's axis
      (the line through the centres of the neck's horizontal slices at the neck joint's height
      and just under the chin);
    - head_top: the tail of the rig's head bone, at the crown;
    - spine: halfway up from the pelvis to the neck, centred front to back in the torso (the
      rig's spine joints are the vertebrae, at the back);
    - toe: the foot has no toe joints in this topology; its tip is the foot's front-most vertex,
      and the joint the centre of the foot's slice 1.5 cm behind it (the end cap's centre, like
      the procedural characters' toes).
    """
    vertices, _ = geometry.read_obj(obj)
    bones = json.loads(rig.read_text())

    def point(bone: str, end: str) -> np.ndarray:
        x, y, z = bones[bone][end]["default_position"]
        return np.array([x, z, -y])

    j: dict[str, np.ndarray] = {}
    for side, s in (("l", "L"), ("r", "R")):
        j[f"{side}_hip"] = point(f"upperleg01.{s}", "head")
        j[f"{side}_knee"] = point(f"lowerleg01.{s}", "head")
        j[f"{side}_ankle"] = point(f"foot.{s}", "head")
        j[f"{side}_shoulder"] = point(f"upperarm01.{s}", "head")
        j[f"{side}_elbow"] = point(f"lowerarm01.{s}", "head")
        j[f"{side}_wrist"] = point(f"wrist.{s}", "head")
        j[f"{side}_hand"] = point(f"finger3-3.{s}", "tail")
        foot = (np.sign(vertices[:, 0]) == (1 if side == "l" else -1)) & (
            vertices[:, 1] < j[f"{side}_ankle"][1]
        )
        tip = vertices[foot][np.argmax(vertices[foot, 2])]
        behind = foot & (np.abs(vertices[:, 2] - (tip[2] - 0.015)) < 0.004)
        low, high = vertices[behind].min(axis=0), vertices[behind].max(axis=0)
        j[f"{side}_toe"] = np.array(
            [(low[0] + high[0]) / 2, (low[1] + high[1]) / 2, tip[2] - 0.015]
        )
    j["pelvis"] = (j["l_hip"] + j["r_hip"]) / 2
    j["head_top"] = point("head", "tail")

    middle = np.abs(vertices[:, 0]) < 0.06
    neck_y = point("neck01", "head")[1]
    face = middle & (np.abs(vertices[:, 0]) < 0.015) & (vertices[:, 2] > 0.06)
    face &= (vertices[:, 1] > neck_y) & (vertices[:, 1] < point("head", "head")[1] + 0.02)
    chin_y = float(vertices[face, 1].min())
    upper = chin_y - 0.012
    z_low = _slab_centre(vertices, neck_y, middle, 2)
    z_high = _slab_centre(vertices, upper, middle, 2)
    j["neck"] = np.array([0.0, neck_y, z_low])
    z_chin = z_low + (z_high - z_low) * (chin_y - neck_y) / (upper - neck_y)
    j["head"] = np.array([0.0, chin_y, z_chin])
    spine_y = (j["pelvis"][1] + neck_y) / 2
    j["spine"] = np.array([0.0, spine_y, _slab_centre(vertices, spine_y, middle, 2)])
    return j


def anny_case() -> Case:
    obj, rig = SAMPLES / "anny" / "notoes.obj", SAMPLES / "anny" / "rig.default.json"
    vertices, _ = geometry.read_obj(obj)
    height = float(vertices[:, 1].max() - vertices[:, 1].min())
    return Case("anny", obj, "biped", anny_truth(obj, rig), height)


def all_cases() -> list[Case]:
    return [procedural_case(name) for name in PROCEDURAL] + [anny_case()]


def run_tool(mesh: Path, *extra: str) -> tuple[dict, dict]:
    """Runs the embedding tool on `mesh`: (its report, the skeleton document)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "skeleton.json"
        done = subprocess.run(
            [str(embed_tool()), str(mesh), "--out", str(out), *extra],
            capture_output=True,
            text=True,
            check=False,
        )
        if done.returncode != 0:
            raise RuntimeError(f"sdstylize_embed failed on {mesh}: {done.stderr.strip()}")
        return json.loads(done.stdout), json.loads(out.read_text())


def joint_errors(case: Case, skeleton: dict) -> dict[str, float]:
    """Distance of every joint to its truth, in % of the character's height."""
    found = skeleton["joints"]
    return {
        name: float(100 * np.linalg.norm(np.array(found[name]) - truth) / case.height)
        for name, truth in case.joints.items()
    }


def evaluate(case: Case) -> dict:
    report, skeleton = run_tool(case.mesh)
    errors = joint_errors(case, skeleton) if skeleton["template"] == case.template else {}
    return {
        "case": case.name,
        "template": skeleton["template"],
        "expected": case.template,
        "cost": report["cost"],
        "seconds": report["timings"]["total"],
        "mean": float(np.mean(list(errors.values()))) if errors else float("inf"),
        "max": float(max(errors.values())) if errors else float("inf"),
        "worst": max(errors, key=errors.get) if errors else "",
        "errors": errors,
        "report": report,
    }


def table(rows: list[dict], speed: dict) -> str:
    lines = [
        "| character | template | cost | mean error | max error (joint) | time |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['case']} | {r['template']} | {r['cost']:.2f} | {r['mean']:.2f}% | "
            f"{r['max']:.2f}% ({r['worst']}) | {r['seconds']:.2f} s |"
        )
    lines += [
        "",
        f"Errors in % of the character's height; limits {MEAN_LIMIT}% mean, {MAX_LIMIT}% max.",
        f"Speed: {speed['mesh']} ({speed['vertices']} vertices), median of "
        f"{speed['runs']} runs: {speed['total']:.2f} s (distance field "
        f"{speed['distance_field']:.2f} s, medial graph {speed['medial_graph']:.2f} s, search "
        f"{speed['search']:.2f} s, placement {speed['placement']:.2f} s).",
    ]
    return "\n".join(lines) + "\n"


def speed(runs: int = 5) -> dict:
    mesh = SAMPLES / "cgal" / "armadillo.off"
    report, _ = run_tool(mesh, "--repeat", str(runs))
    return {"mesh": mesh.name, "vertices": report["vertices"], **report["timings"]}


# The characters drawn by --images, with the template each must get.
OVERLAYS = {
    "armadillo": SAMPLES / "cgal" / "armadillo.off",
    "man": SAMPLES / "cgal" / "man.off",
    "homer": SAMPLES / "cgal" / "homer.off",
    "camel": SAMPLES / "cgal" / "camel.off",
    "cow": SAMPLES / "cgal" / "cow.off",
    "bull": SAMPLES / "cgal" / "bull.off",
    "elephant": SAMPLES / "cgal" / "elephant.off",
    "anny": SAMPLES / "anny" / "notoes.obj",
    "humanoid_T": SAMPLES / "procedural" / "humanoid_T.ply",
    "quadruped": SAMPLES / "procedural" / "quadruped.ply",
}


def overlay(mesh: Path, out: Path) -> dict:
    """Front, side and top views of `mesh` with its embedded skeleton, in the detected axes."""
    import pymeshlab
    from sdstylize import render

    report, skeleton = run_tool(mesh)
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(mesh))
    vertices, faces = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    names = list(skeleton["joints"])
    joints = np.array([skeleton["joints"][n] for n in names])
    bones = [
        (names.index(a), names.index(b)) for a, b in procedural.BONES[skeleton["template"]].values()
    ]
    views = ("front", "side", "top")
    pictures = [
        render.render(
            vertices,
            faces,
            view=view,
            up=report["up"],
            front=report["facing"],
            size=(480, 480),
            skeleton=(joints, np.array(bones)),
        )
        for view in views
    ]
    left = [i for i, n in enumerate(names) if n.startswith("l_")]
    pictures.append(
        render.render(
            vertices,
            faces,
            view="front",
            up=report["up"],
            front=report["facing"],
            size=(480, 480),
            skeleton=(joints[left], np.zeros((0, 2), int)),
            frame=np.vstack([vertices, joints]),
        )
    )
    labels = [
        f"{mesh.stem}: {skeleton['template']}, cost {report['cost']:.2f}, up {report['up']}, "
        f"facing {report['facing']}",
        "side",
        "top",
        "front: the l_ joints only",
    ]
    render.contact_sheet(pictures, labels, out, columns=4)
    return report


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="write the markdown table here too")
    parser.add_argument("--verbose", action="store_true", help="print every joint's error")
    parser.add_argument("--images", type=Path, help="write skeleton overlays of samples here")
    args = parser.parse_args(argv)
    if args.images:
        args.images.mkdir(parents=True, exist_ok=True)
        for name, mesh in OVERLAYS.items():
            report = overlay(mesh, args.images / f"{name}.png")
            print(f"{name}: {report['template']} cost {report['cost']:.2f}", file=sys.stderr)
    rows = [evaluate(case) for case in all_cases()]
    if args.verbose:
        for r in rows:
            worst = sorted(r["errors"].items(), key=lambda kv: -kv[1])[:6]
            print(r["case"], " ".join(f"{k}={v:.1f}" for k, v in worst), file=sys.stderr)
    text = table(rows, speed())
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
