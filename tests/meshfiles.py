"""Test meshes: reading them into arrays, copying the CGAL samples (a module, not conftest:
tests/gui has its own conftest, and two conftest modules cannot both be imported by name)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pymeshlab

CGAL = Path(__file__).resolve().parents[1] / "build" / "samples" / "cgal"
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


def cgal_samples(folder: Path, *names: str) -> Path:
    """Copies CGAL sample meshes (`make setup` fetched them; they have no skeleton files) into
    `folder`, alone there, so that the automatic skeleton is theirs; returns `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        source = CGAL / f"{name}.off"
        if not source.is_file():
            raise FileNotFoundError(f"{source} is missing: run `make setup`")
        shutil.copy(source, folder / source.name)
    return folder
