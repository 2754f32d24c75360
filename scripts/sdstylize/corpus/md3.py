"""A reader of Quake III MD3 models, and the player assembly: legs, torso and head on tags.

An MD3 file ("IDP3", version 15) holds frames, tags (a named origin and axes per frame) and
surfaces; each surface has its triangles, texture coordinates and, per frame, vertices stored
as int16 in 1/64 units. A Quake III player is three files: lower.md3 carries tag_torso, where
upper.md3 sits, and upper.md3 carries tag_head, where head.md3 sits; a child point p is placed
at origin + p @ axes (the axes are the rows).
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Surface:
    name: str
    vertices: NDArray[np.float64]
    uv: NDArray[np.float64]
    faces: NDArray[np.int64]


@dataclass(frozen=True)
class Model:
    surfaces: list[Surface]
    tags: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]
    """Each tag's (origin, 3x3 axes as rows) at the frame read."""


def _text(raw: bytes) -> str:
    return raw.split(b"\0", 1)[0].decode("latin-1")


def read(data: bytes, frame: int) -> Model:
    """The surfaces and tags of an MD3 file's bytes at `frame`."""
    if data[:4] != b"IDP3":
        raise ValueError("not an MD3 file")
    frames, ntags, nsurf = struct.unpack_from("<3i", data, 76)
    ofs_tags, ofs_surf = struct.unpack_from("<2i", data, 96)
    if not 0 <= frame < frames:
        raise ValueError(f"frame {frame} is not among the file's {frames}")
    tags = {}
    for k in range(ntags):
        at = ofs_tags + 112 * (frame * ntags + k)
        values = np.array(struct.unpack_from("<12f", data, at + 64))
        tags[_text(data[at : at + 64])] = (values[:3], values[3:].reshape(3, 3))
    surfaces = []
    at = ofs_surf
    for _ in range(nsurf):
        name = _text(data[at + 4 : at + 68])
        sframes, _shaders, nv, nt, ofs_tri, _ofs_sh, ofs_st, ofs_xyz, ofs_end = struct.unpack_from(
            "<9i", data, at + 72
        )
        faces = np.frombuffer(data, "<i4", 3 * nt, at + ofs_tri).reshape(nt, 3).astype(np.int64)
        uv = np.frombuffer(data, "<f4", 2 * nv, at + ofs_st).reshape(nv, 2).astype(np.float64)
        packed = np.frombuffer(data, "<i2", 4 * nv, at + ofs_xyz + 8 * nv * min(frame, sframes - 1))
        vertices = packed.reshape(nv, 4)[:, :3] / 64.0
        uv = uv * [1.0, -1.0] + [0.0, 1.0]  # Quake's t runs down the image
        surfaces.append(Surface(name, vertices, uv, faces))
        at += ofs_end
    return Model(surfaces, tags)


def standing_frames(animation_cfg: str) -> tuple[int, int]:
    """The (legs, torso) frames of LEGS_IDLE and TORSO_STAND in lower.md3 and upper.md3.

    animation.cfg numbers every animation in one sequence; lower.md3 lacks the torso-only
    ones, so its frames start that many earlier (Quake III's own skip, from LEGS_WALKCR back
    to TORSO_GESTURE).
    """
    first = {}
    for line in animation_cfg.splitlines():
        match = re.match(r"\s*(\d+)\s+\d+\s+\d+\s+\d+\s*//\s*(\w+)", line)
        if match:
            first[match[2]] = int(match[1])
    skip = first["LEGS_WALKCR"] - first["TORSO_GESTURE"]
    return first["LEGS_IDLE"] - skip, first["TORSO_STAND"]


def place(surfaces: list[Surface], origin: NDArray, axes: NDArray) -> list[Surface]:
    return [Surface(s.name, origin + s.vertices @ axes, s.uv, s.faces) for s in surfaces]


def player(
    lower: bytes, upper: bytes, head: bytes, animation_cfg: str
) -> list[tuple[str, Surface]]:
    """A player's surfaces standing, each with its file's name (lower, upper, head)."""
    legs_frame, torso_frame = standing_frames(animation_cfg)
    legs = read(lower, legs_frame)
    torso = read(upper, torso_frame)
    skull = read(head, 0)
    t_origin, t_axes = legs.tags["tag_torso"]
    h_origin, h_axes = torso.tags["tag_head"]
    torso_surfaces = place(torso.surfaces, t_origin, t_axes)
    head_surfaces = place(place(skull.surfaces, h_origin, h_axes), t_origin, t_axes)
    return (
        [("lower", s) for s in legs.surfaces]
        + [("upper", s) for s in torso_surfaces]
        + [("head", s) for s in head_surfaces]
    )
