"""Proxy mode: decimation, closest points, displacement transfer, and the error bound."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sdstylize
from sdstylize import decimate, geometry, marks, proxy
from sdstylize.procedural import humanoid


@pytest.fixture(scope="session")
def dense(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 30,000-vertex biped: dense enough that a proxy of 8,000 faces is a real reduction."""
    folder = tmp_path_factory.mktemp("dense")
    humanoid(target_vertices=30000).save(folder, "dense")
    return folder / "dense.ply"


def test_the_proxy_solve_is_within_one_percent_of_the_direct_one(dense: Path) -> None:
    direct = sdstylize.stylize(dense, proxy="off", head_proportion=2.0)
    proxied = sdstylize.stylize(dense, proxy="on", proxy_faces=8000, head_proportion=2.0)
    assert direct.report.mode == "direct" and proxied.report.mode == "proxy"
    assert abs(proxied.report.mesh["solved_faces"] - 8000) <= 80
    a, b = direct.mesh.vertex_matrix(), proxied.mesh.vertex_matrix()
    assert np.array_equal(direct.mesh.face_matrix(), proxied.mesh.face_matrix())
    # Same connectivity: the largest distance between corresponding vertices bounds the
    # Hausdorff distance between the two surfaces.
    bound = np.linalg.norm(a - b, axis=1).max() / geometry.bounding_box_diagonal(a)
    assert bound < 0.01
    assert proxied.report.measured["output"]["height"] == pytest.approx(
        direct.report.measured["output"]["height"], rel=0.01
    )


def test_meshes_of_half_a_million_vertices_use_a_proxy_by_default(
    hero: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert sdstylize.prepare(hero).mode == "direct"
    monkeypatch.setattr(proxy, "AUTO_VERTICES", 1000)
    prepared = sdstylize.prepare(hero, proxy_faces=2000)
    assert prepared.mode == "proxy"
    assert sdstylize.prepare(hero, proxy="off").mode == "direct"


def test_marks_follow_onto_the_proxy(dense: Path) -> None:
    head = marks.BoxMarks((-1.0, 1.45, -1.0), (1.0, 2.0, 1.0))
    prepared = sdstylize.prepare(dense, marks=[head], proxy="on", proxy_faces=8000)
    full_share = prepared.marked.mean()
    proxy_share = prepared.solve_marked.mean()
    assert proxy_share == pytest.approx(full_share, rel=0.2)
    report = prepared.run(stretch_factor=0.5).report
    assert report.marks["solved_faces"] == prepared.solve_marked.sum() > 0


def test_a_translation_of_the_proxy_moves_every_vertex_by_it(dense: Path) -> None:
    prepared = sdstylize.prepare(dense, proxy="off")  # it owns the mesh: keep it
    mesh = prepared.input_mesh
    vertices, faces = mesh.vertex_matrix(), mesh.face_matrix().astype(np.int64)
    stand_in = proxy.Proxy.build(vertices, faces, 4000)
    shift = np.array([0.1, -0.2, 0.3])
    moved = stand_in.carry(vertices, stand_in.vertices + shift)
    assert np.allclose(moved - vertices, shift, atol=1e-12)


def test_located_points_are_the_closest_points_on_the_proxy(dense: Path) -> None:
    prepared = sdstylize.prepare(dense, proxy="off")  # it owns the mesh: keep it
    mesh = prepared.input_mesh
    vertices, faces = mesh.vertex_matrix(), mesh.face_matrix().astype(np.int64)
    low_vertices, low_faces = decimate.simplify(vertices, faces, 2000)
    sample = vertices[::97]
    face, bary = proxy.locate(sample, low_vertices, low_faces)
    assert np.allclose(bary.sum(axis=1), 1.0) and (bary >= -1e-9).all()
    located = np.einsum("vk,vkc->vc", bary, low_vertices[low_faces[face]])
    # Brute force over every proxy face.
    best = np.full(len(sample), np.inf)
    for f in low_faces:
        closest, _ = geometry.closest_points_on_triangles(
            sample, *(np.broadcast_to(low_vertices[i], sample.shape) for i in f)
        )
        best = np.minimum(best, np.linalg.norm(closest - sample, axis=1))
    assert np.allclose(np.linalg.norm(located - sample, axis=1), best, atol=1e-9)


def test_clustering_gives_a_valid_smaller_mesh(dense: Path) -> None:
    prepared = sdstylize.prepare(dense, proxy="off")  # it owns the mesh: keep it
    mesh = prepared.input_mesh
    vertices, faces = mesh.vertex_matrix(), mesh.face_matrix().astype(np.int64)
    low_vertices, low_faces = decimate.cluster(vertices, faces, 2.0)
    assert len(low_faces) < len(faces) / 3
    assert low_faces.min() == 0 and low_faces.max() == len(low_vertices) - 1
    assert (low_faces[:, 0] != low_faces[:, 1]).all() and (low_faces[:, 1] != low_faces[:, 2]).all()
    assert len(np.unique(np.sort(low_faces, axis=1), axis=0)) == len(low_faces)
