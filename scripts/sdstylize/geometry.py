"""Vectorized geometry for marks, decimation and measures: closest points on triangles and
segments, nearest faces.

(The proxy mode's closest points are pymeshlab's: its vertex attribute transfer finds them in
C++ with a uniform grid, exactly and about ten times faster than numpy could.)
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree


def read_obj(path: str | os.PathLike[str]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """An OBJ's positions and its faces fanned into triangles, in the file's own vertex order
    (pymeshlab's reader may reorder or weld; the MakeHuman topology must keep anny's order)."""
    vertices, faces = [], []
    for line in Path(path).read_text().splitlines():
        if line.startswith("v "):
            vertices.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("f "):
            corners = [int(c.split("/")[0]) - 1 for c in line.split()[1:]]
            faces += [[corners[0], corners[i], corners[i + 1]] for i in range(1, len(corners) - 1)]
    return np.array(vertices, dtype=np.float64), np.array(faces, dtype=np.int64)


def closest_points_on_triangles(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The closest point to each p[i] on triangle (a[i], b[i], c[i]), and its barycentric
    coordinates (N, 3), by the Voronoi regions of the triangle (Ericson, Real-Time Collision
    Detection, 5.1.5). Degenerate triangles give their closest vertex or edge point."""
    ab, ac, ap = b - a, c - a, p - a
    bp, cp = p - b, p - c

    def dot(u: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.einsum("ij,ij->i", u, v)

    d1, d2 = dot(ab, ap), dot(ac, ap)
    d3, d4 = dot(ab, bp), dot(ac, bp)
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denominator = va + vb + vc
        v_in, w_in = vb / denominator, vc / denominator
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    bary = np.column_stack([1.0 - v_in - w_in, v_in, w_in])
    # Ericson returns at the first region that matches: assign in reverse order of priority.
    edge_bc = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
    bary[edge_bc] = np.column_stack([0 * t_bc, 1 - t_bc, t_bc])[edge_bc]
    edge_ac = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
    bary[edge_ac] = np.column_stack([1 - t_ac, 0 * t_ac, t_ac])[edge_ac]
    bary[(d6 >= 0) & (d5 <= d6)] = (0.0, 0.0, 1.0)
    edge_ab = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
    bary[edge_ab] = np.column_stack([1 - t_ab, t_ab, 0 * t_ab])[edge_ab]
    bary[(d3 >= 0) & (d4 <= d3)] = (0.0, 1.0, 0.0)
    bary[(d1 <= 0) & (d2 <= 0)] = (1.0, 0.0, 0.0)
    bad = ~np.isfinite(bary).all(axis=1)
    if bad.any():  # a degenerate triangle none of whose regions matched: its nearest corner
        corners = np.stack([a[bad], b[bad], c[bad]], axis=1)
        nearest = np.argmin(((corners - p[bad, None]) ** 2).sum(axis=2), axis=1)
        bary[bad] = np.eye(3)[nearest]
    points = bary[:, :1] * a + bary[:, 1:2] * b + bary[:, 2:] * c
    return points, bary


def segment_distances(
    points: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Each point's distance to the segment from a to b."""
    ab = b - a
    t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)


def face_centroids(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> NDArray[np.float64]:
    return vertices[faces].mean(axis=1)


def nearest_faces_by_centroid(
    source_vertices: NDArray[np.float64],
    source_faces: NDArray[np.int64],
    target_vertices: NDArray[np.float64],
    target_faces: NDArray[np.int64],
) -> NDArray[np.int64]:
    """For each target face, the source face whose centroid is nearest to its centroid: how
    face attributes (marks, colours) follow a mesh onto its decimated version."""
    tree = cKDTree(face_centroids(source_vertices, source_faces))
    _, index = tree.query(face_centroids(target_vertices, target_faces), workers=-1)
    return np.asarray(index, dtype=np.int64)


def nearest_vertices(
    source_vertices: NDArray[np.float64], target_vertices: NDArray[np.float64]
) -> NDArray[np.int64]:
    """For each target vertex, the nearest source vertex."""
    _, index = cKDTree(source_vertices).query(target_vertices, workers=-1)
    return np.asarray(index, dtype=np.int64)


def bounding_box_diagonal(vertices: NDArray[np.float64]) -> float:
    return float(np.linalg.norm(np.ptp(vertices, axis=0)))


def mean_edge_length(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], sample: int = 100_000
) -> float:
    """The mean edge length, estimated on an even sample of at most `sample` faces (a
    million-face mesh needs no more for a grid size)."""
    step = max(1, len(faces) // sample)
    tri = faces[::step]
    edges = vertices[tri[:, [1, 2, 0]]] - vertices[tri]
    return float(np.sqrt((edges**2).sum(axis=2)).mean())
