"""Bad input: a clear error naming the problem and the fix, or a documented robust result; the
mesh in the document is unchanged after any failure, and nothing crashes."""

from __future__ import annotations

import json
import re
import shutil

import fuzz
import numpy as np
import pymeshlab
import pytest
from sdfilter import (
    Character,
    apply,
    arrays,
    cgal,
    mesh_set,
    procedural,
    select_faces,
    stylize,
)


@pytest.fixture
def hero() -> Character:
    return procedural("humanoid_A")


def refused(character: Character, ms: pymeshlab.MeshSet | None = None, **params) -> str:
    """The filter's error message; asserts that the mesh did not change."""
    ms = ms if ms is not None else mesh_set(character)
    before = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException) as error:
        stylize(character, ms, **params)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), before)
    return str(error.value)


@pytest.mark.parametrize(
    ("parameter", "value", "message"),
    [
        ("head_proportion", 7.0, "head_proportion = 7 is outside its range [1.5, 5]"),
        ("head_proportion", 1.0, "head_proportion = 1 is outside its range [1.5, 5]"),
        ("body_to_feet_proportion", 0.1, "body_to_feet_proportion = 0.1 is outside"),
        ("body_to_feet_proportion", 6.0, "(or 0 to keep the input's own ratio)"),
        ("body_width_proportion", 1.5, "body_width_proportion = 1.5 is outside its range"),
        ("stretch_factor", -1.0, "stretch_factor = -1 is outside its range [0, 10]"),
        ("enlarge_factor", 11.0, "enlarge_factor = 11 is outside its range [0, 10]"),
        ("w_smooth", -1.0, "w_smooth = -1 is outside its range"),
        ("w_head_sphere", -0.5, "w_head_sphere = -0.5 is outside its range"),
        ("w_proportion", 0.0, "w_proportion must be positive"),
        ("head_radius", -2.0, "head_radius must be 0 (fit it) or a positive length"),
    ],
)
def test_out_of_range_parameters_are_refused_by_name(hero, parameter, value, message):
    assert message in refused(hero, **{parameter: value})


def broken_skeleton(hero: Character, tmp_path, edit) -> Character:
    data = json.loads(hero.skeleton.read_text())
    edit(data)
    path = tmp_path / "broken.skeleton.json"
    path.write_text(json.dumps(data))
    return Character(hero.mesh, path)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "cannot read the skeleton file"),  # missing
        ("directory", "cannot read the skeleton file"),  # not a file
        ("{ not json", "is not valid JSON"),
        ('{"joints": {"pelvis": [0, 1e400, 0]}}', "number overflow"),
        ("[1, 2, 3]", "must hold a JSON object"),
    ],
)
def test_missing_unreadable_or_invalid_skeleton_files(hero, tmp_path, content, message):
    path = tmp_path / "skeleton.json"
    if content == "directory":
        path.mkdir()
    elif content is not None:
        path.write_text(content)
    ms = mesh_set(hero)
    before = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException, match=re.escape(message)):
        apply(ms, skeleton_file=str(path))
    assert np.array_equal(ms.current_mesh().vertex_matrix(), before)


def test_an_implausible_embedding_is_refused_with_the_fix(hero):
    """No skeleton file and a shape no template fits: stop, and say how to help."""
    ms = mesh_set(hero)
    ms.create_torus(hradius=1.0, vradius=0.3)
    before = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException) as error:
        apply(ms)
    assert "no plausible" in str(error.value)
    assert "skeleton_hints" in str(error.value)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), before)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["joints"].pop("l_knee"), 'joint "l_knee" of the biped template is missing'),
        (lambda d: d["joints"].update(tail=[0, 0, 0]), 'unknown joint "tail"'),
        (lambda d: d["joints"].update(l_knee=[0, "x", 0]), "must be an array of three numbers"),
        (lambda d: d["joints"].update(l_hand=[40, 0, 0]), '"l_hand" at (40, 0, 0) lies far'),
        (lambda d: d.update(format="other"), '"format" must be "sdstylize-skeleton"'),
        (lambda d: d.update(version=2), '"version" must be 1'),
        (lambda d: d.update(template="bird"), 'unknown template "bird"'),
    ],
)
def test_invalid_skeletons_are_named(hero, tmp_path, edit, message):
    broken = broken_skeleton(hero, tmp_path, edit)
    ms = mesh_set(hero)
    before = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException) as error:
        apply(ms, skeleton_file=str(broken.skeleton))
    assert message in str(error.value)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), before)


def test_the_template_must_match_the_skeleton(hero):
    ms = mesh_set(hero)
    with pytest.raises(pymeshlab.PyMeshLabException, match="set template to auto or biped"):
        apply(ms, skeleton_file=str(hero.skeleton), template="quadruped")


def custom(ms: pymeshlab.MeshSet, vertices: np.ndarray, faces: np.ndarray) -> None:
    ms.add_mesh(pymeshlab.Mesh(vertices, faces), "custom")


def test_a_mesh_without_faces_is_refused(hero):
    vertices, _ = arrays(hero)
    ms = mesh_set(hero)
    custom(ms, vertices, np.zeros((0, 3), dtype=np.int32))
    # pymeshlab refuses it before the filter runs (the filter needs faces).
    assert "does not have Any Faces" in refused(hero, ms)


def test_non_finite_coordinates_are_refused(hero):
    vertices, faces = arrays(hero)
    vertices[10] = np.nan
    ms = mesh_set(hero)
    custom(ms, vertices, faces)
    before = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException, match="non-finite"):
        stylize(hero, ms)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), before, equal_nan=True)


def robust_result(ms, hero, problem: str, count: int) -> np.ndarray:
    """A finite, fold-free result that reports the problem it worked around."""
    _, r, out = stylize(hero, ms)
    assert np.isfinite(out).all()
    assert r["inverted_faces"] == 0
    assert r[problem] == count
    return out


def test_non_manifold_edges_give_a_result_and_a_warning(hero):
    vertices, faces = arrays(hero)
    fin = np.vstack([vertices, vertices[faces[0]].mean(axis=0) + [0, 0, 0.05]])
    faces = np.vstack([faces, [faces[0, 0], faces[0, 1], len(vertices)]])
    ms = mesh_set(hero)
    custom(ms, fin, faces)
    robust_result(ms, hero, "non_manifold_edges", 1)


def test_several_components_give_a_result_and_a_warning(hero):
    vertices, faces = arrays(hero)
    head = hero.joints["head_top"] - [0, 0.12, 0]
    eye = pymeshlab.MeshSet()
    eye.create_sphere(radius=0.02, subdiv=2)
    v_eye = eye.current_mesh().vertex_matrix() + head + [0.05, 0, 0.12]
    f_eye = eye.current_mesh().face_matrix() + len(vertices)
    ms = mesh_set(hero)
    custom(ms, np.vstack([vertices, v_eye]), np.vstack([faces, f_eye]))
    out = robust_result(ms, hero, "connected_components", 2)
    # The floating eye follows the head (translated, not scattered).
    moved = out[len(vertices) :] - v_eye
    assert np.ptp(moved, axis=0).max() < 0.2 * np.ptp(v_eye, axis=0).max()


def test_degenerate_faces_give_a_result_and_a_warning(hero):
    vertices, faces = arrays(hero)
    faces = np.vstack([faces, [faces[5, 0], faces[5, 0], faces[5, 1]]])
    ms = mesh_set(hero)
    custom(ms, vertices, faces)
    robust_result(ms, hero, "degenerate_faces", 1)


def test_a_mesh_with_a_hole_gives_a_result_and_a_warning(hero):
    vertices, faces = arrays(hero)
    ms = mesh_set(hero)
    custom(ms, vertices, faces[5:])
    edges = np.sort(np.vstack([faces[5:, [0, 1]], faces[5:, [1, 2]], faces[5:, [2, 0]]]), axis=1)
    _, count = np.unique(edges, axis=0, return_counts=True)
    robust_result(ms, hero, "boundary_edges", int((count == 1).sum()))


def test_stretch_without_selection_is_a_warning_not_an_error(hero):
    _, r, _ = stylize(hero, stretch_factor=1.0)
    assert r["marked_vertices"] == 0
    assert r["emphasis_without_selection"]
    _, r, _ = stylize(hero)
    assert not r["emphasis_without_selection"]


def test_quality_as_importance_needs_quality(hero):
    assert "needs per-vertex quality" in refused(hero, use_quality_as_importance=True)


def test_quality_keeps_the_painted_details(hero):
    """Quality 0 on the head keeps its detail; the rest is smoothed as usual."""
    vertices, _ = arrays(hero)
    ms = mesh_set(hero)
    ms.compute_scalar_by_function_per_vertex(q=f"y > {hero.joints['head'][1]} ? 0 : 1")
    _, _, kept = stylize(hero, ms, use_quality_as_importance=True, w_smooth=1000.0)
    _, _, smoothed = stylize(hero, w_smooth=1000.0)
    head = vertices[:, 1] > hero.joints["head"][1]
    _, _, unsmoothed = stylize(hero, w_smooth=0.0)
    kept_change = np.abs(kept[head] - unsmoothed[head]).max()
    assert kept_change < np.abs(smoothed[head] - unsmoothed[head]).max()
    assert not np.allclose(kept[~head], unsmoothed[~head])


def test_marks_on_deleted_faces_are_ignored(hero, tmp_path):
    """Deleted elements (MeshLab keeps them until compacted) take no part and stay put."""
    _, faces = arrays(hero)
    ms = mesh_set(hero)
    select_faces(ms, np.arange(len(faces)) < 100)
    ms.meshing_remove_selected_faces()
    shutil.copy(hero.skeleton, tmp_path / "s.json")
    _, r, out = stylize(Character(hero.mesh, tmp_path / "s.json"), ms)
    assert r["marked_vertices"] == 0
    assert np.isfinite(out).all()


def test_every_face_doubled_is_the_same_character(hero):
    """Doubled faces (MeshLab users meet them) are one surface: the same automatic skeleton,
    and a finite result with the input's connectivity (the volume test ignores the repeats)."""
    vertices, faces = arrays(hero)
    plain = mesh_set(hero)
    reference = apply(plain)
    for doubled in (np.vstack([faces, faces]), np.vstack([faces, faces[:, ::-1]])):
        ms = mesh_set(hero)
        custom(ms, vertices, doubled)
        report = apply(ms)
        assert report["embedding_cost"] == reference["embedding_cost"]
        out = ms.current_mesh()
        assert np.isfinite(out.vertex_matrix()).all()
        assert np.array_equal(out.face_matrix(), doubled)


def test_a_collapsed_automatic_skeleton_is_refused_in_the_users_terms(hero, tmp_path):
    """Two joints of a bone at the same point (here pinned so; noise on a thin limb did it):
    the message says what happened to the skeleton and how to help, not which bone is short."""
    hints = tmp_path / "hints.pp"
    x, y, z = map(float, hero.joints["r_elbow"])
    rows = "".join(
        f'<point x="{x!r}" y="{y!r}" z="{z!r}" name="{n}" active="1"/>'
        for n in ("r_shoulder", "r_elbow")
    )
    hints.write_text(f"<!DOCTYPE PickedPoints><PickedPoints>{rows}</PickedPoints>")
    ms = mesh_set(hero)
    before = ms.current_mesh().vertex_matrix().copy()
    with pytest.raises(pymeshlab.PyMeshLabException) as error:
        apply(ms, skeleton_hints=str(hints))
    message = str(error.value)
    assert (
        'the automatic skeleton collapsed: joints "r_shoulder" and "r_elbow" of the biped came '
        "out at the same point" in message
    )
    assert "smooth or repair the mesh" in message
    assert "skeleton_hints" in message
    assert np.array_equal(ms.current_mesh().vertex_matrix(), before)


def test_a_noisy_armadillo_keeps_every_bone(tmp_path):
    """1% Gaussian noise (of the height) on the Armadillo once put its elbow on its shoulder
    ("bone r_upper_arm has zero length"): the arm's bend is never its start now."""
    armadillo = cgal("armadillo")
    vertices, faces = arrays(armadillo)
    height = np.ptp(vertices, axis=0).max()
    noisy = vertices + np.random.default_rng(8).normal(0, 0.01 * height, vertices.shape)
    ms = mesh_set(armadillo)
    custom(ms, noisy, faces)
    saved = tmp_path / "noisy.skeleton.json"
    report = apply(ms, save_skeleton_file=str(saved))
    assert report["skeleton_embedded"]
    assert np.isfinite(ms.current_mesh().vertex_matrix()).all()
    joints = json.loads(saved.read_text())["joints"]
    upper_arm = np.linalg.norm(np.subtract(joints["r_elbow"], joints["r_shoulder"]))
    assert upper_arm > 0.05 * height


def test_an_automatic_skeleton_gone_astray_is_refused_in_the_users_terms():
    """2% noise on CGAL's cow (a case of the fuzz corpus) once sent a hip joint far outside the
    mesh, refused as if a skeleton file belonged to another mesh: now it says what happened."""
    cow = cgal("cow")
    vertices, faces = arrays(cow)
    noisy, _, _ = fuzz.mutate(vertices, faces, fuzz.Case("cow", "noise", 2.0))
    ms = mesh_set(cow)
    custom(ms, noisy, faces)
    with pytest.raises(pymeshlab.PyMeshLabException) as error:
        apply(ms)
    message = str(error.value)
    assert 'the automatic skeleton went astray: its joint "l_hip" of the' in message
    assert "came out far outside the mesh" in message
    assert "skeleton_hints" in message
    assert np.array_equal(ms.current_mesh().vertex_matrix(), noisy)
