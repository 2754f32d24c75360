"""The four checks of a clean SD result on a real character (issue 9), measured independently
of the filter's own diagnostics.

- seams closed: input vertices at one position (within 1e-7 of the bbox diagonal: the copies
  a UV or normal seam makes) end at one position, within 1e-4 of the output height;
- parts attached: each connected part (after welding those copies) that touched or nearly
  touched the rest (gap <= 2% of the height) has a gap to the rest that grows by at most 2% of
  the output height beyond the input gap scaled to the output's size. Gaps are point-to-surface
  distances (a low-poly part rests on a big triangle's inside, far from its corners);
- no folds: at most 0.1% of the faces inverted (their normal turned by more than 90 degrees;
  faces that are slivers in the input are skipped, as the filter's is_sliver_face does);
- reads SD: the filter found the expected template, the head's share of the figure (the bbox
  diagonal of the head bone's vertices over the whole bbox diagonal) grew at least 1.5 times,
  and the measured head proportion stays above 1.1. A biped's head must also stand over its
  body: its head joint within 15% of the height of the vertical through the pelvis (a head
  fitted on a raised hand or a hammer's handle is the wrong skeleton, whatever the template).

Next to the four checks, the legs' share of the figure (the vertical extent of the leg bones'
vertices over the height), output over input: at the defaults it must shrink (issue 9: "its
legs get shorter relative to its height").

Heights are extents along the character's up axis. `run` loads a file as it comes, runs the
filter at its defaults with no skeleton file and measures all four.
"""

from __future__ import annotations

import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymeshlab
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from . import FILTER, geometry, load, render
from .meshio import PYMESHLAB_ERRORS, one_line
from .skeleton import BONES, Skeleton

COINCIDENT = 1e-7
"""Input vertices closer than this fraction of the bbox diagonal are one point (a seam)."""
SEAM_TOLERANCE = 1e-4
"""The copies of a point may end this fraction of the output height apart."""
TOUCHING = 0.02
"""A part this close to the rest (fraction of the height) is attached, and may drift as much."""
FOLD_SHARE = 0.001
"""At most this share of the faces may be inverted."""
HEAD_SHARE_GROWTH = 1.5
HEAD_PROPORTION_FLOOR = 1.1
HEAD_OVER_BODY = 0.15
"""A biped's head joint lies at most this fraction of the height off the pelvis' vertical (the
corpus' bipeds: 0.01 to 0.14; thor's head on the hand holding his hammer: 0.20, a fit the filter
no longer takes)."""
LEG_BONES = {
    "biped": ("hip", "thigh", "shin", "foot"),
    "quadruped": ("thigh", "shin", "hind_foot", "upper_arm", "forearm", "front_foot"),
}
"""The bones of the legs, each side's (a biped's hip bone leads from the pelvis to the top of
its leg; a quadruped's hip bone and scapula lie inside its body)."""
SLIVER = 0.02
"""A face whose height is below this fraction of its longest edge (plugin's is_sliver_face)."""

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Quality:
    """Each check's verdict and the number it rests on."""

    seams_closed: bool
    seam_gap: float
    """The widest distance between copies of one input point, over the output height."""
    parts_attached: bool
    part_drift: float
    """The most a touching part's gap grew beyond its scaled input gap, over the output height."""
    parts: int
    """Connected parts after welding the seams."""
    no_folds: bool
    folds: int
    faces: int
    reads_sd: bool
    template: str
    expected_template: str
    head_share_ratio: float
    head_proportion: float
    head_offset: float = 0.0
    """A biped's head joint off the vertical through its pelvis, over the height (0 otherwise)."""
    legs_share_ratio: float = 0.0
    """The legs' share of the height, output over input (reported, not one of the four checks)."""

    @property
    def clean(self) -> bool:
        return self.seams_closed and self.parts_attached and self.no_folds and self.reads_sd

    def failures(self) -> list[str]:
        """Each failed check with its number, in words."""
        reasons = []
        if not self.seams_closed:
            reasons.append(f"seams open by {self.seam_gap:.3g} of the height")
        if not self.parts_attached:
            reasons.append(f"a part drifted off by {self.part_drift:.3g} of the height")
        if not self.no_folds:
            reasons.append(f"{self.folds} of {self.faces} faces folded")
        if self.template != self.expected_template:
            reasons.append(f"template {self.template}, not {self.expected_template}")
        if not self.head_share_ratio >= HEAD_SHARE_GROWTH:
            reasons.append(f"head share grew {self.head_share_ratio:.2f}x (< {HEAD_SHARE_GROWTH})")
        if not self.head_proportion > HEAD_PROPORTION_FLOOR:
            reasons.append(f"measured head proportion {self.head_proportion:.2f}")
        if not self.head_offset <= HEAD_OVER_BODY:
            reasons.append(f"head {self.head_offset:.2f} of the height off the body")
        return reasons


def height(vertices: Array, up: Array) -> float:
    along = vertices @ up
    return float(along.max() - along.min())


def _diagonal(points: Array) -> float:
    return float(np.linalg.norm(points.max(axis=0) - points.min(axis=0))) if len(points) else 0.0


def coincident_pairs(vertices: Array) -> NDArray[np.int64]:
    """(P, 2) index pairs of vertices within COINCIDENT of the bbox diagonal of each other."""
    tolerance = COINCIDENT * _diagonal(vertices)
    return cKDTree(vertices).query_pairs(max(tolerance, 1e-300), output_type="ndarray")


def seam_gap(before: Array, after: Array, up: Array) -> float:
    pairs = coincident_pairs(before)
    if not len(pairs):
        return 0.0
    gaps = np.linalg.norm(after[pairs[:, 0]] - after[pairs[:, 1]], axis=1)
    return float(gaps.max() / height(after, up))


def welded_parts(vertices: Array, faces: NDArray[np.int64]) -> NDArray[np.int64]:
    """The connected part of each vertex, seam copies joined; -1 for vertices no face uses."""
    pairs = coincident_pairs(vertices)
    edges = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], pairs.reshape(-1, 2)])
    n = len(vertices)
    graph = sp.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    labels = connected_components(graph, directed=False)[1]
    used = np.zeros(n, dtype=bool)
    used[faces.ravel()] = True
    _, part = np.unique(labels[used], return_inverse=True)
    result = np.full(n, -1, dtype=np.int64)
    result[used] = part
    return result


def closest_distances(points: Array, triangles: Array) -> Array:
    """The distance of each point to its own triangle, (K, 3) against (K, 3, 3) (the
    closest-point regions of Ericson's Real-Time Collision Detection, 5.1.5, vectorised)."""
    p = points
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    ab, ac = b - a, c - a
    ap, bp, cp = p - a, p - b, p - c
    d1, d2 = (ab * ap).sum(-1), (ac * ap).sum(-1)
    d3, d4 = (ab * bp).sum(-1), (ac * bp).sum(-1)
    d5, d6 = (ab * cp).sum(-1), (ac * cp).sum(-1)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2

    def ratio(num: Array, den: Array) -> Array:
        safe = np.where(den != 0, den, 1.0)
        return np.where(den != 0, num / safe, 0.0)

    denominator = va + vb + vc
    v, w = ratio(vb, denominator), ratio(vc, denominator)
    closest = a + v[:, None] * ab + w[:, None] * ac  # inside the face
    # The edges, where the point projects outside the face.
    t = np.clip(ratio(d1, d1 - d3), 0, 1)
    closest = np.where(((vc <= 0) & (d1 >= 0) & (d3 <= 0))[:, None], a + t[:, None] * ab, closest)
    t = np.clip(ratio(d2, d2 - d6), 0, 1)
    closest = np.where(((vb <= 0) & (d2 >= 0) & (d6 <= 0))[:, None], a + t[:, None] * ac, closest)
    t = np.clip(ratio(d4 - d3, (d4 - d3) + (d5 - d6)), 0, 1)
    edge_bc = (va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0)
    closest = np.where(edge_bc[:, None], b + t[:, None] * (c - b), closest)
    # The corners last: they win over the edges whose conditions they also meet.
    closest = np.where(((d1 <= 0) & (d2 <= 0))[:, None], a, closest)
    closest = np.where(((d3 >= 0) & (d4 <= d3))[:, None], b, closest)
    closest = np.where(((d6 >= 0) & (d5 <= d6))[:, None], c, closest)
    return np.linalg.norm(p - closest, axis=1)


def point_triangle_distances(points: Array, triangles: Array) -> Array:
    """Each point's distance to the nearest of the (T, 3, 3) triangles."""
    best = np.full(len(points), np.inf)
    if not len(triangles):
        return best
    chunk = max(1, 1_000_000 // len(triangles))
    for start in range(0, len(points), chunk):
        p = points[start : start + chunk]
        pairs = closest_distances(
            np.repeat(p, len(triangles), axis=0), np.tile(triangles, (len(p), 1, 1))
        )
        best[start : start + chunk] = pairs.reshape(len(p), len(triangles)).min(axis=1)
    return best


def surface_gap(points: Array, others: Array, triangles: Array) -> float:
    """The least distance from `points` to the `triangles` (whose corners are `others`):
    only the triangles that can beat the nearest corner are measured."""
    if not len(points) or not len(triangles):
        return np.inf
    bound = float(cKDTree(others).query(points)[0].min())
    centres = triangles.mean(axis=1)
    radii = np.linalg.norm(triangles - centres[:, None], axis=2).max(axis=1)
    near = cKDTree(centres).query_ball_point(points, bound + radii.max())
    rows = np.repeat(np.arange(len(points)), [len(n) for n in near])
    columns = np.concatenate([np.asarray(n, dtype=np.int64) for n in near])
    keep = np.linalg.norm(points[rows] - centres[columns], axis=1) - radii[columns] <= bound
    rows, columns = rows[keep], columns[keep]
    if not len(rows):
        return bound
    return float(min(bound, closest_distances(points[rows], triangles[columns]).min()))


def part_gaps(vertices: Array, faces: NDArray[np.int64], part: NDArray[np.int64]) -> Array:
    """Each part's gap to the rest of the mesh: the least distance from a vertex of one to a
    face of the other, both ways."""
    face_part = part[faces[:, 0]]
    count = int(part.max()) + 1 if len(part) else 0
    gaps = np.full(count, np.inf)
    if count < 2:
        return gaps
    for k in range(count):
        mine, others = part == k, (part >= 0) & (part != k)
        gaps[k] = min(
            surface_gap(vertices[mine], vertices[others], vertices[faces[face_part != k]]),
            surface_gap(vertices[others], vertices[mine], vertices[faces[face_part == k]]),
        )
    return gaps


def part_drift(
    before: Array, after: Array, faces: NDArray[np.int64], up: Array
) -> tuple[float, int]:
    """The most a touching part's gap grew beyond its scaled input gap (fraction of the output
    height), and the number of parts."""
    part = welded_parts(before, faces)
    count = int(part.max()) + 1
    if count < 2:
        return 0.0, count
    h0, h1 = height(before, up), height(after, up)
    g0, g1 = part_gaps(before, faces, part), part_gaps(after, faces, part)
    touching = g0 <= TOUCHING * h0
    if not touching.any():
        return 0.0, count
    return float((g1[touching] / h1 - g0[touching] / h0).max()), count


def face_normals(vertices: Array, faces: NDArray[np.int64]) -> Array:
    p = vertices[faces]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def sliver_faces(vertices: Array, faces: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Faces whose height on their longest edge is below SLIVER of it (is_sliver_face)."""
    p = vertices[faces]
    longest = np.max([((p[:, (k + 1) % 3] - p[:, k]) ** 2).sum(1) for k in range(3)], axis=0)
    return np.linalg.norm(face_normals(vertices, faces), axis=1) < SLIVER * longest


def crushed_share(before: Array, after: Array, faces: NDArray[np.int64]) -> float:
    """The share of faces whose output area is under 5% of their input area, scaled by the
    square of the output's size over the input's (largest bbox side): a fold repair that
    collapses a region into a spike or a sheet crushes its faces."""
    size = np.ptp(after, axis=0).max() / np.ptp(before, axis=0).max()
    area_in = np.linalg.norm(face_normals(before, faces), axis=1) * size**2
    area_out = np.linalg.norm(face_normals(after, faces), axis=1)
    real = area_in > 0
    return float((area_out[real] < 0.05 * area_in[real]).mean())


def inverted_faces(before: Array, after: Array, faces: NDArray[np.int64]) -> int:
    """Faces of non-zero area whose normal turned by more than 90 degrees, input slivers aside."""
    n0, n1 = face_normals(before, faces), face_normals(after, faces)
    real = (np.linalg.norm(n0, axis=1) > 0) & (np.linalg.norm(n1, axis=1) > 0)
    turned = np.einsum("fk,fk->f", n0, n1) < 0
    return int((turned & real & ~sliver_faces(before, faces)).sum())


def nearest_bones(vertices: Array, skeleton: Skeleton) -> NDArray[np.str_]:
    """Each vertex's nearest bone (by distance to the bone's segment), by name."""
    bones = BONES[skeleton.template]
    distances = np.stack(
        [
            geometry.segment_distances(vertices, skeleton.joints[p], skeleton.joints[c])
            for p, c in bones.values()
        ]
    )
    return np.array(list(bones))[distances.argmin(axis=0)]


def head_vertices(vertices: Array, skeleton: Skeleton) -> NDArray[np.bool_]:
    """The vertices nearer to the head bone's segment than to any other bone's."""
    return nearest_bones(vertices, skeleton) == "head"


def legs_share_ratio(before: Array, after: Array, skeleton: Skeleton, up: Array) -> float:
    """(vertical extent of the leg bones' vertices / height) of the output over the same of the
    input: below 1 when the legs got shorter relative to the figure."""
    names = [f"{side}_{bone}" for bone in LEG_BONES[skeleton.template] for side in "lr"]
    legs = np.isin(nearest_bones(before, skeleton), names)
    if not legs.any():
        return 0.0
    share_in = np.ptp(before[legs] @ up) / height(before, up)
    share_out = np.ptp(after[legs] @ up) / height(after, up)
    return float(share_out / share_in) if share_in > 0 else 0.0


def head_share_ratio(before: Array, after: Array, skeleton: Skeleton) -> float:
    """(head bbox diagonal / whole bbox diagonal) of the output over the same of the input."""
    head = head_vertices(before, skeleton)
    if not head.any():
        return 0.0
    share_in = _diagonal(before[head]) / _diagonal(before)
    share_out = _diagonal(after[head]) / _diagonal(after)
    return float(share_out / share_in) if share_in > 0 else 0.0


def head_offset(vertices: Array, skeleton: Skeleton, up: Array) -> float:
    """How far a biped's head joint lies off the vertical through its pelvis, over the height
    of `vertices`; 0 for a quadruped, whose head is ahead of its body."""
    if skeleton.template != "biped":
        return 0.0
    away = skeleton.joints["head"] - skeleton.joints["pelvis"]
    return float(np.linalg.norm(away - (away @ up) * up) / height(vertices, up))


def measure(
    before: Array,
    after: Array,
    faces: NDArray[np.int64],
    *,
    up: Array,
    expected_template: str,
    skeleton: Skeleton,
    head_proportion: float,
) -> Quality:
    """The four checks on one run: `skeleton` is the one the filter used (saved), and
    `head_proportion` the filter's measured_head_proportion of its output."""
    gap = seam_gap(before, after, up)
    drift, parts = part_drift(before, after, faces, up)
    folds = inverted_faces(before, after, faces)
    share = head_share_ratio(before, after, skeleton)
    offset = head_offset(before, skeleton, up)
    legs = legs_share_ratio(before, after, skeleton, up)
    reads = (
        skeleton.template == expected_template
        and share >= HEAD_SHARE_GROWTH
        and head_proportion > HEAD_PROPORTION_FLOOR
        and offset <= HEAD_OVER_BODY
    )
    return Quality(
        seams_closed=gap <= SEAM_TOLERANCE,
        seam_gap=gap,
        parts_attached=drift <= TOUCHING,
        part_drift=drift,
        parts=parts,
        no_folds=folds <= FOLD_SHARE * len(faces),
        folds=folds,
        faces=len(faces),
        reads_sd=reads,
        template=skeleton.template,
        expected_template=expected_template,
        head_share_ratio=share,
        head_proportion=head_proportion,
        head_offset=offset,
        legs_share_ratio=legs,
    )


@dataclass(frozen=True)
class Run:
    """One character through the filter: the checks (None if it refused), its error, the
    input and output vertices and faces, the skeleton it used, and the time it took."""

    quality: Quality | None
    error: str | None
    before: Array
    after: Array | None
    faces: NDArray[np.int64]
    skeleton: Skeleton | None
    report: dict
    seconds: float


def run(path: str | Path, *, expected_template: str, up: str) -> Run:
    """Load `path` exactly as it comes, run the filter at its defaults with no skeleton file,
    and measure the four checks. `up` names the character's up axis ("+Y")."""
    load()
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(path))
    mesh = meshes.current_mesh()
    before, faces = mesh.vertex_matrix().copy(), mesh.face_matrix().astype(np.int64)
    with tempfile.TemporaryDirectory() as folder:
        saved = Path(folder) / "skeleton.json"
        start = time.perf_counter()
        try:
            report = meshes.apply_filter(FILTER, save_skeleton_file=str(saved))
        except PYMESHLAB_ERRORS as refusal:
            seconds = time.perf_counter() - start
            return Run(None, one_line(refusal), before, None, faces, None, {}, seconds)
        seconds = time.perf_counter() - start
        skeleton = Skeleton.parse(saved.read_text())
    after = meshes.current_mesh().vertex_matrix().copy()
    quality = measure(
        before,
        after,
        faces,
        up=render.axis(up),
        expected_template=expected_template,
        skeleton=skeleton,
        head_proportion=float(report["measured_head_proportion"]),
    )
    return Run(quality, None, before, after, faces, skeleton, dict(report), seconds)
