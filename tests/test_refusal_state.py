"""A refusal is never half-applied: after each refusal the filter can give, the document has the
same layers, the same current mesh, the same vertices, faces and selection, and no skeleton
file was written, whatever `inspection_layers` and `save_skeleton_file` asked for."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import sdstylize
from sdfilter import Character, apply, arrays, procedural


@pytest.fixture
def hero() -> Character:
    return procedural("humanoid_A")


def document(ms: pymeshlab.MeshSet) -> dict[str, object]:
    """Everything of the document a filter run may change, as copies."""
    mesh = ms.current_mesh()
    return {
        "layers": ms.mesh_number(),
        "current": ms.current_mesh_id(),
        "vertices": mesh.vertex_matrix().copy(),
        "faces": mesh.face_matrix().copy(),
        "face_selection": mesh.face_selection_array().copy(),
        "vertex_selection": mesh.vertex_selection_array().copy(),
    }


def assert_same(before: dict[str, object], after: dict[str, object]) -> None:
    for key, value in before.items():
        if isinstance(value, np.ndarray):
            assert np.array_equal(value, after[key], equal_nan=True), key
        else:
            assert value == after[key], key


def with_selection(ms: pymeshlab.MeshSet) -> None:
    """Select the upper faces (and their vertices), as a user marks signature features."""
    top = ms.current_mesh().bounding_box().max()[1]
    ms.compute_selection_by_condition_per_vertex(condselect=f"y > {0.8 * top}")
    ms.compute_selection_transfer_vertex_to_face()
    assert ms.current_mesh().selected_face_number() > 0


def torus(ms: pymeshlab.MeshSet) -> None:
    ms.create_torus(hradius=1.0, vradius=0.3)


def nan_vertex(ms: pymeshlab.MeshSet) -> None:
    vertices, faces = ms.current_mesh().vertex_matrix().copy(), ms.current_mesh().face_matrix()
    vertices[10] = np.nan
    ms.add_mesh(pymeshlab.Mesh(vertices, faces), "nan")


def point_cloud(ms: pymeshlab.MeshSet) -> None:
    ms.add_mesh(pymeshlab.Mesh(ms.current_mesh().vertex_matrix()), "points")


REFUSALS = {
    # name: (how the document is prepared, the filter's arguments, a word of the message)
    "parameter out of range": (None, {"head_proportion": 9.0}, "outside its range"),
    "negative weight": (None, {"w_smooth": -1.0}, "w_smooth"),
    "missing skeleton file": (None, {"skeleton_file": "/nonexistent/s.json"}, "skeleton file"),
    "template against the file": (None, {"template": "quadruped", "skeleton": True}, "template"),
    "missing hints file": (None, {"skeleton_hints": "/nonexistent/h.pp"}, "h.pp"),
    "no vertex quality": (None, {"use_quality_as_importance": True}, "quality"),
    "implausible mesh": (torus, {}, "no plausible"),
    "non-finite vertex": (nan_vertex, {"skeleton": True}, "non-finite"),
    "no faces": (point_cloud, {}, "Faces"),
    "unwritable skeleton output": (
        None,
        {"save_skeleton_file": "/nonexistent/out.json", "skeleton": True},
        "out.json",
    ),
}


@pytest.mark.parametrize("inspection_layers", [False, True], ids=["plain", "inspection_layers"])
@pytest.mark.parametrize("refusal", list(REFUSALS))
def test_a_refusal_leaves_the_document_as_it_was(
    hero: Character, tmp_path: Path, refusal: str, inspection_layers: bool
) -> None:
    prepare, kwargs, word = REFUSALS[refusal]
    sdstylize.load()
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(hero.mesh))
    if prepare is not None:
        prepare(ms)
    if refusal != "no faces":  # a point cloud has no faces to select
        with_selection(ms)
    kwargs = dict(kwargs)
    if kwargs.pop("skeleton", False):
        kwargs["skeleton_file"] = str(hero.skeleton)
    saved = tmp_path / "saved.skeleton.json"
    kwargs.setdefault("save_skeleton_file", str(saved))
    before = document(ms)
    with pytest.raises(pymeshlab.PyMeshLabException) as error:
        apply(ms, inspection_layers=inspection_layers, **kwargs)
    assert word in str(error.value)
    assert_same(before, document(ms))
    assert not saved.exists(), "a refused run wrote the skeleton file"


def test_the_same_document_is_changed_by_a_run_that_succeeds(hero: Character, tmp_path) -> None:
    """The comparison sees what a run changes (so the test above can fail)."""
    sdstylize.load()
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(hero.mesh))
    with_selection(ms)
    saved = tmp_path / "saved.skeleton.json"
    before = document(ms)
    apply(ms, inspection_layers=True, save_skeleton_file=str(saved))
    after = document(ms)
    assert after["layers"] == before["layers"] + 3
    ms.set_current_mesh(before["current"])
    after = document(ms)
    assert not np.array_equal(after["vertices"], before["vertices"])
    assert np.array_equal(after["face_selection"], before["face_selection"])
    assert json.loads(saved.read_text())["format"] == "sdstylize-skeleton"
    vertices, _ = arrays(hero)
    assert np.array_equal(vertices, before["vertices"])
