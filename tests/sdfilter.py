"""Helpers of the SD Stylization filter's tests: sample characters, one-call runs, measurements.

The samples come from `make setup` (build/samples: procedural characters with exact skeletons,
CGAL's Armadillo and camel with the skeletons in data/skeletons).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymeshlab
import reference_sd
import scipy.sparse as sp
import sdstylize

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "build" / "samples"
SKELETONS = REPO / "data" / "skeletons"


@dataclass(frozen=True)
class Character:
    mesh: Path
    skeleton: Path

    @property
    def template(self) -> str:
        return json.loads(self.skeleton.read_text())["template"]

    @property
    def joints(self) -> dict[str, np.ndarray]:
        return {k: np.array(v) for k, v in json.loads(self.skeleton.read_text())["joints"].items()}


def procedural(name: str) -> Character:
    mesh = SAMPLES / "procedural" / f"{name}.ply"
    if not mesh.is_file():
        raise FileNotFoundError(f"{mesh} is missing: run `make setup`")
    return Character(mesh, mesh.with_suffix(".skeleton.json"))


def cgal(name: str) -> Character:
    mesh = SAMPLES / "cgal" / f"{name}.off"
    if not mesh.is_file():
        raise FileNotFoundError(f"{mesh} is missing: run `make setup`")
    return Character(mesh, SKELETONS / f"{name}.skeleton.json")


SAMPLE_CHARACTERS = {
    "humanoid": lambda: procedural("humanoid_A"),
    "quadruped": lambda: procedural("quadruped"),
    "armadillo": lambda: cgal("armadillo"),
    "camel": lambda: cgal("camel"),
}


def mesh_set(character: Character) -> pymeshlab.MeshSet:
    sdstylize.load()
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(character.mesh))
    return ms


def arrays(character: Character) -> tuple[np.ndarray, np.ndarray]:
    """Copies of the input's vertices and faces (a Mesh is a view into its living MeshSet)."""
    ms = mesh_set(character)
    mesh = ms.current_mesh()
    return mesh.vertex_matrix().copy(), mesh.face_matrix().copy()


def select_faces(ms: pymeshlab.MeshSet, selected: np.ndarray) -> None:
    """Selects the faces where `selected` is true, through a face quality the filter ignores."""
    mesh = ms.current_mesh()
    copy = pymeshlab.Mesh(
        mesh.vertex_matrix(), mesh.face_matrix(), f_scalar_array=selected.astype(float)
    )
    ms.add_mesh(copy, "marked")
    ms.compute_selection_by_condition_per_face(condselect="fq > 0.5")
    assert ms.current_mesh().selected_face_number() == int(selected.sum())


def apply(ms: pymeshlab.MeshSet, **params) -> dict:
    """The SD filter on the current mesh (a set it refuses may be dropped: sdstylize.failsafe)."""
    return ms.apply_filter(sdstylize.FILTER, **params)


def stylize(
    character: Character, ms: pymeshlab.MeshSet | None = None, **params: float
) -> tuple[pymeshlab.MeshSet, dict, np.ndarray]:
    """Runs the filter; returns the set, the filter's report and the output vertices."""
    ms = ms if ms is not None else mesh_set(character)
    params = {"skeleton_file": str(character.skeleton), "template": character.template} | params
    report = apply(ms, **params)
    return ms, report, ms.current_mesh().vertex_matrix().copy()


def uniform_laplacian(faces: np.ndarray, n: int) -> sp.csr_matrix:
    """(L x)_i = x_i - mean of x over the one-ring (independent of the plugin's)."""
    edges = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = np.vstack([edges, edges[:, ::-1]])
    adjacency = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    adjacency = (adjacency.tocsr() > 0).astype(float)
    degree = np.asarray(adjacency.sum(axis=1)).ravel()
    return sp.identity(n) - sp.diags(1.0 / np.maximum(degree, 1)) @ adjacency


def inverted_faces(before: np.ndarray, after: np.ndarray, faces: np.ndarray) -> int:
    """Folds as the filter counts them (the reference's definition: slivers aside)."""
    return reference_sd.fold_count(before, after, faces)


def sphere_fit(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares sphere: centre, radius and RMS distance of the points to it."""
    a = np.hstack([2 * points, np.ones((len(points), 1))])
    x, *_ = np.linalg.lstsq(a, (points**2).sum(axis=1), rcond=None)
    center = x[:3]
    radius = float(np.sqrt(x[3] + center @ center))
    rms = float(np.sqrt(np.mean((np.linalg.norm(points - center, axis=1) - radius) ** 2)))
    return center, radius, rms
