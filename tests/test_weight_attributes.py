"""Bone weights from outside (`use_weight_attributes`): they replace the heat weights.

Per-vertex scalar attributes `bone_weight_<bone>` carry the weights into the filter (a rig's skin
weights, summed per template bone). The numpy oracle (tests/reference_sd.py) takes the same
weights, so the plugin must agree with it to the oracle's tolerance for any valid weights, and
with the heat weights themselves it must reproduce the heat run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import reference_sd as ref
import sdstylize
from test_oracle import TOLERANCE, Character, _character, relative_difference, run_oracle


@pytest.fixture(scope="module")
def hero_character(characters: Path) -> Character:
    return _character(characters, "hero", head_radius=0.14)


def _mesh_set(character: Character, weights: np.ndarray | None, names=None) -> pymeshlab.MeshSet:
    mesh = pymeshlab.Mesh(character.vertices, character.faces)
    if weights is not None:
        names = names or [bone.name for bone in character.skeleton.bones]
        for column, name in enumerate(names):
            mesh.add_vertex_custom_scalar_attribute(
                np.ascontiguousarray(weights[:, column]), f"bone_weight_{name}"
            )
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(mesh)
    return meshes


def _run(character: Character, weights: np.ndarray | None, **params) -> tuple[np.ndarray, dict]:
    sdstylize.load()
    meshes = _mesh_set(character, weights)
    report = meshes.apply_filter(
        sdstylize.FILTER,
        skeleton_file=str(character.skeleton_file),
        use_weight_attributes=weights is not None,
        **params,
    )
    return meshes.current_mesh().vertex_matrix().copy(), report


def test_heat_weights_given_reproduce_the_heat_run(hero_character: Character) -> None:
    heat_out, heat_report = _run(hero_character, None)
    given_out, given_report = _run(hero_character, hero_character.weights)
    assert relative_difference(hero_character, heat_out, given_out) <= TOLERANCE
    assert given_report["inverted_faces"] == heat_report["inverted_faces"]
    # The bone-heat phase is skipped.
    assert given_report["time_weights"] < heat_report["time_weights"]


def test_other_weights_follow_the_oracle(hero_character: Character) -> None:
    """Sharper weights (heat squared, renormalised): the plugin meets the oracle on them, and
    the result differs visibly from the heat run."""
    sharp = hero_character.weights**2
    sharp /= sharp.sum(axis=1, keepdims=True)
    out, report = _run(hero_character, sharp)
    assert report["repaired_faces"] == 0, "the case triggers the fold repair: pick another"
    oracle = ref.stylize(
        hero_character.vertices,
        hero_character.faces,
        hero_character.skeleton,
        np.zeros(len(hero_character.faces), dtype=bool),
        ref.Parameters().as_float32(),
        weights=sharp,
    )
    assert relative_difference(hero_character, out, oracle.vertices) <= TOLERANCE
    heat = run_oracle(hero_character, np.zeros(len(hero_character.faces), dtype=bool))
    assert relative_difference(hero_character, out, heat.vertices) > 100 * TOLERANCE


def test_unnormalised_weights_are_normalised(hero_character: Character) -> None:
    base, _ = _run(hero_character, hero_character.weights)
    scaled, _ = _run(hero_character, hero_character.weights * 3.5)
    assert relative_difference(hero_character, base, scaled) <= 1e-12


def _refused(character: Character, weights, names=None, match: str = "") -> None:
    sdstylize.load()
    meshes = _mesh_set(character, weights, names)
    with pytest.raises(pymeshlab.PyMeshLabException, match=match):
        meshes.apply_filter(
            sdstylize.FILTER,
            skeleton_file=str(character.skeleton_file),
            use_weight_attributes=True,
        )
    np.testing.assert_array_equal(meshes.current_mesh().vertex_matrix(), character.vertices)


def test_bad_weights_are_refused_with_the_mesh_unchanged(hero_character: Character) -> None:
    weights = hero_character.weights.copy()
    negative = weights.copy()
    negative[17, 3] = -0.5
    _refused(
        hero_character,
        negative,
        match="bone_weight_\\w+ of vertex 17 is -0.5: bone weights must be finite",
    )
    empty = weights.copy()
    empty[40] = 0
    _refused(hero_character, empty, match="vertex 40 has no bone weight")
    names = [bone.name for bone in hero_character.skeleton.bones]
    names[0] = "l_tail"
    _refused(hero_character, weights, names, match="bone_weight_l_tail names no bone of the biped")
    _refused(hero_character, None, match="needs per-vertex scalar attributes named bone_weight_")


def test_a_seam_copy_takes_its_first_copys_weights(hero_character: Character) -> None:
    """A vertex split in two (a seam) whose later copy carries other weights: the filter welds
    them and uses the first copy's, so the output is the unsplit mesh's."""
    base, _ = _run(hero_character, hero_character.weights)
    vertices = np.r_[hero_character.vertices, hero_character.vertices[:1]]
    faces = hero_character.faces.copy()
    face = int(np.flatnonzero((faces == 0).any(axis=1))[0])
    faces[face][faces[face] == 0] = len(vertices) - 1
    other = np.zeros((1, hero_character.weights.shape[1]))
    other[0, hero_character.skeleton.head] = 1.0
    seam = Character(
        hero_character.mesh,
        hero_character.skeleton_file,
        vertices,
        faces,
        hero_character.skeleton,
        np.r_[hero_character.weights, other],
        hero_character.marked,
        hero_character.head_radius,
    )
    out, report = _run(seam, seam.weights)
    assert report["welded_vertices"] == 1
    assert relative_difference(hero_character, out[:-1], base) <= 1e-12
    np.testing.assert_array_equal(out[-1], out[0])
