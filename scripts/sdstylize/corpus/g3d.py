"""A reader of MegaGlest's G3D models (format version 4), the frame a unit stands in.

A G3D file is a "G3D" tag and a version byte, a model header (uint16 mesh count, uint8 model
type), then per mesh: a 64-byte name; uint32 frame, vertex and index counts; diffuse and
specular colours (3 floats each), specular power and opacity (floats); uint32 properties
and a uint32 bit set of textures, one 64-byte file name per bit set; then every frame's
vertices (3 floats), every frame's normals, the texture coordinates (2 floats a vertex, when
the mesh has a texture) and the triangle indices (uint32). All little-endian.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

_NAME = 64


@dataclass(frozen=True)
class Mesh:
    """One mesh of a model at one frame: positions, texture coordinates (or None), triangles."""

    name: str
    vertices: NDArray[np.float64]
    uv: NDArray[np.float64] | None
    faces: NDArray[np.int64]
    texture: str | None
    frames: int


def _text(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("latin-1")


def read(path: str | Path, frame: int = 0) -> list[Mesh]:
    """The meshes of a G3D v4 file at `frame` (clamped to each mesh's last frame)."""
    data = Path(path).read_bytes()
    if data[:3] != b"G3D" or data[3] != 4:
        raise ValueError(f"{path}: not a G3D version 4 file (header {data[:4]!r})")
    (count,) = struct.unpack_from("<H", data, 4)
    at = 7
    meshes = []
    for _ in range(count):
        name = _text(data[at : at + _NAME])
        at += _NAME
        frames, nv, ni = struct.unpack_from("<3I", data, at)
        at += 12 + 8 * 4  # counts, then the colours, specular power and opacity
        _properties, textures = struct.unpack_from("<2I", data, at)
        at += 8
        names = []
        for bit in range(8):
            if textures & (1 << bit):
                names.append(_text(data[at : at + _NAME]))
                at += _NAME
        block = 4 * 3 * nv
        chosen = min(frame, frames - 1)
        vertices = np.frombuffer(data, "<f4", 3 * nv, at + chosen * block).reshape(nv, 3)
        at += 2 * frames * block  # vertices, then normals, of every frame
        uv = None
        if textures:
            uv = np.frombuffer(data, "<f4", 2 * nv, at).reshape(nv, 2).astype(np.float64)
            at += 8 * nv
        faces = np.frombuffer(data, "<u4", ni, at).reshape(-1, 3).astype(np.int64)
        at += 4 * ni
        meshes.append(
            Mesh(name, vertices.astype(np.float64), uv, faces, names[0] if names else None, frames)
        )
    if at != len(data):
        raise ValueError(f"{path}: {len(data) - at} bytes left after the last mesh")
    return meshes
