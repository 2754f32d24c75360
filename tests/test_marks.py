"""Signature marks from every source, their selection, and their effect through the filter."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import sdstylize
from meshfiles import load
from sdstylize import geometry, marks


@pytest.fixture
def mesh(hero: Path) -> pymeshlab.Mesh:
    return load(hero)


def _inside_all(inside: np.ndarray, faces: np.ndarray) -> np.ndarray:
    return inside[faces].all(axis=1)


def test_a_box_selects_exactly_the_faces_inside_it(mesh: pymeshlab.Mesh) -> None:
    v, f = mesh.vertex_matrix(), mesh.face_matrix()
    box = marks.BoxMarks((-1.0, 1.45, -1.0), (1.0, 2.0, 1.0))  # the head and neck
    marked = box.faces(mesh)
    inside = (v[:, 1] >= 1.45) & (np.abs(v[:, [0, 2]]) <= 1.0).all(axis=1)
    assert np.array_equal(marked, _inside_all(inside, f))
    assert 0 < marked.sum() < len(f) // 4
    # A face with one corner outside is not inside the box.
    straddling = inside[f].any(axis=1) & ~inside[f].all(axis=1)
    assert straddling.any() and not marked[straddling].any()


def test_a_sphere_selects_exactly_the_faces_inside_it(mesh: pymeshlab.Mesh) -> None:
    v, f = mesh.vertex_matrix(), mesh.face_matrix()
    centre, radius = (0.0, 1.7, 0.0), 0.12
    marked = marks.SphereMarks(centre, radius).faces(mesh)
    inside = np.linalg.norm(v - centre, axis=1) <= radius
    assert np.array_equal(marked, _inside_all(inside, f)) and marked.any()


def test_face_index_files_in_text_and_json(mesh: pymeshlab.Mesh, tmp_path: Path) -> None:
    text = tmp_path / "marks.txt"
    text.write_text("# the left hand\n3, 5 7\n\n11 # and one more\n")
    assert np.flatnonzero(marks.FaceIndexMarks.from_file(text).faces(mesh)).tolist() == [
        3,
        5,
        7,
        11,
    ]
    listed = tmp_path / "marks.json"
    listed.write_text(json.dumps([2, 4]))
    assert np.flatnonzero(marks.FaceIndexMarks.from_file(listed).faces(mesh)).tolist() == [2, 4]


def test_bad_face_indices_are_explained(mesh: pymeshlab.Mesh, tmp_path: Path) -> None:
    path = tmp_path / "marks.txt"
    path.write_text(f"1 2 {mesh.face_number()}")
    with pytest.raises(marks.MarksError, match=r"out of range.*1-based"):
        marks.FaceIndexMarks.from_file(path).faces(mesh)
    path.write_text("1 two")
    with pytest.raises(marks.MarksError, match="'two' is not a face index"):
        marks.FaceIndexMarks.from_file(path)
    with pytest.raises(marks.MarksError, match="cannot read"):
        marks.FaceIndexMarks.from_file(tmp_path / "missing.txt")


def _painted(mesh: pymeshlab.Mesh, painted: np.ndarray, *, per_face: bool) -> pymeshlab.Mesh:
    v, f = mesh.vertex_matrix(), mesh.face_matrix()
    red, grey = (1.0, 0.0, 0.0, 1.0), (0.5, 0.5, 0.5, 1.0)
    colors = np.where(painted[:, None], red, grey)
    key = "f_color_matrix" if per_face else "v_color_matrix"
    return pymeshlab.Mesh(v, f, **{key: colors})


def test_painted_vertex_colour_marks_the_faces_painted_all_round(mesh: pymeshlab.Mesh) -> None:
    v, f = mesh.vertex_matrix(), mesh.face_matrix()
    painted = v[:, 0] > 0.3  # the left hand
    marked = marks.ColorMarks((255, 0, 0)).faces(_painted(mesh, painted, per_face=False))
    assert np.array_equal(marked, painted[f].all(axis=1)) and marked.any()


def test_painted_face_colour_marks_those_faces(mesh: pymeshlab.Mesh) -> None:
    f = mesh.face_matrix()
    painted = np.zeros(len(f), dtype=bool)
    painted[::5] = True
    colored = _painted(mesh, painted, per_face=True)
    assert np.array_equal(marks.ColorMarks((255, 0, 0)).faces(colored), painted)
    # Within the tolerance only: a slightly different red still matches, blue does not.
    assert marks.ColorMarks((250, 4, 3)).faces(colored).sum() == painted.sum()
    assert not marks.ColorMarks((0, 0, 255)).faces(colored).any()


def test_colour_marks_need_colours(mesh: pymeshlab.Mesh) -> None:
    with pytest.raises(marks.MarksError, match="nothing is painted"):
        marks.ColorMarks((255, 0, 0)).faces(
            pymeshlab.Mesh(mesh.vertex_matrix(), mesh.face_matrix())
        )


def _pp(path: Path, points: list[tuple[str, tuple[float, float, float], int]]) -> Path:
    rows = "\n".join(
        f' <point x="{x}" y="{y}" z="{z}" active="{active}" name="{name}"/>'
        for name, (x, y, z), active in points
    )
    path.write_text(
        "<!DOCTYPE PickedPoints>\n<PickedPoints>\n <DocumentData>\n"
        '  <DataFileName name="hero.ply"/>\n </DocumentData>\n' + rows + "\n</PickedPoints>\n"
    )
    return path


def test_picked_points_mark_the_faces_within_the_radius(
    mesh: pymeshlab.Mesh, tmp_path: Path
) -> None:
    v, f = mesh.vertex_matrix(), mesh.face_matrix()
    tip = v[np.argmax(v[:, 1])]  # the top of the head
    hand = v[np.argmax(v[:, 0])]
    path = _pp(
        tmp_path / "hero.pp",
        [("top", tuple(tip), 1), ("hand", tuple(hand), 1), ("off", (0.0, 9.0, 0.0), 0)],
    )
    radius = 0.05
    marked = marks.PickedPointsMarks.from_file(path, radius).faces(mesh)
    # Brute force: the exact distance from each point to every face.
    expected = np.zeros(len(f), dtype=bool)
    for point in (tip, hand):
        p = np.broadcast_to(point, (len(f), 3))
        closest, _ = geometry.closest_points_on_triangles(p, v[f[:, 0]], v[f[:, 1]], v[f[:, 2]])
        expected |= np.linalg.norm(closest - p, axis=1) <= radius
    assert np.array_equal(marked, expected)
    assert marked.sum() > 10


def test_a_picked_point_always_marks_its_face(mesh: pymeshlab.Mesh, tmp_path: Path) -> None:
    v = mesh.vertex_matrix()
    path = _pp(tmp_path / "one.pp", [("top", tuple(v[np.argmax(v[:, 1])]), 1)])
    assert marks.PickedPointsMarks.from_file(path, 0.0).faces(mesh).sum() >= 1


def test_picked_points_of_another_mesh_are_refused(mesh: pymeshlab.Mesh, tmp_path: Path) -> None:
    path = _pp(tmp_path / "far.pp", [("moon", (0.0, 50.0, 0.0), 1)])
    with pytest.raises(marks.MarksError, match=r"'moon'.*farther than the radius"):
        marks.PickedPointsMarks.from_file(path).faces(mesh)
    (tmp_path / "bad.pp").write_text("<Other/>")
    with pytest.raises(marks.MarksError, match="not <PickedPoints>"):
        marks.PickedPointsMarks.from_file(tmp_path / "bad.pp")
    empty = _pp(tmp_path / "none.pp", [("off", (0.0, 0.0, 0.0), 0)])
    with pytest.raises(marks.MarksError, match="no active picked point"):
        marks.PickedPointsMarks.from_file(empty)


def test_marks_become_the_selection_the_filter_uses(hero: Path) -> None:
    box = marks.BoxMarks((-1.0, 1.45, -1.0), (1.0, 2.0, 1.0))
    prepared = sdstylize.prepare(hero, marks=[box])
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(prepared.solve_mesh)
    marks.select(meshes, prepared.marked)
    assert np.array_equal(meshes.current_mesh().face_selection_array(), prepared.marked)
    report = prepared.run(stretch_factor=1.0).report
    faces = prepared.input_mesh.face_matrix()
    assert report.marks["faces"] == prepared.marked.sum()
    assert report.marks["marked_vertices"] == len(np.unique(faces[prepared.marked]))


def test_stretching_the_marked_neck_makes_a_taller_character(hero: Path) -> None:
    neck = marks.BoxMarks((-0.2, 1.45, -0.2), (0.2, 1.6, 0.2))
    plain = sdstylize.stylize(hero, head_proportion=2.5).report
    stretched = sdstylize.stylize(hero, marks=[neck], head_proportion=2.5, stretch_factor=1.0)
    assert stretched.report.marks["faces"] > 0
    grown = stretched.report.measured["output"]["height"] / plain.measured["output"]["height"]
    assert grown > 1.02


def test_several_sources_unite(mesh: pymeshlab.Mesh) -> None:
    a = marks.BoxMarks((-1.0, 1.45, -1.0), (1.0, 2.0, 1.0))
    b = marks.SphereMarks((0.0, 0.9, 0.0), 0.1)
    union = marks.marked_faces(mesh, [a, b])
    assert np.array_equal(union, a.faces(mesh) | b.faces(mesh))
    indices = np.flatnonzero(union)
    assert np.array_equal(marks.marked_faces(mesh, indices), union)
    with pytest.raises(marks.MarksError, match="in \\[0, "):
        marks.marked_faces(mesh, np.array([mesh.face_number()]))
