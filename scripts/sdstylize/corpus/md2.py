"""A reader of Quake II MD2 models as UFO:AI uses them, with its .tag files and .anm lists.

An MD2 file ("IDP2", version 8) stores positions and texture coordinates apart: each triangle
indexes three positions and three (s, t) pairs, each frame its positions as bytes scaled and
translated. A vertex is written per (position, texture coordinate) pair a triangle uses, as
exporters (and assimp) write them: UV seams become duplicated vertices.

UFO:AI draws a character's head (its own MD2) on the body's tag_head: a .tag file ("JDP2",
version 1) holds per tag and frame 12 floats, three axes then an origin; a head point p goes
to origin + p @ axes. The .anm file names the frames of each animation.
"""

from __future__ import annotations

import re
import struct

import numpy as np
from numpy.typing import NDArray


def read(
    data: bytes, frame: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """Vertices, texture coordinates and triangles of an MD2 file's bytes at `frame`."""
    if data[:4] != b"IDP2":
        raise ValueError("not an MD2 file")
    (
        _,
        width,
        height,
        framesize,
        _,
        nxyz,
        nst,
        ntris,
        _,
        frames,
        _,
        ofs_st,
        ofs_tris,
        ofs_frames,
    ) = struct.unpack_from("<14i", data, 4)
    if not 0 <= frame < frames:
        raise ValueError(f"frame {frame} is not among the file's {frames}")
    st = np.frombuffer(data, "<i2", 2 * nst, ofs_st).reshape(nst, 2) / [width, height]
    tris = np.frombuffer(data, "<i2", 6 * ntris, ofs_tris).reshape(ntris, 6).astype(np.int64)
    at = ofs_frames + frame * framesize
    scale = np.array(struct.unpack_from("<3f", data, at))
    translate = np.array(struct.unpack_from("<3f", data, at + 12))
    packed = np.frombuffer(data, np.uint8, 4 * nxyz, at + 40).reshape(nxyz, 4)
    positions = packed[:, :3] * scale + translate
    corners = np.stack([tris[:, :3].ravel(), tris[:, 3:].ravel()], axis=1)
    pairs, faces = np.unique(corners, axis=0, return_inverse=True)
    uv = st[pairs[:, 1]] * [1.0, -1.0] + [0.0, 1.0]  # MD2's t runs down the image
    return positions[pairs[:, 0]], uv, faces.reshape(ntris, 3)


def tag(data: bytes, name: str, frame: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The (origin, 3x3 axes as rows) of tag `name` at `frame` in a UFO:AI .tag file."""
    if data[:4] != b"JDP2":
        raise ValueError("not a UFO:AI tag file")
    ntags, frames, ofs_names, ofs_tags = struct.unpack_from("<4i", data, 8)
    names = [
        data[ofs_names + 64 * k : ofs_names + 64 * (k + 1)].split(b"\0")[0].decode()
        for k in range(ntags)
    ]
    k = names.index(name)
    values = np.array(struct.unpack_from("<12f", data, ofs_tags + 48 * (k * frames + frame)))
    return values[9:], values[:9].reshape(3, 3)


def first_frame(anm: str, animation: str) -> int:
    """The first frame of `animation` in a UFO:AI .anm file."""
    for line in anm.splitlines():
        match = re.match(r"\s*(\w+)\s+(\d+)\s+\d+\s+\d+", line)
        if match and match[1] == animation:
            return int(match[2])
    raise ValueError(f"the animation list has no {animation}")
