"""The PMD reader (0 A.D.'s meshes) on files written here field by field from the format's
description, and its errors on broken ones."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from sdstylize.corpus import pmd

# A tetrahedron with one corner written twice (a UV seam): 5 vertices, 4 faces, 2 bones.
POSITIONS = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1)]
UVS = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.5, 0.5), (0.9, 0.1)]
FACES = [(0, 2, 1), (0, 1, 3), (0, 4, 2), (1, 2, 3)]
BONES = [(0, 0, 0, 0, 0, 0, 1), (0, 0.5, 0, 0, 0, 0, 1)]


def pmd_file(version=4, uv_sets=1, weights=(0.75, 0.25), faces=FACES, trim=0) -> bytes:
    body = struct.pack("<I", len(POSITIONS))
    if version == 4:
        body += struct.pack("<I", uv_sets)
    for position, uv in zip(POSITIONS, UVS, strict=True):
        body += struct.pack("<3f", *position) + struct.pack("<3f", 0, 0, 1)
        for k in range(uv_sets):
            body += struct.pack("<2f", uv[0] + k, uv[1] + k)  # later sets differ
        body += bytes([0, 1, 255, 255]) + struct.pack("<4f", *weights, 0, 0)
    body += struct.pack("<I", len(faces)) + b"".join(struct.pack("<3H", *f) for f in faces)
    body += struct.pack("<I", len(BONES)) + b"".join(struct.pack("<7f", *b) for b in BONES)
    body += struct.pack("<I", 1) + struct.pack("<I", 4) + b"head"
    body += struct.pack("<7f", 0, 1, 0, 0, 0, 0, 1) + bytes([1])
    data = b"PSMD" + struct.pack("<2I", version, len(body)) + body
    return data[: len(data) - trim]


@pytest.mark.parametrize("version", [3, 4])
def test_a_pmd_file_reads_as_written(version: int):
    mesh = pmd.read(pmd_file(version))
    np.testing.assert_array_equal(mesh.vertices, POSITIONS)
    np.testing.assert_array_equal(mesh.uv, np.float32(UVS))
    np.testing.assert_array_equal(mesh.faces, FACES)
    np.testing.assert_array_equal(mesh.bones, np.float32(BONES))
    assert mesh.props == ("head",)


def test_the_first_uv_set_is_the_texture_s():
    mesh = pmd.read(pmd_file(4, uv_sets=2))
    np.testing.assert_array_equal(mesh.uv, np.float32(UVS))
    np.testing.assert_array_equal(mesh.vertices, POSITIONS)


def test_a_uv_seam_keeps_its_two_vertices():
    mesh = pmd.read(pmd_file())
    assert len(mesh.vertices) == 5 and len(np.unique(mesh.vertices, axis=0)) == 4


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"RIFF" + bytes(20), "not a PMD file"),
        (pmd_file(2), "version 2"),
        (pmd_file(trim=3), "header counts"),
        (pmd_file(faces=[(0, 1, 5)]), "indexes vertex 5"),
        (pmd_file(weights=(0.5, 0.25)), "do not sum to 1"),
    ],
)
def test_a_broken_file_is_refused_with_its_problem(data: bytes, message: str):
    with pytest.raises(ValueError, match=message):
        pmd.read(data, "fox.pmd")


def test_a_truncated_file_is_refused():
    data = pmd_file()
    data = data[:8] + struct.pack("<I", len(data) - 12 - 40) + data[12:-40]
    with pytest.raises(ValueError, match="truncated"):
        pmd.read(data)
