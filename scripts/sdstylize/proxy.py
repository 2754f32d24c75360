"""Proxy mode: stylize a decimated proxy, then carry its deformation to every vertex.

A direct solve factors a system as large as the mesh; at a million vertices that takes
minutes and gigabytes. The SD deformation is smooth at the scale of the body parts, so a
proxy of about 50,000 faces resolves it: the proxy is stylized, and each full-resolution
vertex moves by the proxy's displacement at its closest point on the proxy, interpolated
with that point's barycentric coordinates (displacement transfer). The full mesh keeps its
connectivity and every attribute; only the positions change.

The closest points come from pymeshlab's vertex attribute transfer (its "save barycentric"
option), which searches a uniform grid in C++: about 1.7 s for a million vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymeshlab
from numpy.typing import NDArray

from . import decimate, geometry

AUTO_VERTICES = 500_000
"""Meshes with at least this many vertices are stylized through a proxy by default."""
DEFAULT_FACES = 50_000
"""The proxy's face count: about 25,000 vertices, the resolution the filter is tuned for."""


@dataclass(frozen=True)
class Proxy:
    """A decimated stand-in of a mesh and where each of the mesh's vertices lies on it."""

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    face_of_vertex: NDArray[np.int64]
    """For each full-resolution vertex, the proxy face its closest point lies on."""
    bary: NDArray[np.float64]
    """That closest point's barycentric coordinates in the face."""

    @classmethod
    def build(
        cls, vertices: NDArray[np.float64], faces: NDArray[np.int64], target_faces: int
    ) -> Proxy:
        if len(faces) == 0:
            raise ValueError("the mesh has no faces: the SD filter needs a triangle mesh")
        proxy_vertices, proxy_faces = decimate.simplify(vertices, faces, target_faces)
        face, bary = locate(vertices, proxy_vertices, proxy_faces)
        return cls(proxy_vertices, proxy_faces, face, bary)

    def carry(
        self, full_vertices: NDArray[np.float64], stylized: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The full-resolution positions for the proxy's stylized positions `stylized`."""
        displacement = stylized - self.vertices
        corners = self.faces[self.face_of_vertex]
        moved = np.einsum("vk,vkc->vc", self.bary, displacement[corners])
        return full_vertices + moved


def locate(
    points: NDArray[np.float64], vertices: NDArray[np.float64], faces: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The closest face of the mesh (vertices, faces) to each point, and the barycentric
    coordinates of the closest point in it."""
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(vertices, faces.astype(np.int32)))
    meshes.add_mesh(pymeshlab.Mesh(points))  # the targets: a point cloud of the query points
    meshes.transfer_attributes_per_vertex(
        sourcemesh=0,
        targetmesh=1,
        colortransfer=False,
        savebarycentric=True,
        # Points farther than this from the proxy get no closest point; the full mesh lies
        # within a fraction of a percent of its proxy, so this only bounds the search.
        upperbound=pymeshlab.PercentageValue(10.0),
    )
    target = meshes.mesh(1)
    face = target.vertex_custom_scalar_attribute_array("NearestFaceIndex").astype(np.int64)
    bary = target.vertex_custom_point_attribute_matrix("BarycentricCoords")
    lost = (face < 0) | (np.abs(bary.sum(axis=1) - 1.0) > 1e-6)
    if lost.any():
        # Beyond the bound (a stray part the decimation dropped): the nearest proxy vertex.
        nearest = geometry.nearest_vertices(vertices, points[lost])
        corner_faces = _a_face_of_each_vertex(faces, len(vertices))
        face[lost] = corner_faces[nearest]
        slot = np.argmax(faces[face[lost]] == nearest[:, None], axis=1)
        bary[lost] = np.eye(3)[slot]
    return face, bary


def _a_face_of_each_vertex(faces: NDArray[np.int64], count: int) -> NDArray[np.int64]:
    owner = np.zeros(count, dtype=np.int64)
    owner[faces.ravel()] = np.repeat(np.arange(len(faces)), 3)
    return owner


def set_positions(meshes: pymeshlab.MeshSet, vertices: NDArray[np.float64]) -> None:
    """Move the current mesh's vertices to `vertices`, keeping every other attribute.

    pymeshlab has no setter for positions; its linear morphing filter at 100% copies them
    from a mesh with as many vertices, here a temporary point cloud (building one with faces
    would cost four times as much at a million vertices).
    """
    current = meshes.current_mesh_id()
    meshes.add_mesh(pymeshlab.Mesh(vertices))
    target = meshes.current_mesh_id()
    meshes.set_current_mesh(current)
    meshes.compute_coord_linear_morphing(targetmesh=target, percentmorph=100.0)
    meshes.set_current_mesh(target)
    meshes.delete_current_mesh()
    meshes.set_current_mesh(current)
    meshes.compute_normal_per_face()
    meshes.compute_normal_per_vertex()
