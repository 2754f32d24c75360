"""Signature marks without a GUI: the faces the filter's stretch and enlarge factors emphasize.

The filter reads the marks from the mesh's face selection. Each source below turns into a
boolean per face of the input mesh; several sources are united, and the union becomes the
selection just before the filter runs.

- `ColorMarks`: faces painted a colour. With per-face colour (when the mesh has it and the
  `source` is "auto" or "face") a face is marked when its colour matches; with per-vertex
  colour, when all three of its vertices match (so the marked faces cover the painted
  vertices and do not spill one ring beyond them). A colour matches when every RGB channel is
  within `tolerance` (0-255) of the wanted one.
- `FaceIndexMarks`: a file of face indices (0-based, whitespace or comma separated, '#'
  comments), or a JSON list of them.
- `BoxMarks` / `SphereMarks`: the faces lying entirely inside an axis-aligned box or a ball
  (all three corners inside: both are convex, so then the whole triangle is).
- `PickedPointsMarks`: a MeshLab picked-points file (.pp, written by the "PickPoints" editing
  tool). Every active point marks the faces that come within `radius` of it (exact point to
  triangle distance), and always the one face nearest to it, so a point is never lost. The
  radius is in mesh units and defaults to 2% of the bounding-box diagonal. A point farther
  than that from the whole mesh is an error: the file belongs to another mesh, or to another
  scale or placement of it.
"""

from __future__ import annotations

import json
import math
import os
import re
import xml.etree.ElementTree as ElementTree
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol

import numpy as np
import pymeshlab
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from . import geometry, meshio

ATTRIBUTE = "sdstylize_mark"
"""The custom per-face attribute that carries the marks into MeshLab's selection."""
DEFAULT_RADIUS_FRACTION = 0.02
"""A picked point's default radius, as a fraction of the mesh's bounding-box diagonal."""


class MarksError(ValueError):
    """A marks source cannot be applied to a mesh; the message names the source and the fix."""


class MarkSource(Protocol):
    def faces(self, mesh: pymeshlab.Mesh) -> NDArray[np.bool_]:
        """The marked faces of `mesh`, one boolean per face."""
        ...

    def describe(self) -> str:
        """One line for reports."""
        ...


@dataclass(frozen=True)
class ColorMarks:
    color: tuple[int, int, int]
    tolerance: int = 8
    source: Literal["auto", "face", "vertex"] = "auto"

    def __post_init__(self) -> None:
        if len(self.color) != 3 or not all(0 <= c <= 255 for c in self.color):
            raise MarksError(f"a marks colour is three integers in [0, 255], not {self.color}")
        if not 0 <= self.tolerance <= 255:
            raise MarksError(f"the colour tolerance must be in [0, 255], not {self.tolerance}")

    def faces(self, mesh: pymeshlab.Mesh) -> NDArray[np.bool_]:
        wanted = np.asarray(self.color, dtype=np.float64)
        use_face = self.source == "face" or (self.source == "auto" and _painted(mesh, "face"))
        if use_face:
            if not _painted(mesh, "face"):
                raise MarksError(
                    "--marks-color on face colours: the mesh has no per-face colours (or all "
                    "faces have one colour); paint the faces, or use the vertex colours"
                )
            return self._matches(mesh.face_color_matrix(), wanted)
        if not _painted(mesh, "vertex"):
            raise MarksError(
                "--marks-color: the mesh has neither per-face nor per-vertex colours that "
                "differ (nothing is painted); paint the marks (MeshLab's Z-painting tool) and "
                "save the colours with the mesh"
            )
        painted = self._matches(mesh.vertex_color_matrix(), wanted)
        return painted[mesh.face_matrix()].all(axis=1)

    def _matches(self, rgba: NDArray[np.float64], wanted: NDArray[np.float64]) -> NDArray[np.bool_]:
        rgb = np.rint(rgba[:, :3] * 255.0)
        return np.all(np.abs(rgb - wanted) <= self.tolerance, axis=1)

    def describe(self) -> str:
        r, g, b = self.color
        return f"colour #{r:02x}{g:02x}{b:02x} (tolerance {self.tolerance}, {self.source})"


def _painted(mesh: pymeshlab.Mesh, element: Literal["face", "vertex"]) -> bool:
    """Whether the mesh has colours of that element that say something: MeshLab enables
    colours on many imports (OBJ materials, PLY, meshes built from arrays) with every element
    the same colour, which marks nothing."""
    if element == "face":
        if not mesh.has_face_color():
            return False
        colors = mesh.face_color_matrix()
    else:
        if not mesh.has_vertex_color():
            return False
        colors = mesh.vertex_color_matrix()
    return bool(len(colors)) and bool(np.any(colors != colors[0]))


@dataclass(frozen=True, eq=False)
class FaceIndexMarks:
    """Faces given by index; `from_file` reads them from a file (see the module docstring)."""

    indices: NDArray[np.int64]
    origin: str = "given indices"

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> FaceIndexMarks:
        return cls(read_face_indices(path), f"face indices from {path}")

    def faces(self, mesh: pymeshlab.Mesh) -> NDArray[np.bool_]:
        indices = np.asarray(self.indices, dtype=np.int64)
        count = mesh.face_number()
        bad = indices[(indices < 0) | (indices >= count)]
        if bad.size:
            raise MarksError(
                f"{self.origin}: face index {int(bad[0])} is out of range: the mesh has {count} "
                f"faces (0 to {count - 1}); the indices belong to another mesh, or are 1-based"
            )
        marked = np.zeros(count, dtype=bool)
        marked[indices] = True
        return marked

    def describe(self) -> str:
        return f"{self.origin} ({len(self.indices)})"


def read_face_indices(path: str | os.PathLike[str]) -> NDArray[np.int64]:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise MarksError(f"cannot read the face index file {path}: {error.strerror}") from None
    if text.lstrip().startswith("["):
        try:
            values = json.loads(text)
        except json.JSONDecodeError as error:
            raise MarksError(f"{path}: not a JSON list of face indices: {error}") from None
        tokens = values if isinstance(values, list) else [values]
    else:
        body = "\n".join(line.split("#", 1)[0] for line in text.splitlines())
        tokens = [t for t in re.split(r"[\s,]+", body) if t]
    indices = []
    for token in tokens:
        try:
            value = int(token) if not isinstance(token, float) else None
        except (TypeError, ValueError):
            value = None
        if value is None:
            raise MarksError(f"{path}: {token!r} is not a face index (a whole number)")
        indices.append(value)
    return np.asarray(indices, dtype=np.int64)


@dataclass(frozen=True)
class BoxMarks:
    low: tuple[float, float, float]
    high: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not all(lo <= hi for lo, hi in zip(self.low, self.high, strict=True)):
            raise MarksError(
                f"the marks box's low corner {self.low} must be below its high corner "
                f"{self.high} on every axis"
            )

    def faces(self, mesh: pymeshlab.Mesh) -> NDArray[np.bool_]:
        v = mesh.vertex_matrix()
        inside = np.all((v >= self.low) & (v <= self.high), axis=1)
        return inside[mesh.face_matrix()].all(axis=1)

    def describe(self) -> str:
        return f"box {list(self.low)} to {list(self.high)}"


@dataclass(frozen=True)
class SphereMarks:
    center: tuple[float, float, float]
    radius: float

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise MarksError(f"the marks sphere's radius must be positive, not {self.radius}")

    def faces(self, mesh: pymeshlab.Mesh) -> NDArray[np.bool_]:
        v = mesh.vertex_matrix()
        inside = ((v - self.center) ** 2).sum(axis=1) <= self.radius**2
        return inside[mesh.face_matrix()].all(axis=1)

    def describe(self) -> str:
        return f"sphere at {list(self.center)} of radius {self.radius:g}"


@dataclass(frozen=True, eq=False)
class PickedPointsMarks:
    """Faces near picked points; `from_file` reads a MeshLab .pp file. `radius` is in mesh
    units (None: 2% of the mesh's bounding-box diagonal)."""

    points: tuple[tuple[str, tuple[float, float, float]], ...]
    radius: float | None = None
    origin: str = "given points"

    def __post_init__(self) -> None:
        if self.radius is not None and not self.radius >= 0:
            raise MarksError(f"the picked points' radius must be >= 0, not {self.radius}")
        if not self.points:
            raise MarksError(f"{self.origin}: no picked point")

    @classmethod
    def from_file(
        cls, path: str | os.PathLike[str], radius: float | None = None
    ) -> PickedPointsMarks:
        points = tuple((name, tuple(p.tolist())) for name, p in read_picked_points(path))
        return cls(points, radius, f"picked points from {path}")  # type: ignore[arg-type]

    def faces(self, mesh: pymeshlab.Mesh) -> NDArray[np.bool_]:
        vertices = mesh.vertex_matrix()
        faces = mesh.face_matrix().astype(np.int64)
        diagonal = geometry.bounding_box_diagonal(vertices)
        radius = DEFAULT_RADIUS_FRACTION * diagonal if self.radius is None else self.radius
        # A face has a point within `radius` only if one of its corners is within `radius`
        # plus its longest edge: those faces are the exact test's candidates.
        edges = vertices[faces[:, [1, 2, 0]]] - vertices[faces]
        longest = float(np.sqrt((edges**2).sum(axis=2)).max())
        tree = cKDTree(vertices)
        rings = _VertexFaces(faces, len(vertices))
        marked = np.zeros(len(faces), dtype=bool)
        for name, position in self.points:
            point = np.asarray(position, dtype=np.float64)
            near = np.asarray(tree.query_ball_point(point, radius + longest), dtype=np.int64)
            candidates = rings.faces_around(near)
            if candidates.size == 0:
                distance, _ = tree.query(point)
                raise MarksError(self._too_far(name, point, float(distance), radius))
            tri = faces[candidates]
            p = np.broadcast_to(point, (len(candidates), 3))
            closest, _ = geometry.closest_points_on_triangles(
                p, vertices[tri[:, 0]], vertices[tri[:, 1]], vertices[tri[:, 2]]
            )
            distance = np.sqrt(((closest - p) ** 2).sum(axis=1))
            if distance.min() > radius:
                raise MarksError(self._too_far(name, point, float(distance.min()), radius))
            marked[candidates[distance <= radius]] = True
            marked[candidates[np.argmin(distance)]] = True
        return marked

    def _too_far(self, name: str, point: NDArray[np.float64], distance: float, r: float) -> str:
        return (
            f"{self.origin}: picked point {name!r} at {point.tolist()} is {distance:.4g} away from "
            f"the mesh, farther than the radius {r:.4g}: the file belongs to another mesh (or "
            "another scale or placement of it); pick the points on this mesh, or raise "
            "--marks-radius"
        )

    def describe(self) -> str:
        radius = (
            f"{DEFAULT_RADIUS_FRACTION:.0%} of the diagonal" if self.radius is None else self.radius
        )
        return f"{self.origin} ({len(self.points)}, radius {radius})"


def read_picked_points(path: str | os.PathLike[str]) -> list[tuple[str, NDArray[np.float64]]]:
    """The active points of a MeshLab .pp file, as (name, position) pairs.

    The format: ``<PickedPoints><point x=".." y=".." z=".." active="1" name=".."/>...``
    (MeshLab also writes a DocumentData header and a possibly empty "active" attribute).
    """
    path = Path(path)
    try:
        root = ElementTree.parse(path).getroot()
    except FileNotFoundError:
        raise MarksError(f"picked points file {path} does not exist") from None
    except ElementTree.ParseError as error:
        raise MarksError(f"{path} is not a MeshLab picked points file (XML): {error}") from None
    if root.tag != "PickedPoints":
        raise MarksError(f"{path}: the root element is <{root.tag}>, not <PickedPoints>")
    points = []
    for index, element in enumerate(root.iter("point")):
        if element.get("active", "1").strip() in {"0", "false"}:
            continue
        name = element.get("name") or f"#{index}"
        try:
            position = np.array([float(element.get(axis, "nan")) for axis in "xyz"])
        except ValueError:
            position = np.array([math.nan] * 3)
        if not np.isfinite(position).all():
            raise MarksError(f"{path}: point {name!r} needs numeric x, y and z attributes")
        points.append((name, position))
    if not points:
        raise MarksError(f"{path} has no active picked point")
    return points


class _VertexFaces:
    """The faces around each vertex, in compressed rows."""

    def __init__(self, faces: NDArray[np.int64], count: int) -> None:
        corners = faces.ravel()
        self.ring = np.argsort(corners, kind="stable") // 3
        self.start = np.concatenate([[0], np.cumsum(np.bincount(corners, minlength=count))])

    def faces_around(self, vertices: NDArray[np.int64]) -> NDArray[np.int64]:
        """The distinct faces that touch any of `vertices`."""
        counts = self.start[vertices + 1] - self.start[vertices]
        offsets = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
        return np.unique(self.ring[np.repeat(self.start[vertices], counts) + offsets])


def marked_faces(
    mesh: pymeshlab.Mesh, sources: Sequence[MarkSource] | NDArray[np.bool_] | NDArray[np.int64]
) -> NDArray[np.bool_]:
    """The union of the sources' marks over the faces of `mesh`. An array is taken as the
    marks themselves: booleans per face, or face indices."""
    count = mesh.face_number()
    if isinstance(sources, np.ndarray):
        if sources.dtype == bool:
            if sources.shape != (count,):
                raise MarksError(
                    f"boolean marks need one value per face ({count}), not {len(sources)}"
                )
            return sources.copy()
        indices = sources.astype(np.int64).ravel()
        if indices.size and (indices.min() < 0 or indices.max() >= count):
            raise MarksError(f"marked face indices must be in [0, {count - 1}]")
        marked = np.zeros(count, dtype=bool)
        marked[indices] = True
        return marked
    marked = np.zeros(count, dtype=bool)
    for source in sources:
        marked |= source.faces(mesh)
    return marked


def select(meshes: pymeshlab.MeshSet, marked: NDArray[np.bool_]) -> None:
    """Make `marked` the current mesh's face selection (the filter's signature marks), via a
    custom face attribute and MeshLab's per-face condition selection."""
    mesh = meshes.current_mesh()
    if marked.shape != (mesh.face_number(),):
        raise MarksError(f"{len(marked)} marks for a mesh of {mesh.face_number()} faces")
    with meshio.refusals_as(lambda e: MarksError(f"cannot select the marks: {meshio.one_line(e)}")):
        if not marked.any():
            meshes.set_selection_none()
            return
        mesh.add_face_custom_scalar_attribute(marked.astype(np.float64), ATTRIBUTE)
        meshes.compute_selection_by_condition_per_face(condselect=f"{ATTRIBUTE} > 0.5")
