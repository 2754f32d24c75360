"""A reader of Blitz3D B3D models (Irrlicht's and Minetest's format): the meshes at rest.

A B3D file is a tree of chunks (a 4-byte tag and an int32 length): BB3D holds a version,
then TEXS, BRUS and a NODE. A NODE has a name, a position, a scale and a rotation
(quaternion w, x, y, z), and may hold a MESH (a VRTS chunk of vertices with flags and
texture-coordinate sets, then TRIS chunks of triangles), child NODEs and animation chunks.
A mesh's vertices are in its node's frame, at rest (the bind pose); Minetest draws them so.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Mesh:
    name: str
    vertices: NDArray[np.float64]
    uv: NDArray[np.float64] | None
    faces: NDArray[np.int64]


def _chunks(data: bytes, start: int, end: int):
    at = start
    while at + 8 <= end:
        tag = data[at : at + 4].decode("latin-1")
        (size,) = struct.unpack_from("<i", data, at + 4)
        yield tag, at + 8, at + 8 + size
        at += 8 + size


def _string(data: bytes, at: int) -> tuple[str, int]:
    stop = data.index(b"\0", at)
    return data[at:stop].decode("latin-1"), stop + 1


def _rotation(w: float, x: float, y: float, z: float) -> NDArray[np.float64]:
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _mesh(data: bytes, start: int, end: int, name: str) -> Mesh:
    vertices, uv, faces = None, None, []
    for tag, s, e in _chunks(data, start + 4, end):  # after the brush id
        if tag == "VRTS":
            flags, sets, size = struct.unpack_from("<3i", data, s)
            per = 3 + (3 if flags & 1 else 0) + (4 if flags & 2 else 0) + sets * size
            values = np.frombuffer(data, "<f4", (e - s - 12) // 4, s + 12).reshape(-1, per)
            vertices = values[:, :3].astype(np.float64)
            if sets:
                first = 3 + (3 if flags & 1 else 0) + (4 if flags & 2 else 0)
                uv = values[:, first : first + 2].astype(np.float64) * [1.0, -1.0] + [0.0, 1.0]
        elif tag == "TRIS":
            faces.append(np.frombuffer(data, "<i4", (e - s - 4) // 4, s + 4).reshape(-1, 3))
    if vertices is None:
        raise ValueError(f"mesh {name!r} has no VRTS chunk")
    return Mesh(name, vertices, uv, np.vstack(faces).astype(np.int64))


def _node(data: bytes, start: int, end: int, parent: NDArray[np.float64]) -> list[Mesh]:
    name, at = _string(data, start)
    px, py, pz, sx, sy, sz, w, x, y, z = struct.unpack_from("<10f", data, at)
    local = np.eye(4)
    local[:3, :3] = _rotation(w, x, y, z) * [sx, sy, sz]
    local[:3, 3] = [px, py, pz]
    world = parent @ local
    meshes = []
    for tag, s, e in _chunks(data, at + 40, end):
        if tag == "MESH":
            mesh = _mesh(data, s, e, name)
            placed = mesh.vertices @ world[:3, :3].T + world[:3, 3]
            meshes.append(Mesh(mesh.name, placed, mesh.uv, mesh.faces))
        elif tag == "NODE":
            meshes += _node(data, s, e, world)
    return meshes


def read(data: bytes) -> list[Mesh]:
    """Every mesh of a B3D file's bytes, in the file's frame, at rest."""
    if data[:4] != b"BB3D":
        raise ValueError("not a B3D file")
    (size,) = struct.unpack_from("<i", data, 4)
    meshes = []
    for tag, s, e in _chunks(data, 12, 8 + size):  # after the version
        if tag == "NODE":
            meshes += _node(data, s, e, np.eye(4))
    return meshes
