"""Seams: game and web exports duplicate vertices along UV and hard-normal seams, and STL-like
exports give every face its own three. The filter works on the welded mesh, so a character cut
along seams, or turned into a triangle soup, comes out as the welded character does, every copy
of a vertex at one position, and the input's vertex count, order, faces and attributes kept."""

from __future__ import annotations

import numpy as np
import pymeshlab
import pytest
import sdfilter
import sdstylize


def split_along_charts(vertices, faces, charts: int, seed: int):
    """Cuts the mesh into `charts` face patches (as a UV unwrap does) grown from random seeds:
    each patch gets its own copy of the vertices on its border. The original vertices keep their
    indices (the first patch that uses one keeps it); copies are appended. Returns the new
    vertices, faces and, for each vertex, the original it copies."""
    rng = np.random.default_rng(seed)
    n_faces = len(faces)
    neighbours: dict[tuple[int, int], list[int]] = {}
    for f, face in enumerate(faces):
        for c in range(3):
            neighbours.setdefault(tuple(sorted((face[c], face[(c + 1) % 3]))), []).append(f)
    adjacency = [[] for _ in range(n_faces)]
    for fs in neighbours.values():
        for a in fs:
            adjacency[a] += [b for b in fs if b != a]
    chart = np.full(n_faces, -1)
    frontier = list(rng.choice(n_faces, size=charts, replace=False))
    for c, f in enumerate(frontier):
        chart[f] = c
    while frontier:
        f = frontier.pop(int(rng.integers(len(frontier))))
        for g in adjacency[f]:
            if chart[g] < 0:
                chart[g] = chart[f]
                frontier.append(g)
    owner = np.full(len(vertices), -1)
    copies: dict[tuple[int, int], int] = {}
    new_vertices = list(vertices)
    original = list(range(len(vertices)))
    new_faces = faces.copy()
    for f in range(n_faces):
        for c in range(3):
            v = faces[f, c]
            if owner[v] < 0:
                owner[v] = chart[f]
            if owner[v] == chart[f]:
                continue
            key = (v, chart[f])
            if key not in copies:
                copies[key] = len(new_vertices)
                new_vertices.append(vertices[v])
                original.append(v)
            new_faces[f, c] = copies[key]
    return np.array(new_vertices), new_faces, np.array(original)


def triangle_soup(vertices, faces, seed: int):
    """Every face its own three vertices, in a shuffled order."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(3 * len(faces))
    corners = faces.reshape(-1)
    soup_faces = np.empty(3 * len(faces), dtype=np.int32)
    soup_faces[order] = np.arange(3 * len(faces))
    return vertices[corners[order]], soup_faces.reshape(-1, 3), corners[order]


def run(vertices, faces, **params) -> tuple[np.ndarray, dict]:
    sdstylize.load()
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertices, faces))
    report = sdfilter.apply(ms, **params)
    return ms.current_mesh().vertex_matrix().copy(), report


CASES = ["humanoid_A", "quadruped"]


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("cut", ["charts", "soup"])
def test_seams_and_soups_give_the_welded_result(name, cut):
    character = sdfilter.procedural(name)
    vertices, faces = sdfilter.arrays(character)
    params = {"skeleton_file": str(character.skeleton)}
    welded, _ = run(vertices, faces, **params)
    if cut == "charts":
        split, split_faces, original = split_along_charts(vertices, faces, 12, seed=1)
    else:
        split, split_faces, original = triangle_soup(vertices, faces, seed=2)
    assert len(split) > len(vertices) * (1.05 if cut == "charts" else 5)
    out, report = run(split, split_faces, **params)
    assert report["welded_vertices"] == len(split) - len(vertices)
    assert report["boundary_edges"] == 0 and report["connected_components"] == 1
    height = np.ptp(welded[:, 1])
    # Every copy at its original's output position; the charts keep the welded mesh's order,
    # so they reproduce it bit for bit, the soup (shuffled) to rounding.
    error = np.abs(out - welded[original]).max() / height
    assert error <= (0.0 if cut == "charts" else 1e-12), error


@pytest.mark.parametrize("name", CASES)
def test_copies_of_a_vertex_get_one_output_position_with_the_automatic_skeleton(name):
    vertices, faces = sdfilter.arrays(sdfilter.procedural(name))
    split, split_faces, original = split_along_charts(vertices, faces, 20, seed=3)
    out, report = run(split, split_faces)
    welded, welded_report = run(vertices, faces)
    assert report["skeleton_template"] == welded_report["skeleton_template"]
    assert np.array_equal(out, welded[original])
    groups = {}
    for i, o in enumerate(original):
        groups.setdefault(o, []).append(i)
    assert all((out[g] == out[g[0]]).all() for g in groups.values())


def test_attributes_and_order_survive_a_seam_split_file(tmp_path):
    """As loaded from a file with per-vertex texture coordinates that differ across the seams:
    count, order, faces and texture coordinates are kept; only positions move."""
    vertices, faces = sdfilter.arrays(sdfilter.procedural("humanoid_A"))
    split, split_faces, original = split_along_charts(vertices, faces, 8, seed=4)
    uv = np.random.default_rng(5).random((len(split), 2))
    path = tmp_path / "seams.ply"
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(split, split_faces, v_tex_coords_matrix=uv))
    ms.save_current_mesh(str(path), save_vertex_coord=True, binary=True)
    sdstylize.load()
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    before = ms.current_mesh()
    faces_before = before.face_matrix().copy()
    uv_before = before.vertex_tex_coord_matrix().copy()
    sdfilter.apply(ms)
    after = ms.current_mesh()
    assert after.vertex_number() == len(split)
    assert np.array_equal(after.face_matrix(), faces_before)
    assert np.array_equal(after.vertex_tex_coord_matrix(), uv_before)
    out = after.vertex_matrix()
    assert all(np.array_equal(out[i], out[original == original[i]][0]) for i in range(len(split)))
