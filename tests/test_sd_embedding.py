"""The filter's automatic skeleton: the default when no skeleton file is given, on characters
as they come (any scale, winding, facing, up axis, several parts, holes), with hints, inspection
layers and the saved skeleton. Accuracy against the procedural characters' exact joints."""

from __future__ import annotations

import json

import numpy as np
import pymeshlab
import pytest
from sdfilter import Character, apply, arrays, cgal, mesh_set, procedural
from test_parts import tube

AXES = ["auto", "+X", "-X", "+Y", "-Y", "+Z", "-Z"]
TEMPLATES = ["auto", "biped", "quadruped"]


def embedded(ms: pymeshlab.MeshSet, tmp_path, **params) -> tuple[dict, dict[str, np.ndarray]]:
    """Runs the filter with no skeleton file; returns the report and the skeleton it used."""
    saved = tmp_path / "embedded.skeleton.json"
    report = apply(ms, save_skeleton_file=str(saved), **params)
    joints = json.loads(saved.read_text())["joints"]
    return report, {name: np.array(p) for name, p in joints.items()}


def joint_errors(found: dict, truth: dict, height: float) -> np.ndarray:
    return np.array([np.linalg.norm(found[n] - truth[n]) for n in truth]) / height


def custom(vertices: np.ndarray, faces: np.ndarray) -> pymeshlab.MeshSet:
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertices, faces), "input")
    return ms


@pytest.mark.parametrize(
    ("name", "template"),
    [("humanoid_A", 1), ("humanoid_T", 1), ("quadruped", 2), ("quadruped_longneck", 2)],
)
def test_the_automatic_skeleton_is_the_default_and_accurate(name, template, tmp_path):
    character = procedural(name)
    ms = mesh_set(character)
    height = np.ptp(ms.current_mesh().vertex_matrix()[:, 1])
    report, found = embedded(ms, tmp_path)
    assert report["skeleton_embedded"]
    assert report["skeleton_template"] == template
    assert AXES[report["up_axis"]] == "+Y"
    assert 0 < report["embedding_cost"] < 0.6
    errors = joint_errors(found, character.joints, height)
    assert errors.mean() <= 0.03, errors.mean()
    assert errors.max() <= 0.08, errors.max()


def rotation(up: str) -> np.ndarray:
    """Maps +Y up (and +Z facing) to the given up axis."""
    if up == "+Z":
        return np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])
    if up == "-Y":
        return np.diag([1.0, -1, -1])
    return np.eye(3)


# name: vertex transform (applied to the truth too), face transform, expected up axis
TRANSFORMS = {
    "millimetres": (lambda v: v * 1000.0, lambda f: f, "+Y"),
    "kilometres": (lambda v: v * 0.001, lambda f: f, "+Y"),
    "inward winding": (lambda v: v, lambda f: f[:, ::-1].copy(), "+Y"),
    "facing -Z": (lambda v: v * [-1.0, 1.0, -1.0], lambda f: f, "+Y"),
    "Z up": (lambda v: v @ rotation("+Z").T, lambda f: f, "+Z"),
    "upside down": (lambda v: v @ rotation("-Y").T, lambda f: f, "-Y"),
}


@pytest.mark.parametrize("transform", list(TRANSFORMS))
@pytest.mark.parametrize("name", ["humanoid_A", "quadruped"])
def test_characters_as_they_come(name, transform, tmp_path):
    character = procedural(name)
    vertices, faces = arrays(character)
    move, rewind, up = TRANSFORMS[transform]
    moved = move(vertices)
    truth = {n: move(p[None])[0] for n, p in character.joints.items()}
    height = np.ptp(vertices[:, 1]) * np.linalg.norm(move(np.array([[0.0, 1.0, 0.0]])))
    ms = custom(moved, rewind(faces))
    report, found = embedded(ms, tmp_path)
    assert AXES[report["up_axis"]] == up
    errors = joint_errors(found, truth, height)
    assert errors.mean() <= 0.03, (errors.mean(), transform)
    assert errors.max() <= 0.08, (errors.max(), transform)
    assert report["inverted_faces"] == 0


def test_several_parts_holes_and_non_manifold_edges(tmp_path):
    hero = procedural("humanoid_A")
    vertices, faces = arrays(hero)
    height = np.ptp(vertices[:, 1])
    ball = pymeshlab.MeshSet()
    ball.create_sphere(radius=0.03, subdiv=2)
    # A floating accessory beside the head, a hole in the back, a fin on the belly.
    prop = ball.current_mesh().vertex_matrix() + hero.joints["head_top"] + [0.25, 0, 0]
    prop_faces = ball.current_mesh().face_matrix() + len(vertices)
    fin_vertex = vertices[faces[100]].mean(axis=0) + [0, 0, 0.02]
    all_vertices = np.vstack([vertices, prop, fin_vertex])
    fin = [faces[100, 0], faces[100, 1], len(all_vertices) - 1]
    all_faces = np.vstack([faces[10:], prop_faces, fin])
    report, found = embedded(custom(all_vertices, all_faces), tmp_path)
    assert report["connected_components"] >= 2
    assert report["non_manifold_edges"] >= 1
    assert report["boundary_edges"] > 0
    errors = joint_errors(found, hero.joints, height)
    assert errors.mean() <= 0.03
    assert errors.max() <= 0.08


@pytest.mark.parametrize("arms", ["A", "down", "T"])
def test_a_staff_held_in_the_hand_is_left_out_of_the_fit(arms, tmp_path):
    """A separate staff through the right hand, from near the ground to above the shoulder, is a
    false limb: the fit of the whole figure costs 1.3 to 1.7 (refused), the fit without it
    (a prop) is the biped's."""
    hero = procedural(f"humanoid_{arms}")
    vertices, faces = arrays(hero)
    height = np.ptp(vertices[:, 1])
    hand = hero.joints["r_hand"]
    staff, staff_faces = tube(hand, 0.03, 1.6)
    report, found = embedded(
        custom(np.vstack([vertices, staff]), np.vstack([faces, staff_faces + len(vertices)])),
        tmp_path,
    )
    assert report["skeleton_template"] == 1
    assert AXES[report["up_axis"]] == "+Y"
    assert report["embedding_cost"] < 0.3
    errors = joint_errors(found, hero.joints, height)
    assert errors.mean() <= 0.03, errors.mean()
    assert errors.max() <= 0.08, errors.max()


def picked_points(path, points: dict[str, np.ndarray]) -> None:
    rows = "".join(
        '<point x="{!r}" y="{!r}" z="{!r}" name="{}" active="1"/>'.format(*map(float, p), n)
        for n, p in points.items()
    )
    path.write_text(f"<!DOCTYPE PickedPoints><PickedPoints>{rows}</PickedPoints>")


def test_hints_pin_their_joints_and_a_complete_set_replaces_the_embedding(tmp_path):
    hero = procedural("humanoid_A")
    pinned = hero.joints["head_top"] + [0.0, -0.01, 0.0]
    hints = tmp_path / "hints.pp"
    picked_points(hints, {"head_top": pinned})
    _, found = embedded(mesh_set(hero), tmp_path, skeleton_hints=str(hints))
    assert np.array_equal(found["head_top"], pinned)
    picked_points(hints, hero.joints)
    _, found = embedded(mesh_set(hero), tmp_path, skeleton_hints=str(hints))
    for name, truth in hero.joints.items():
        assert np.allclose(found[name], truth, atol=1e-12), name


def sd_at_a_glance(report: dict) -> None:
    """Shorter, a relatively bigger head, no folds."""
    assert report["inverted_faces"] == 0
    assert report["measured_height"] < 0.85 * report["input_measured_height"]
    assert report["measured_head_proportion"] < 0.9 * report["input_measured_head_proportion"]


@pytest.mark.parametrize(
    ("name", "template", "rho"),
    [
        ("armadillo", 1, 2.5),
        ("man", 1, 2.5),
        ("homer", 1, 2.0),
        ("camel", 2, 3.0),
        ("cow", 2, 2.5),
        ("bull", 2, 2.5),
        ("elephant", 2, 2.0),
    ],
)
def test_every_cgal_character_comes_out_sd_with_no_skeleton_file(name, template, rho, tmp_path):
    """The issue's seven CGAL characters, as they come: the filter embeds the right template
    plausibly, and the result is shorter with a relatively bigger head and no folds (the
    proportions asked are the demo's)."""
    report, _ = embedded(mesh_set(cgal(name)), tmp_path, head_proportion=rho)
    assert report["skeleton_embedded"]
    assert report["skeleton_template"] == template and report["embedding_cost"] <= 0.6
    sd_at_a_glance(report)


# The Armadillo's ear tips, its highest vertices on either side of its head.
ARMADILLO_EARS = np.array([[-20.3, 97.1, -28.9], [19.9, 96.7, -25.0]])


def test_the_armadillo_s_crown_is_between_its_ears(tmp_path):
    """Its ears are the head's highest branches, so the head chain ends at one: the crown goes
    on the top of the head between them, over the head joint across the shoulders."""
    report, found = embedded(mesh_set(cgal("armadillo")), tmp_path)
    height = report["input_measured_height"]
    crown = found["head_top"]
    middle = ARMADILLO_EARS.mean(axis=0)
    assert abs(crown[0] - middle[0]) < 0.03 * height
    assert np.linalg.norm(ARMADILLO_EARS - crown, axis=1).min() > 0.1 * height
    assert crown[1] > found["head"][1] + 0.1 * height


# CGAL's bull, picked on its surface: the muzzle's tip and the two horn tips.
BULL_MUZZLE = np.array([-0.335, 0.071, 0.316])
BULL_HORNS = np.array([[-0.485, 0.267, 0.286], [-0.214, 0.261, 0.39]])


def test_the_bull_embeds_by_itself_with_its_snout_on_the_muzzle(tmp_path):
    """The charging bull's head is lowered under its horns and turned aside: the horns are the
    longest branches off the head, the muzzle a short thick one. The snout goes on the muzzle,
    the head joint behind it in the skull (above the muzzle, not at a horn), and the SD result
    reads as SD."""
    ms = mesh_set(cgal("bull"))
    report, found = embedded(ms, tmp_path, head_proportion=2.5)
    assert report["skeleton_template"] == 2 and report["embedding_cost"] <= 0.6
    height = report["input_measured_height"]
    assert np.linalg.norm(found["snout"] - BULL_MUZZLE) < 0.08 * height
    for joint in ("snout", "head"):
        assert np.linalg.norm(BULL_HORNS - found[joint], axis=1).min() > 0.15 * height, joint
    assert found["head"][1] > found["snout"][1]
    assert np.linalg.norm(found["head"] - found["snout"]) > 0.1 * height
    sd_at_a_glance(report)


# CGAL's elephant, picked on the mesh: the trunk's tip, and the middle of the body at the
# shoulders and at the hips (it faces +X).
ELEPHANT = {
    "trunk tip": np.array([0.215, 0.459, 0.082]),
    "chest": np.array([0.13, -0.17, -0.07]),
    "pelvis": np.array([-0.11, -0.17, -0.065]),
}


@pytest.mark.parametrize("transform", list(TRANSFORMS))
def test_the_rearing_elephant_embeds_by_itself(transform, tmp_path):
    """The elephant stands on three legs with a foreleg lifted forward, its hind legs spread,
    its trunk raised and curled into a loop and its tail too short to be a branch, in any of the
    orientations and units. The fit puts the snout at the trunk's end, the chest at the
    shoulders and the pelvis at the hips (not back to front), and the SD result reads as SD (the
    elephant's head reaches up its trunk, 2.57 on its input skeleton: hence the lower
    proportion)."""
    move, rewind, up = TRANSFORMS[transform]
    vertices, faces = arrays(cgal("elephant"))
    report, found = embedded(custom(move(vertices), rewind(faces)), tmp_path, head_proportion=2.0)
    assert report["skeleton_template"] == 2 and report["embedding_cost"] <= 0.6
    assert AXES[report["up_axis"]] == up
    height = report["input_measured_height"]
    picked = {n: move(p[None])[0] for n, p in ELEPHANT.items()}
    # The snout is the trunk end's front-most point, a little off its very tip.
    assert np.linalg.norm(found["snout"] - picked["trunk tip"]) < 0.12 * height
    # The hips are where the spread hind legs meet the body (0.24 apart along the body): back
    # to front, each junction would be over a quarter of the height off.
    assert np.linalg.norm(found["chest"] - picked["chest"]) < 0.12 * height
    assert np.linalg.norm(found["pelvis"] - picked["pelvis"]) < 0.12 * height
    # The head joint is at the skull, below the trunk's loop, not up the trunk.
    u = rotation(up)[:, 1]
    assert found["head"] @ u < 0.5 * (found["chest"] + found["snout"]) @ u
    sd_at_a_glance(report)


def test_with_hints_a_costly_fit_is_followed(tmp_path):
    """The user's hints rule: a hand pinned down at the knee makes the fit cost more than a
    plausible one (the hand's chain now reaches the ground), but the filter follows the hint and
    reports the cost instead of refusing."""
    hero = procedural("humanoid_A")
    pinned = hero.joints["l_knee"] + [0.05, 0.0, 0.0]
    hints = tmp_path / "hints.pp"
    picked_points(hints, {"l_hand": pinned})
    report, found = embedded(mesh_set(hero), tmp_path, skeleton_hints=str(hints))
    assert report["embedding_cost"] > 0.6
    assert np.array_equal(found["l_hand"], pinned)


def test_bad_hints_are_refused_by_name(tmp_path):
    hero = procedural("humanoid_A")
    hints = tmp_path / "hints.pp"
    hints.write_text("not xml")
    with pytest.raises(pymeshlab.PyMeshLabException, match="is not XML"):
        apply(mesh_set(hero), skeleton_hints=str(hints))
    picked_points(hints, {"wing": np.zeros(3)})
    with pytest.raises(pymeshlab.PyMeshLabException, match="wing"):
        apply(mesh_set(hero), skeleton_hints=str(hints))


def test_an_explicit_up_axis_and_template(tmp_path):
    hero = procedural("humanoid_A")
    vertices, faces = arrays(hero)
    ms = custom(vertices @ rotation("+Z").T, faces)
    report, _ = embedded(ms, tmp_path, up_axis="+Z", template="biped")
    assert AXES[report["up_axis"]] == "+Z"
    assert TEMPLATES[report["skeleton_template"]] == "biped"


def test_the_saved_skeleton_gives_the_same_result(tmp_path):
    hero = procedural("humanoid_A")
    ms = mesh_set(hero)
    _, _ = embedded(ms, tmp_path)
    automatic = ms.current_mesh().vertex_matrix().copy()
    again = mesh_set(hero)
    apply(again, skeleton_file=str(tmp_path / "embedded.skeleton.json"))
    assert np.array_equal(again.current_mesh().vertex_matrix(), automatic)


def test_inspection_layers_show_skeletons_and_weights():
    hero = procedural("humanoid_A")
    ms = mesh_set(hero)
    vertices = ms.current_mesh().vertex_matrix().copy()
    apply(ms, inspection_layers=True)
    names = {ms.mesh(i).label(): i for i in range(ms.mesh_number())}
    assert set(names) == {
        "humanoid_A.ply",
        "SD skeleton (input)",
        "SD skeleton (target)",
        "SD bone weights",
    }
    for label in ("SD skeleton (input)", "SD skeleton (target)"):
        skeleton = ms.mesh(names[label])
        assert skeleton.vertex_number() == 21  # the biped's joints
        assert skeleton.edge_number() == 20  # and bones
    weights = ms.mesh(names["SD bone weights"])
    assert np.array_equal(weights.vertex_matrix(), vertices)  # a copy of the input
    colors = weights.vertex_color_matrix()
    assert len(np.unique(colors.round(3), axis=0)) > 20  # bones in distinct colours
    # The target skeleton is the SD one: shorter than the input's.
    target = ms.mesh(names["SD skeleton (target)"]).vertex_matrix()
    given = ms.mesh(names["SD skeleton (input)"]).vertex_matrix()
    assert np.ptp(target[:, 1]) < np.ptp(given[:, 1])
    # A re-run (a preview, another proportion) updates the layers instead of adding more.
    ms.set_current_mesh(0)
    apply(ms, inspection_layers=True, head_proportion=3.0)
    assert ms.mesh_number() == 4


def test_a_re_solve_reuses_the_embedding(tmp_path):
    armadillo = Character(procedural("humanoid_A").mesh, procedural("humanoid_A").skeleton)
    ms = mesh_set(armadillo)
    first, _ = embedded(ms, tmp_path)
    assert first["time_embedding"] > 0
    ms.load_new_mesh(str(armadillo.mesh))
    again, _ = embedded(ms, tmp_path, head_proportion=3.0)
    assert again["reused_factorization"]
    assert again["time_embedding"] == 0.0
    assert again["skeleton_embedded"]
