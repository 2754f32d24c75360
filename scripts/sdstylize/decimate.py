"""Decimation for the low-poly look (--target-faces) and for the proxy mode's proxy.

fast-simplification (quadric edge collapse) makes good meshes, but on two million faces it
takes about 9 s here, most of the proxy mode's 10 s budget. Big meshes therefore first go
through a vertex clustering pass in numpy (under a second) to about eight times the target,
and fast-simplification takes it from there; its quadric collapses also clean up most of the
small non-manifold spots that clustering makes.

The decimated mesh is new, so its attributes are carried over from the source: vertex
attributes (colour, texture coordinate, quality) from the nearest source vertex, face
attributes (colour, marks, wedge texture coordinates) from the source face whose centroid is
nearest.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import fast_simplification
import numpy as np
import pymeshlab
from numpy.typing import NDArray

from . import geometry

# Above this many faces, clustering first: fast-simplification's time grows with the input.
_CLUSTER_ABOVE_FACES = 300_000
# Clustering aims at this many times the target face count (at least _CLUSTER_MIN_FACES), so
# that the quadric pass still has room to choose its collapses well.
_CLUSTER_TARGET_FACTOR = 8
_CLUSTER_MIN_FACES = 200_000
# Below this many source edge lengths per cell, clustering would gain too little to pay off.
_CLUSTER_MIN_CELL = 1.5


def simplify(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], target_faces: int
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """A mesh of about `target_faces` faces approximating the input (the input if it has
    fewer)."""
    if target_faces < 4:
        raise ValueError(f"target_faces must be at least 4, not {target_faces}")
    if len(faces) <= target_faces:
        return vertices, faces
    if len(faces) > _CLUSTER_ABOVE_FACES:
        wanted = max(_CLUSTER_TARGET_FACTOR * target_faces, _CLUSTER_MIN_FACES)
        cell = math.sqrt(len(faces) / wanted)
        if cell >= _CLUSTER_MIN_CELL:
            vertices, faces = cluster(vertices, faces, cell)
    if len(faces) <= target_faces:
        return vertices, faces
    points, triangles = fast_simplification.simplify(
        vertices, faces.astype(np.int32), target_count=target_faces
    )
    return points, triangles.astype(np.int64)


def cluster(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], cell_in_edges: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Vertex clustering on a grid of cells `cell_in_edges` mean edge lengths wide.

    Each cell's vertices merge at their mean; faces that collapse are dropped, and so are both
    faces of a pair that clustering folds onto each other with opposite orientations (keeping
    one would leave a fin).
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    size = cell_in_edges * geometry.mean_edge_length(vertices, faces)
    cells = ((vertices - vertices.min(axis=0)) / size).astype(np.int64)
    shape = cells.max(axis=0) + 1
    key = (cells[:, 0] * shape[1] + cells[:, 1]) * shape[2] + cells[:, 2]
    _, group = np.unique(key, return_inverse=True)
    n = int(group.max()) + 1
    count = np.bincount(group, minlength=n)
    merged = np.column_stack([np.bincount(group, vertices[:, k], minlength=n) for k in range(3)])
    merged /= count[:, None]
    tri = group[faces]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])]
    # Rotate each face to start at its smallest index (orientation kept), then one code per
    # face and one for its reverse.
    first = np.argmin(tri, axis=1)
    tri = np.take_along_axis(tri, (first[:, None] + np.arange(3)) % 3, axis=1)
    code = (tri[:, 0] * n + tri[:, 1]) * n + tri[:, 2]
    code, keep = np.unique(code, return_index=True)
    tri = tri[keep]
    reverse = (tri[:, 0] * n + tri[:, 2]) * n + tri[:, 1]
    tri = tri[~np.isin(reverse, code, assume_unique=True)]
    used = np.zeros(n, dtype=bool)
    used[tri] = True
    index = np.cumsum(used) - 1
    return merged[used], index[tri]


def carry_attributes(
    source: pymeshlab.Mesh,
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    *,
    vertex_attributes: bool = True,
    face_attributes: bool = True,
) -> pymeshlab.MeshSet:
    """A MeshSet holding (vertices, faces) with the source's colours, texture coordinates,
    vertex quality and (first) texture carried over. (A MeshSet, because it owns its mesh:
    a pymeshlab Mesh taken from a set dangles once the set is gone.)"""
    source_vertices = source.vertex_matrix()
    source_faces = source.face_matrix().astype(np.int64)
    arrays: dict[str, NDArray[np.float64]] = {}
    if vertex_attributes and (
        source.has_vertex_color() or source.has_vertex_tex_coord() or source.has_vertex_scalar()
    ):
        nearest = geometry.nearest_vertices(source_vertices, vertices)
        if source.has_vertex_color():
            arrays["v_color_matrix"] = source.vertex_color_matrix()[nearest]
        if source.has_vertex_tex_coord():
            arrays["v_tex_coords_matrix"] = source.vertex_tex_coord_matrix()[nearest]
        if source.has_vertex_scalar():
            arrays["v_scalar_array"] = source.vertex_scalar_array()[nearest]
    if face_attributes and (source.has_face_color() or source.has_wedge_tex_coord()):
        nearest_face = geometry.nearest_faces_by_centroid(
            source_vertices, source_faces, vertices, faces
        )
        if source.has_face_color():
            arrays["f_color_matrix"] = source.face_color_matrix()[nearest_face]
        if source.has_wedge_tex_coord():
            arrays["w_tex_coords_matrix"] = _wedge_coordinates(
                source, source_vertices, source_faces, vertices, faces, nearest_face
            )
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(vertices, faces.astype(np.int32), **arrays))
    textures = source.textures()
    if "w_tex_coords_matrix" in arrays and textures:
        _set_texture(meshes, *next(iter(textures.items())))
    return meshes


def _wedge_coordinates(
    source: pymeshlab.Mesh,
    source_vertices: NDArray[np.float64],
    source_faces: NDArray[np.int64],
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    nearest_face: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Each corner of a new face gets the texture coordinate of its closest point on the one
    source face nearest to the new face: all three corners read one chart, so a new face
    never straddles a texture seam."""
    wedges = source.wedge_tex_coord_matrix().reshape(-1, 3, 2)[nearest_face]
    tri = source_faces[nearest_face]
    result = np.empty((len(faces), 3, 2))
    for corner in range(3):
        _, bary = geometry.closest_points_on_triangles(
            vertices[faces[:, corner]],
            source_vertices[tri[:, 0]],
            source_vertices[tri[:, 1]],
            source_vertices[tri[:, 2]],
        )
        result[:, corner] = np.einsum("fk,fkc->fc", bary, wedges)
    return result.reshape(-1, 2)


def _set_texture(meshes: pymeshlab.MeshSet, name: str, image: pymeshlab.Image) -> None:
    """Attach a texture image: pymeshlab can only set one from a file, so write it first."""
    with tempfile.TemporaryDirectory(prefix="sdstylize-texture-") as folder:
        path = Path(folder) / Path(name).name
        image.save(str(path))
        meshes.set_texture_per_mesh(textname=str(path))
