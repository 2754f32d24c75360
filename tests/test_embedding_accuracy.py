"""Accuracy of the automatic skeleton embedding on characters with a known skeleton.

Runs the `sdstylize_embed` tool: $SDSTYLIZE_EMBED, by default build/plugin/tools/sdstylize_embed.
The ground truth (procedural characters, anny's MakeHuman rig) is described in
bench/embedding_accuracy.py, which these tests share.
"""

from __future__ import annotations

import json
import struct
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

import embedding_accuracy as ea  # noqa: E402

pytestmark = pytest.mark.skipif(
    not ea.embed_tool().is_file(),
    reason=f"the embedding tool is not built ({ea.embed_tool()}); set SDSTYLIZE_EMBED",
)

MIRRORED = {"l_": "r_", "r_": "l_"}


@cache
def cases() -> dict[str, ea.Case]:
    return {case.name: case for case in ea.all_cases()}


@cache
def result(name: str) -> dict:
    return ea.evaluate(cases()[name])


@pytest.mark.parametrize("name", [*ea.PROCEDURAL, "anny"])
def test_joints_are_within_the_limits(name: str) -> None:
    r = result(name)
    assert r["template"] == r["expected"]
    assert r["report"]["plausible"], r["report"]["cost_terms"]
    assert r["mean"] <= ea.MEAN_LIMIT, r["errors"]
    assert r["max"] <= ea.MAX_LIMIT, f"{r['worst']}: {r['max']:.2f}% of the height"


@pytest.mark.parametrize("name", ["humanoid_A", "humanoid_T", "quadruped", "anny"])
def test_symmetric_characters_get_mirror_symmetric_joints(name: str) -> None:
    r = result(name)
    assert r["report"]["symmetric"]
    _, skeleton = ea.run_tool(cases()[name].mesh)
    joints = {k: np.array(v) for k, v in skeleton["joints"].items()}
    for joint, p in joints.items():
        other = MIRRORED[joint[:2]] + joint[2:] if joint[:2] in MIRRORED else joint
        assert np.allclose(p * [-1, 1, 1], joints[other], atol=1e-9), joint


@pytest.mark.parametrize(
    ("name", "up", "facing"),
    [("humanoid_A", "+Y", "+Z"), ("quadruped", "+Y", "+Z"), ("anny", "+Y", "+Z")],
)
def test_reports_its_axes_and_timings(name: str, up: str, facing: str) -> None:
    report = result(name)["report"]
    assert (report["up"], report["facing"]) == (up, facing)
    assert report["cost"] < report["cost_threshold"]
    assert set(report["timings"]) >= {"distance_field", "medial_graph", "search", "total"}
    assert report["notes"]


# The CGAL characters: template, up axis and facing as they come.
CGAL = [
    ("armadillo", "biped", "+Y", "-Z"),
    ("man", "biped", "+Z", "-Y"),
    ("homer", "biped", "+Y", "+Z"),
    ("camel", "quadruped", "+Y", "+Z"),
    ("cow", "quadruped", "+Y", "+X"),
    ("bull", "quadruped", "+Y", "-X"),
    ("elephant", "quadruped", "+Y", "+X"),
]


@pytest.mark.parametrize(("mesh", "template", "up", "facing"), CGAL)
def test_cgal_characters_get_their_template_and_axes(
    mesh: str, template: str, up: str, facing: str
) -> None:
    report, skeleton = ea.run_tool(ea.SAMPLES / "cgal" / f"{mesh}.off")
    assert (skeleton["template"], report["up"], report["facing"]) == (template, up, facing)
    assert report["plausible"], report["cost_terms"]


AXIS = {"+X": 0, "-X": 0, "+Y": 1, "-Y": 1, "+Z": 2, "-Z": 2}
# Turned so that +Y goes to +Z and +Z to -Y (Z up), or +Y to -X and +X to +Y (X up).
TURNS = {
    "Z up": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "X up": np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]]),
}


def turned_axis(name: str, turn: np.ndarray) -> str:
    v = np.zeros(3)
    v[AXIS[name]] = -1.0 if name[0] == "-" else 1.0
    w = turn @ v
    k = int(np.argmax(np.abs(w)))
    return ("+" if w[k] > 0 else "-") + "XYZ"[k]


@pytest.mark.parametrize("turn", list(TURNS))
@pytest.mark.parametrize(("mesh", "template", "up", "facing"), CGAL)
def test_cgal_characters_keep_their_axes_when_turned(
    tmp_path: Path, mesh: str, template: str, up: str, facing: str, turn: str
) -> None:
    """Turned, a character gets the same template and the turned axes: the bull, whose tail
    and horn once passed for head and tail in Z up, is not back to front."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(ea.SAMPLES / "cgal" / f"{mesh}.off"))
    vertices, faces = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    path = _write(tmp_path / "turned.ply", vertices @ TURNS[turn].T, faces, "ply_float")
    report, skeleton = ea.run_tool(path)
    expected = (template, turned_axis(up, TURNS[turn]), turned_axis(facing, TURNS[turn]))
    assert (skeleton["template"], report["up"], report["facing"]) == expected
    assert report["plausible"], report["cost_terms"]


def test_a_hint_pins_its_joint(tmp_path: Path) -> None:
    case = cases()["humanoid_T"]
    hint = case.joints["l_elbow"] + [0.0, 0.02, 0.0]
    _, skeleton = ea.run_tool(case.mesh, "--pin", "l_elbow=" + ",".join(map(str, hint)))
    assert np.allclose(skeleton["joints"]["l_elbow"], hint)


def _write(path: Path, vertices: np.ndarray, faces: np.ndarray, kind: str) -> Path:
    n, m = len(vertices), len(faces)
    xyz = [" ".join(f"{c:.17g}" for c in v) for v in vertices]
    if kind == "off":
        lines = ["OFF", f"{n} {m} 0", *xyz]
        lines += [f"3 {a} {b} {c}" for a, b, c in faces]
        path.write_text("\n".join(lines) + "\n")
    elif kind == "obj":
        lines = [f"v {v}" for v in xyz]
        lines += [f"f {a + 1}/1 {b + 1}/1 {c + 1}/1" for a, b, c in faces]
        path.write_text("\n".join(lines) + "\n")
    elif kind == "ply_ascii":
        header = (
            f"ply\nformat ascii 1.0\ncomment test\nelement vertex {n}\nproperty double x\n"
            f"property double y\nproperty double z\nproperty uchar red\nelement face {m}\n"
            "property list uchar int vertex_indices\nend_header\n"
        )
        body = [f"{v} 7" for v in xyz] + [f"3 {a} {b} {c}" for a, b, c in faces]
        path.write_text(header + "\n".join(body) + "\n")
    elif kind == "ply_float":
        header = (
            f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\n"
            f"property float y\nproperty float z\nelement face {m}\n"
            "property list uchar uint vertex_indices\nend_header\n"
        )
        data = vertices.astype("<f4").tobytes() + b"".join(
            struct.pack("<BIII", 3, *f) for f in faces
        )
        path.write_bytes(header.encode() + data)
    return path


@pytest.mark.parametrize("kind", ["off", "obj", "ply_ascii", "ply_float"])
def test_reads_every_mesh_format(tmp_path: Path, kind: str) -> None:
    case = cases()["humanoid_A"]
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(case.mesh))
    vertices, faces = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    suffix = {"off": ".off", "obj": ".obj", "ply_ascii": ".ply", "ply_float": ".ply"}[kind]
    path = _write(tmp_path / f"mesh{suffix}", vertices, faces, kind)
    report, skeleton = ea.run_tool(path)
    assert report["vertices"] == len(vertices) and report["faces"] == len(faces)
    errors = ea.joint_errors(case, skeleton)
    assert max(errors.values()) <= ea.MAX_LIMIT, json.dumps(errors)
