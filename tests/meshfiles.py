"""Reading test meshes into arrays (a module, not conftest: tests/gui has its own conftest, and
two conftest modules cannot both be imported by name)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab

_OWNERS: list[pymeshlab.MeshSet] = []


def load(path: Path) -> pymeshlab.Mesh:
    """The mesh of a file. A MeshSet owns its meshes (a Mesh outlives it as a dangling view),
    so the sets are kept for the session."""
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(path))
    _OWNERS.append(meshes)
    return meshes.current_mesh()


def arrays(path: Path) -> tuple[np.ndarray, np.ndarray]:
    mesh = load(path)
    return mesh.vertex_matrix(), mesh.face_matrix()
