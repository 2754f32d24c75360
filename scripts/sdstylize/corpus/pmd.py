"""A reader of 0 A.D.'s PMD meshes (format versions 3 and 4), in the bind pose they store.

A PMD file is "PSMD", a uint32 version and a uint32 size of the data that follows, then: a
uint32 vertex count (version 4: then a uint32 count of UV sets); per vertex its position and
normal (3 floats each), its UV sets (2 floats each), 4 bone indices (uint8, 255 for none) and
their 4 weights (floats); a uint32 face count and 3 uint16 indices a face; a uint32 bone count
and each bone's rest pose (a translation, 3 floats, and a rotation quaternion, 4 floats); a
uint32 prop point count and per point a uint32-prefixed name, a translation, a rotation and a
uint8 bone. All little-endian. From version 3 on the positions are in the model's own space
(versions 1 and 2 stored them relative to their bones), so they are the skinned mesh at rest.

The mesh is one vertex per (position, normal, UV) the exporter wrote: vertices are duplicated
along UV seams and hard edges, and kept so.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

NO_BONE = 255
WEIGHT_TOLERANCE = 1e-3
"""A skinned vertex's weights sum to 1 within this (the file stores float32 weights)."""


@dataclass(frozen=True)
class Mesh:
    vertices: NDArray[np.float64]
    uv: NDArray[np.float64]
    """The first UV set (the colour texture's), v up as OpenGL and MeshLab take it."""
    faces: NDArray[np.int64]
    bones: NDArray[np.float64]
    """(B, 7): each bone's rest translation and rotation quaternion."""
    props: tuple[str, ...]
    """The names of the prop points (where the game attaches riders, blood, dust)."""


class _Cursor:
    def __init__(self, data: bytes, name: str):
        self.data, self.name, self.at = data, name, 0

    def take(self, size: int) -> int:
        if self.at + size > len(self.data):
            raise ValueError(f"{self.name}: truncated PMD file ({len(self.data)} bytes)")
        start, self.at = self.at, self.at + size
        return start

    def uint32(self) -> int:
        return struct.unpack_from("<I", self.data, self.take(4))[0]

    def array(self, dtype: np.dtype | str, count: int) -> np.ndarray:
        dtype = np.dtype(dtype)
        return np.frombuffer(self.data, dtype, count, self.take(dtype.itemsize * count))


def read(data: bytes, name: str = "PMD file") -> Mesh:
    """The mesh of a PMD file's bytes; `name` names the file in errors."""
    if data[:4] != b"PSMD":
        raise ValueError(f"{name}: not a PMD file (header {data[:4]!r})")
    cursor = _Cursor(data, name)
    cursor.take(4)
    version, size = cursor.uint32(), cursor.uint32()
    if version not in (3, 4):
        raise ValueError(f"{name}: PMD version {version}; only versions 3 and 4 are read")
    if size != len(data) - cursor.at:
        held = len(data) - cursor.at
        raise ValueError(f"{name}: the header counts {size} bytes of data, the file holds {held}")
    count = cursor.uint32()
    sets = cursor.uint32() if version == 4 else 1
    if sets < 1:
        raise ValueError(f"{name}: its vertices have no texture coordinates")
    vertex = np.dtype(
        [
            ("position", "<f4", 3),
            ("normal", "<f4", 3),
            ("uv", "<f4", (sets, 2)),
            ("bone", "u1", 4),
            ("weight", "<f4", 4),
        ]
    )
    vertices = cursor.array(vertex, count)
    faces = cursor.array("<u2", 3 * cursor.uint32()).reshape(-1, 3).astype(np.int64)
    bones = cursor.array("<f4", 7 * cursor.uint32()).reshape(-1, 7).astype(np.float64)
    props = []
    for _ in range(cursor.uint32()):
        props.append(bytes(cursor.array("u1", cursor.uint32())).decode("latin-1"))
        cursor.take(7 * 4 + 1)  # its translation, rotation and bone
    if cursor.at != len(data):
        raise ValueError(f"{name}: {len(data) - cursor.at} bytes left after the prop points")
    if len(faces) and faces.max() >= count:
        raise ValueError(f"{name}: a face indexes vertex {faces.max()} of {count}")
    skinned = vertices["bone"] != NO_BONE
    if len(bones) and (vertices["bone"][skinned] >= len(bones)).any():
        raise ValueError(f"{name}: a vertex is bound to a bone past the {len(bones)} it has")
    weights = np.where(skinned, vertices["weight"], 0).sum(axis=1)
    if len(bones) and (np.abs(weights[skinned.any(axis=1)] - 1) > WEIGHT_TOLERANCE).any():
        raise ValueError(f"{name}: bone weights that do not sum to 1 (a misread vertex layout)")
    return Mesh(
        vertices["position"].astype(np.float64),
        vertices["uv"][:, 0].astype(np.float64),
        faces,
        bones,
        tuple(props),
    )
