"""Posing checks of rigged glTF files by linear blend skinning (tests/test_rig.py)."""

from __future__ import annotations

import numpy as np
from sdstylize import gltf as gl
from sdstylize import rigmap


def frames(document: gl.Document, animation: int, count: int = 20) -> np.ndarray:
    start, end = gl.animation_times(document, animation)
    return np.linspace(start, end, count)


def bone_segments(document: gl.Document, mesh: gl.SkinnedMesh, joints: np.ndarray):
    """Per skin joint (column), its bone as a segment: to its first child joint, else a point."""
    column = {n: c for c, n in enumerate(mesh.joints)}
    ends = joints.copy()
    for c, n in enumerate(mesh.joints):
        children = [k for k in document.gltf.nodes[n].children or [] if k in column]
        if children:
            ends[c] = joints[column[children[0]]]
    return joints, ends


def bone_distance(vertices, mesh, starts, ends) -> np.ndarray:
    """Each vertex's distance to the nearest bone it weighs on."""
    best = np.full(len(vertices), np.inf)
    for c in range(len(mesh.joints)):
        mine = mesh.influences[:, c] > 0
        if not mine.any():
            continue
        a, d = starts[c], ends[c] - starts[c]
        t = np.clip((vertices[mine] - a) @ d / max(d @ d, 1e-30), 0, 1)
        dist = np.linalg.norm(vertices[mine] - a - t[:, None] * d, axis=1)
        best[mine] = np.minimum(best[mine], dist)
    return best


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    corner = vertices[faces]
    n = np.cross(corner[:, 1] - corner[:, 0], corner[:, 2] - corner[:, 0])
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def folded_faces(document, mesh, posed, reference_rest, animation, t) -> int:
    """Faces whose posed normal turned over against the reference rest normal carried by the
    face's dominant joint's rotation."""
    world = document.world_matrices(gl.posed_locals(document, animation, t))
    skinning = world[mesh.joints] @ np.linalg.inv(mesh.bind)
    dominant = mesh.influences[mesh.faces].sum(axis=1).argmax(axis=1)
    rotated = np.einsum(
        "fab,fb->fa", skinning[dominant, :3, :3], face_normals(reference_rest, mesh.faces)
    )
    return int((np.einsum("fa,fa->f", rotated, face_normals(posed, mesh.faces)) < 0).sum())


def foot_vertices(document: gl.Document, mesh: gl.SkinnedMesh, side: str) -> np.ndarray:
    """Vertices whose largest weight is a foot or toe joint of that side ("Left", "Right")."""
    parsed = [rigmap.parse_name(document.gltf.nodes[n].name) for n in mesh.joints]
    columns = [
        c
        for c, (key, own) in enumerate(parsed)
        if own == side.lower() and ("foot" in key or "toe" in key)
    ]
    return np.isin(mesh.influences.argmax(axis=1), columns)


def faces(path) -> np.ndarray:
    return gl.skinned_mesh(gl.Document.load(path)).faces
