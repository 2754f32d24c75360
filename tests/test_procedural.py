"""Tests of the procedural characters: topology, symmetry, skeleton, truth, files and speed."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from functools import cache
from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from sdstylize import procedural
from sdstylize.procedural import Character, humanoid, mirror_map, quadruped
from sdstylize.skeleton import BIPED_BONES, QUADRUPED_BONES

# The standard set, plus extreme settings of every factor.
CASES = {
    **procedural.STANDARD,
    "humanoid_bighead_shortneck": lambda: humanoid(arms="down", head_scale=2.0, neck_length=0.5),
    "humanoid_short_longneck": lambda: humanoid(arms="T", leg_length=0.5, neck_length=2.0),
    "quadruped_stub_longlegs": lambda: quadruped(tail=False, leg_length=2.0, neck_length=0.5),
}

BIPED_JOINTS = ["pelvis", "spine", "neck", "head", "head_top"] + [
    f"{s}_{j}"
    for s in "lr"
    for j in ["shoulder", "elbow", "wrist", "hand", "hip", "knee", "ankle", "toe"]
]
QUADRUPED_JOINTS = ["pelvis", "spine", "chest", "head", "snout", "tail_tip"] + [
    f"{s}_{j}"
    for s in "lr"
    for j in [
        "shoulder",
        "elbow",
        "wrist",
        "front_paw",
        "hip",
        "knee",
        "ankle",
        "hind_paw",
    ]
]
SCRIPTS = Path(procedural.__file__).resolve().parents[1]


@cache
def character(name: str) -> Character:
    return CASES[name]()


@pytest.fixture(params=list(CASES))
def case(request: pytest.FixtureRequest) -> Character:
    return character(request.param)


def measures(c: Character) -> dict:
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(c.vertices, c.faces))
    return meshes.get_topological_measures()


def winding_numbers(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Generalized winding numbers (solid angle sums): 1 inside a closed outward mesh, 0 out."""
    triangles = vertices[faces]
    result = []
    for chunk in np.array_split(points, max(1, len(points) // 32)):
        a, b, c = (triangles[None, :, i] - chunk[:, None] for i in range(3))
        la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
        det = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
        dots = (
            la * lb * lc
            + np.einsum("pfi,pfi->pf", a, b) * lc
            + np.einsum("pfi,pfi->pf", b, c) * la
            + np.einsum("pfi,pfi->pf", c, a) * lb
        )
        result.append(np.arctan2(det, dots).sum(axis=1) / (2.0 * np.pi))
    return np.concatenate(result)


def face_areas(c: Character) -> np.ndarray:
    a, b, d = (c.vertices[c.faces[:, i]] for i in range(3))
    return np.linalg.norm(np.cross(b - a, d - a), axis=1) / 2.0


# Topology


def test_mesh_arrays_have_the_promised_types(case: Character) -> None:
    assert case.vertices.dtype == np.float64 and case.vertices.shape[1] == 3
    assert case.faces.dtype == np.int32 and case.faces.shape[1] == 3
    assert np.isfinite(case.vertices).all()
    assert np.array_equal(np.unique(case.faces), np.arange(len(case.vertices)))


def test_every_edge_has_two_faces_of_opposite_orientation(case: Character) -> None:
    directed = np.vstack([case.faces[:, [0, 1]], case.faces[:, [1, 2]], case.faces[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed), "a directed edge repeats"
    undirected, counts = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    assert np.all(counts == 2)
    euler = len(case.vertices) - len(undirected) + len(case.faces)
    assert euler == 2


def test_every_vertex_has_a_single_fan(case: Character) -> None:
    """Around each vertex, face corners chained across shared edges form one cycle."""
    faces = case.faces.astype(np.int64)
    n = len(faces)
    corner_vertex = faces.ravel()
    corner_next = np.roll(faces, -1, axis=1).ravel()
    corner_prev = np.roll(faces, 1, axis=1).ravel()
    key = corner_vertex * len(case.vertices) + corner_next
    order = np.argsort(key)
    wanted = corner_vertex * len(case.vertices) + corner_prev
    successor = order[np.searchsorted(key[order], wanted)]
    assert np.array_equal(key[successor], wanted)
    chain = sp.coo_array((np.ones(3 * n), (np.arange(3 * n), successor)), shape=(3 * n, 3 * n))
    cycles, _ = connected_components(chain, directed=True, connection="weak")
    assert cycles == len(case.vertices)


def test_mesh_is_one_component(case: Character) -> None:
    edges = np.vstack([case.faces[:, [0, 1]], case.faces[:, [1, 2]]])
    n = len(case.vertices)
    graph = sp.coo_array((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    components, _ = connected_components(graph, directed=False)
    assert components == 1


def test_pymeshlab_sees_a_closed_genus_0_manifold(case: Character) -> None:
    m = measures(case)
    assert m["is_mesh_two_manifold"]
    assert m["non_two_manifold_edges"] == 0 and m["non_two_manifold_vertices"] == 0
    assert m["boundary_edges"] == 0 and m["number_holes"] == 0
    assert m["connected_components_number"] == 1
    assert m["genus"] == 0
    assert m["unreferenced_vertices"] == 0
    assert m["vertices_number"] - m["edges_number"] + m["faces_number"] == 2


def test_faces_point_outwards(case: Character) -> None:
    a, b, c = (case.vertices[case.faces[:, i]] for i in range(3))
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    assert volume > 0
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(case.vertices, case.faces))
    assert meshes.get_geometric_measures()["mesh_volume"] == pytest.approx(volume)
    # A point clearly inside (the pelvis) and one clearly outside.
    inside, outside = winding_numbers(
        case.vertices, case.faces, np.array([case.joints["pelvis"], [0.0, -1.0, 0.0]])
    )
    assert inside == pytest.approx(1.0, abs=1e-6) and outside == pytest.approx(0.0, abs=1e-6)


def test_no_degenerate_or_sliver_faces(case: Character) -> None:
    areas = face_areas(case)
    assert areas.min() > 0.01 * areas.mean()


def test_no_self_intersections(case: Character) -> None:
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(case.vertices, case.faces))
    meshes.compute_selection_by_self_intersections_per_face()
    assert meshes.current_mesh().selected_face_number() == 0


# Symmetry


def test_vertices_are_mirror_symmetric_bit_for_bit(case: Character) -> None:
    mirror = mirror_map(case.vertices)
    assert np.array_equal(case.vertices[mirror], case.vertices * [-1.0, 1.0, 1.0])
    assert np.array_equal(mirror[mirror], np.arange(len(mirror)))
    on_seam = mirror == np.arange(len(mirror))
    assert np.all(case.vertices[on_seam, 0] == 0.0) and on_seam.any()


def test_faces_map_to_reversed_faces(case: Character) -> None:
    mirror = mirror_map(case.vertices)

    def canonical(faces: np.ndarray) -> np.ndarray:
        rotations = np.stack([np.roll(faces, -k, axis=1) for k in range(3)])
        first = np.argmin(faces, axis=1)
        rotated = rotations[first, np.arange(len(faces))]
        return rotated[np.lexsort(rotated.T[::-1])]

    assert np.array_equal(canonical(mirror[case.faces][:, ::-1]), canonical(case.faces))


def test_skeleton_is_mirror_symmetric(case: Character) -> None:
    for name, position in case.joints.items():
        if name.startswith(("l_", "r_")):
            other = case.joints[("r_" if name[0] == "l" else "l_") + name[2:]]
            assert np.array_equal(other, position * [-1.0, 1.0, 1.0])
            assert (position[0] > 0) == name.startswith("l_")
        else:
            assert position[0] == 0.0, name
    for bone in case.limb_radius:
        if bone.startswith(("l_", "r_")):
            other = ("r_" if bone[0] == "l" else "l_") + bone[2:]
            assert case.limb_radius[other] == case.limb_radius[bone]


def test_mirror_map_rejects_asymmetric_or_repeated_vertices() -> None:
    vertices = np.array([[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert list(mirror_map(vertices)) == [1, 0, 2]
    perturbed = vertices.copy()
    perturbed[0, 1] = 1e-15
    with pytest.raises(ValueError, match="not exactly mirror-symmetric"):
        mirror_map(perturbed)
    with pytest.raises(ValueError, match="repeat"):
        mirror_map(np.vstack([vertices, vertices[:1]]))


# Skeleton and truth


def test_joint_and_bone_names_follow_the_template(case: Character) -> None:
    expected = BIPED_JOINTS if case.template == "biped" else QUADRUPED_JOINTS
    assert sorted(case.joints) == sorted(expected)
    used = {joint for ends in case.bones.values() for joint in ends}
    assert used == set(case.joints)
    document = case.skeleton_json()
    assert list(document) == ["format", "version", "template", "joints"]
    assert document["format"] == "sdstylize-skeleton" and document["version"] == 1
    assert document["template"] == case.template
    assert document["joints"] == {name: p.tolist() for name, p in case.joints.items()}


def test_bone_lists_match_the_specification() -> None:
    def sided(bones: dict[str, tuple[str, str]]) -> dict[str, tuple[str, str]]:
        return {
            f"{s}_{name}": tuple(j.replace("*", s) for j in ends)
            for s in "lr"
            for name, ends in bones.items()
        }

    assert {
        "spine_lower": ("pelvis", "spine"),
        "spine_upper": ("spine", "neck"),
        "neck": ("neck", "head"),
        "head": ("head", "head_top"),
        **sided(
            {
                "clavicle": ("neck", "*_shoulder"),
                "upper_arm": ("*_shoulder", "*_elbow"),
                "forearm": ("*_elbow", "*_wrist"),
                "hand": ("*_wrist", "*_hand"),
                "hip": ("pelvis", "*_hip"),
                "thigh": ("*_hip", "*_knee"),
                "shin": ("*_knee", "*_ankle"),
                "foot": ("*_ankle", "*_toe"),
            }
        ),
    } == BIPED_BONES
    assert {
        "spine_lower": ("pelvis", "spine"),
        "spine_upper": ("spine", "chest"),
        "neck": ("chest", "head"),
        "head": ("head", "snout"),
        "tail": ("pelvis", "tail_tip"),
        **sided(
            {
                "scapula": ("chest", "*_shoulder"),
                "upper_arm": ("*_shoulder", "*_elbow"),
                "forearm": ("*_elbow", "*_wrist"),
                "front_foot": ("*_wrist", "*_front_paw"),
                "hip": ("pelvis", "*_hip"),
                "thigh": ("*_hip", "*_knee"),
                "shin": ("*_knee", "*_ankle"),
                "hind_foot": ("*_ankle", "*_hind_paw"),
            }
        ),
    } == QUADRUPED_BONES


def test_joints_and_bones_lie_inside_the_mesh(case: Character) -> None:
    t = np.linspace(0.0, 1.0, 9)[:, None]
    points = np.vstack(
        [case.joints[a] + t * (case.joints[b] - case.joints[a]) for a, b in case.bones.values()]
    )
    winding = winding_numbers(case.vertices, case.faces, points)
    assert np.all(winding > 0.999), points[winding <= 0.999]


def test_pelvis_is_between_the_hips(case: Character) -> None:
    hips = (case.joints["l_hip"] + case.joints["r_hip"]) / 2.0
    assert np.array_equal(case.joints["pelvis"], hips)


def test_character_stands_on_the_floor_facing_plus_z(case: Character) -> None:
    assert case.vertices[:, 1].min() == 0.0
    assert case.height == case.vertices[:, 1].max()
    ends = ("ankle", "toe") if case.template == "biped" else ("wrist", "front_paw", "hind_paw")
    feet = np.array([p for name, p in case.joints.items() if name.endswith(ends)])
    grounded = case.vertices[case.vertices[:, 1] < 0.01]
    reach = np.linalg.norm(grounded[:, None] - feet[None], axis=2).min(axis=1)
    assert reach.max() < 0.12, "something other than a foot touches the floor"
    if case.template == "biped":
        assert np.all(case.joints["l_toe"][2] > case.joints["l_ankle"][2])
        assert max(case.joints.values(), key=lambda p: p[1]) is case.joints["head_top"]
    else:
        assert max(case.joints.values(), key=lambda p: p[2]) is case.joints["snout"]
        assert case.joints["tail_tip"][2] < case.joints["pelvis"][2]


def test_standard_proportions() -> None:
    for name in ("humanoid_A", "humanoid_T", "humanoid_down"):
        assert 1.75 < character(name).height < 1.85
    dog = character("quadruped")
    extent = dog.vertices.max(axis=0) - dog.vertices.min(axis=0)
    assert 1.3 < extent[2] < 1.7 and 0.7 < dog.height < 1.1


def test_limb_radius_is_the_measured_midshaft_radius(case: Character) -> None:
    for bone, radius in case.limb_radius.items():
        a, b = (case.joints[j] for j in case.bones[bone])
        length = np.linalg.norm(b - a)
        axis = (b - a) / length
        offset = case.vertices - a
        along = offset @ axis
        across = np.linalg.norm(offset - np.outer(along, axis), axis=1)
        ring = (np.abs(along - length / 2.0) < 0.008) & (across < 1.5 * radius)
        assert ring.sum() >= 6, bone
        assert across[ring] == pytest.approx(radius, rel=5e-3), bone


def test_standard_characters_expose_their_limbs() -> None:
    biped = ["upper_arm", "forearm", "hand", "thigh", "shin"]
    quad = ["forearm", "shin", "hind_foot"]
    for name, limbs, central in [
        ("humanoid_A", biped, ["neck", "spine_lower"]),
        ("humanoid_T", biped, ["neck"]),
        ("humanoid_down", biped, ["neck"]),
        ("quadruped", quad, ["tail", "spine_lower", "spine_upper"]),
        ("quadruped_longneck", quad, ["tail", "neck"]),
    ]:
        expected = {f"{s}_{limb}" for s in "lr" for limb in limbs} | set(central)
        assert expected <= set(character(name).limb_radius), name


def test_head_sphere_truth_matches_the_mesh(case: Character) -> None:
    offset = case.vertices - case.head_center
    distance = np.linalg.norm(offset, axis=1)
    # The crown: within 20 degrees of straight up from the centre, clear of ears and neck.
    crown = (offset[:, 1] > np.cos(np.radians(20.0)) * distance) & (
        distance < 1.5 * case.head_radius
    )
    assert crown.sum() > 10
    assert distance[crown] == pytest.approx(case.head_radius, rel=5e-3)
    if "neck" in case.limb_radius:
        assert case.head_radius > 1.4 * case.limb_radius["neck"]


def test_factors_change_the_body() -> None:
    base, long_legs = character("humanoid_A"), character("humanoid_longlegs")
    assert long_legs.joints["pelvis"][1] > base.joints["pelvis"][1] + 0.2
    big_head = character("humanoid_bighead_shortneck")
    assert big_head.head_radius == pytest.approx(2.0 * base.head_radius)
    neck = np.linalg.norm(base.joints["head"] - base.joints["neck"])
    long_neck = character("humanoid_short_longneck")
    assert np.linalg.norm(long_neck.joints["head"] - long_neck.joints["neck"]) > 1.9 * neck
    arms = {pose: character(f"humanoid_{pose}").joints["l_wrist"][1] for pose in ("T", "A", "down")}
    assert arms["T"] > arms["A"] > arms["down"]
    dog, stub = character("quadruped"), character("quadruped_stub_longlegs")

    def tail(c: Character) -> float:
        return float(np.linalg.norm(c.joints["tail_tip"] - c.joints["pelvis"]))

    assert tail(stub) < 0.6 * tail(dog)


def test_invalid_arguments_are_refused() -> None:
    with pytest.raises(ValueError, match="arms"):
        humanoid(arms="X")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="leg_length"):
        humanoid(leg_length=3.0)
    with pytest.raises(ValueError, match="neck_length"):
        quadruped(neck_length=0.1)
    with pytest.raises(ValueError, match="at least"):
        quadruped(target_vertices=1000)
    with pytest.raises(ValueError, match="positive"):
        humanoid(target_vertices=0)


# Determinism, size and speed


def test_generation_is_deterministic() -> None:
    for make in (humanoid, quadruped):
        first, second = make(), make()
        assert np.array_equal(first.vertices, second.vertices)
        assert np.array_equal(first.faces, second.faces)
        assert first.skeleton_json() == second.skeleton_json()
        assert first.truth_json() == second.truth_json()


def test_vertex_count_follows_the_target(case: Character) -> None:
    assert len(case.vertices) == pytest.approx(8000, rel=0.25)


@pytest.mark.parametrize("make", [humanoid, quadruped])
def test_dense_characters_stay_sound(make) -> None:
    c = make(target_vertices=30000)
    assert len(c.vertices) == pytest.approx(30000, rel=0.25)
    m = measures(c)
    assert m["is_mesh_two_manifold"] and m["boundary_edges"] == 0 and m["genus"] == 0
    assert m["connected_components_number"] == 1
    assert np.array_equal(c.vertices[mirror_map(c.vertices)], c.vertices * [-1.0, 1.0, 1.0])
    assert face_areas(c).min() > 0.01 * face_areas(c).mean()


@pytest.mark.parametrize("make", [humanoid, quadruped])
def test_generation_is_fast(make) -> None:
    start = time.perf_counter()
    make()
    assert time.perf_counter() - start < 3.0


# Files


def test_save_writes_loadable_files(tmp_path: Path) -> None:
    c = character("quadruped")
    c.save(tmp_path / "out", "dog")
    c.save(tmp_path / "out", "dog")
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == ["dog.ply", "dog.skeleton.json", "dog.truth.json"]
    assert all((tmp_path / "out" / name).stat().st_mode & 0o044 == 0o044 for name in names)
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(tmp_path / "out" / "dog.ply"))
    assert np.array_equal(meshes.current_mesh().vertex_matrix(), c.vertices)
    assert np.array_equal(meshes.current_mesh().face_matrix(), c.faces)
    skeleton = json.loads((tmp_path / "out" / "dog.skeleton.json").read_text())
    assert skeleton == c.skeleton_json()
    truth = json.loads((tmp_path / "out" / "dog.truth.json").read_text())
    assert truth["template"] == "quadruped" and truth["head_radius"] == c.head_radius
    assert truth["limb_radius"] == c.limb_radius
    assert truth["head_center"] == c.head_center.tolist() and truth["height"] == c.height
    assert truth["bones"]["l_front_foot"] == ["l_wrist", "l_front_paw"]


def test_cli_writes_the_standard_set(tmp_path: Path) -> None:
    environment = os.environ | {"PYTHONPATH": str(SCRIPTS)}
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "sdstylize.procedural", str(tmp_path)],
        check=True,
        env=environment,
        capture_output=True,
    )
    assert time.perf_counter() - start < 20.0
    expected = {
        f"{name}{suffix}"
        for name in procedural.STANDARD
        for suffix in (".ply", ".skeleton.json", ".truth.json")
    }
    assert {p.name for p in tmp_path.iterdir()} == expected
    assert set(procedural.STANDARD) == {
        "humanoid_A",
        "humanoid_T",
        "humanoid_down",
        "humanoid_longlegs",
        "quadruped",
        "quadruped_longneck",
    }
