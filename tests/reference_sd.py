"""An independent numpy/scipy implementation of the SD stylization (the test oracle).

Written from docs/algorithm.md alone, section by section, so that it can catch bugs in the
C++ plugin: the functions are named after the page's concepts and cite its sections. It is
brute force where the plugin is clever (visibility tests segments against all triangles near
them, in numpy), so it suits meshes of a few thousand vertices. It stops before the fold
repair (section 7), which it does not reproduce: it only counts the folds.

Where the page can be read two ways, the oracle takes this reading:
- `past` (section 6) is computed from the offset target_j is applied to: Eq. 12's grown o',
  not the vertex's o_j (only Eq. 12 can tell them apart).
- Output proportions are measured along the input skeleton's axes, with the input's dominant
  bones.

    result = stylize(vertices, faces, Skeleton.from_file(path), marked_faces, Parameters())
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

Array = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
TemplateName = Literal["biped", "quadruped"]

TIE = 1e-9  # relative distance difference of tied bones (section 2.2)
SEGMENT_EPS = 1e-9  # the segment parameter must lie in (SEGMENT_EPS, 1 - SEGMENT_EPS)
CONE_COS = 0.5  # within 60 degrees of the normal line
CONE_REACH = 2.0  # the cone preference looks at visible bones up to 2 d_vis
MIN_DISTANCE = 1e-6  # d_i >= MIN_DISTANCE * bounding-box diagonal
DEGENERATE = 1e-12  # twice-area <= DEGENERATE * (sum of squared edge lengths): skipped
THRESHOLD = 0.01  # soft weight threshold
STRONG = 0.5  # "w >= 0.5": the vertex belongs to the bone
STUBBY_LIMB = 0.8  # R_j >= 0.8 k_j for hand and feet bones
MARK_COUNTS = 0.25  # a marked vertex counts for bone j when w_j >= 0.25 (section 5)
GAUSS_NEWTON_STEPS = 20
GAUSS_NEWTON_TOL = 1e-10
REFERENCE_VERTICES = 25000  # the smoothing normalisation's evenly meshed surface


# --------------------------------------------------------------------------------------------
# Section 1: templates
# --------------------------------------------------------------------------------------------

# name, parent joint, child joint, label, height-related; "{s}" is the side.
_CENTRAL: dict[str, list[tuple[str, str, str, str, bool]]] = {
    "biped": [
        ("spine_lower", "pelvis", "spine", "B", True),
        ("spine_upper", "spine", "neck", "B", True),
        ("neck", "neck", "head", "B", True),
        ("head", "head", "head_top", "H", True),
    ],
    "quadruped": [
        ("spine_lower", "pelvis", "spine", "B", False),
        ("spine_upper", "spine", "chest", "B", False),
        ("neck", "chest", "head", "B", True),
        ("head", "head", "snout", "H", True),
        ("tail", "pelvis", "tail_tip", "T", False),
    ],
}
_SIDED: dict[str, list[tuple[str, str, str, str, bool]]] = {
    "biped": [
        ("clavicle", "neck", "{s}_shoulder", "S", False),
        ("upper_arm", "{s}_shoulder", "{s}_elbow", "A", False),
        ("forearm", "{s}_elbow", "{s}_wrist", "A", False),
        ("hand", "{s}_wrist", "{s}_hand", "A", False),
        ("hip", "pelvis", "{s}_hip", "P", False),
        ("thigh", "{s}_hip", "{s}_knee", "F", True),
        ("shin", "{s}_knee", "{s}_ankle", "F", True),
        ("foot", "{s}_ankle", "{s}_toe", "F", False),
    ],
    "quadruped": [
        ("scapula", "chest", "{s}_shoulder", "S", False),
        ("upper_arm", "{s}_shoulder", "{s}_elbow", "A", False),
        ("forearm", "{s}_elbow", "{s}_wrist", "A", False),
        ("front_foot", "{s}_wrist", "{s}_front_paw", "A", False),
        ("hip", "pelvis", "{s}_hip", "P", False),
        ("thigh", "{s}_hip", "{s}_knee", "F", True),
        ("shin", "{s}_knee", "{s}_ankle", "F", True),
        ("hind_foot", "{s}_ankle", "{s}_hind_paw", "F", True),
    ],
}


@dataclass(frozen=True)
class Bone:
    """One template bone: it runs from joint `parent` (a_j) to joint `child` (b_j)."""

    name: str
    parent: str
    child: str
    label: str
    height: bool
    mirror: str


def template_bones(template: TemplateName) -> list[Bone]:
    """The template's bones in order (parents first): the central ones, then l_*, then r_*."""
    bones = [Bone(n, a, b, lab, h, n) for n, a, b, lab, h in _CENTRAL[template]]
    for side, other in (("l", "r"), ("r", "l")):
        for n, a, b, lab, h in _SIDED[template]:
            bones.append(
                Bone(f"{side}_{n}", a.format(s=side), b.format(s=side), lab, h, f"{other}_{n}")
            )
    return bones


@dataclass(frozen=True)
class Skeleton:
    """A template's bones laid on joint positions."""

    template: TemplateName
    bones: list[Bone]
    joints: dict[str, Array]

    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Skeleton:
        """Read an "sdstylize-skeleton" JSON file."""
        with open(path) as stream:
            document = json.load(stream)
        joints = {k: np.asarray(v, dtype=np.float64) for k, v in document["joints"].items()}
        return cls(document["template"], template_bones(document["template"]), joints)

    def with_joints(self, joints: dict[str, Array]) -> Skeleton:
        """The same bones on other joint positions."""
        return replace(self, joints=joints)

    @property
    def a(self) -> Array:
        """Parent joints a_j (B x 3)."""
        return np.array([self.joints[b.parent] for b in self.bones])

    @property
    def b(self) -> Array:
        """Child joints b_j (B x 3)."""
        return np.array([self.joints[b.child] for b in self.bones])

    @property
    def d(self) -> Array:
        """Bone vectors d_j = b_j - a_j (B x 3)."""
        return self.b - self.a

    @property
    def lengths(self) -> Array:
        """Bone lengths L_j."""
        return np.linalg.norm(self.d, axis=1)

    @property
    def labels(self) -> NDArray[np.str_]:
        return np.array([b.label for b in self.bones])

    def index(self, name: str) -> int:
        return next(i for i, b in enumerate(self.bones) if b.name == name)

    @property
    def head(self) -> int:
        return self.index("head")

    @property
    def root(self) -> str:
        return self.bones[0].parent

    @property
    def free_end(self) -> BoolArray:
        """Bones whose child joint starts no other bone (section 3)."""
        parents = {b.parent for b in self.bones}
        return np.array([b.child not in parents for b in self.bones])

    @property
    def limb(self) -> BoolArray:
        """Hand and feet bones (labels A and F)."""
        return np.isin(self.labels, ["A", "F"])

    def symmetric_lengths(self) -> Array:
        """l_j = (L_j + L_mirror(j)) / 2 (section 4)."""
        lengths = self.lengths
        mirror = [self.index(b.mirror) for b in self.bones]
        return (lengths + lengths[mirror]) / 2

    def pose(self, scale: Array, turn: Array | None = None) -> dict[str, Array]:
        """Joints with the root fixed and, in bone order, child = parent + scale_j Q_j d_j."""
        turn = np.broadcast_to(np.eye(3), (len(self.bones), 3, 3)) if turn is None else turn
        posed = {self.root: self.joints[self.root].copy()}
        for bone, s, q, d in zip(self.bones, scale, turn, self.d, strict=True):
            posed[bone.child] = posed[bone.parent] + s * (q @ d)
        return posed

    def axes(self) -> tuple[Array, Array]:
        """The (up, lateral) unit axes of section 4."""
        j = self.joints
        if self.template == "biped":
            up = j["head_top"] - (j["l_ankle"] + j["r_ankle"]) / 2
            lateral = j["l_shoulder"] - j["r_shoulder"]
        else:
            paws = (j["l_front_paw"] + j["r_front_paw"] + j["l_hind_paw"] + j["r_hind_paw"]) / 4
            up = (j["pelvis"] + j["chest"]) / 2 - paws
            lateral = (j["l_shoulder"] - j["r_shoulder"]) + (j["l_hip"] - j["r_hip"])
        up = up / np.linalg.norm(up)
        lateral = lateral - (lateral @ up) * up
        return up, lateral / np.linalg.norm(lateral)


def bone_coordinates(vertices: Array, skeleton: Skeleton) -> tuple[Array, Array]:
    """t_j(v) (n x B) and offsets o_j(v) = v - proj_j(v) (n x B x 3) of every vertex."""
    a, d = skeleton.a, skeleton.d
    rel = vertices[:, None, :] - a[None]
    t = np.clip(np.einsum("nbk,bk->nb", rel, d) / np.einsum("bk,bk->b", d, d), 0.0, 1.0)
    projection = a[None] + t[..., None] * d[None]
    return t, vertices[:, None, :] - projection


# --------------------------------------------------------------------------------------------
# Mesh operators
# --------------------------------------------------------------------------------------------


def face_normals(vertices: Array, faces: IntArray) -> Array:
    """Unnormalised face normals (cross products, twice the area long)."""
    p = vertices[faces]
    return np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])


def vertex_normal_lines(vertices: Array, faces: IntArray) -> Array:
    """N_i = the sum of the (unnormalised) cross products of the vertex's faces."""
    normals = np.zeros_like(vertices)
    cross = face_normals(vertices, faces)
    for corner in range(3):
        np.add.at(normals, faces[:, corner], cross)
    return normals


def barycentric_areas(vertices: Array, faces: IntArray) -> Array:
    """A_i: a third of each incident face's area; for loose vertices (no non-degenerate face)
    and unreferenced ones, the mean of the other vertices' areas."""
    area = np.linalg.norm(face_normals(vertices, faces), axis=1) / 2
    areas = np.bincount(faces.ravel(), np.repeat(area / 3, 3), minlength=len(vertices))
    keep = non_degenerate(vertices, faces)
    loose = np.bincount(faces[keep].ravel(), minlength=len(vertices)) == 0
    if loose.any() and not loose.all():
        areas[loose] = areas[~loose].mean()
    return areas


def non_degenerate(vertices: Array, faces: IntArray) -> BoolArray:
    """Faces whose twice-area exceeds DEGENERATE times the sum of their squared edges."""
    p = vertices[faces]
    edges = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 1], p[:, 0] - p[:, 2]], axis=1)
    twice_area = np.linalg.norm(face_normals(vertices, faces), axis=1)
    return twice_area > DEGENERATE * np.einsum("fek,fek->f", edges, edges)


def cotangent_stiffness(vertices: Array, faces: IntArray) -> sp.csr_array:
    """C with C_ij = -(cot alpha + cot beta) / 2 and rows summing to 0 (section 2.5)."""
    keep = non_degenerate(vertices, faces)
    f = faces[keep]
    p = vertices[f]
    twice_area = np.linalg.norm(face_normals(vertices, f), axis=1)
    rows, cols, vals = [], [], []
    for corner in range(3):  # the angle at `corner` is opposite the edge (j, k)
        nxt, prv = (corner + 1) % 3, (corner + 2) % 3
        j, k = f[:, nxt], f[:, prv]
        u, w = p[:, nxt] - p[:, corner], p[:, prv] - p[:, corner]
        half_cot = np.einsum("fk,fk->f", u, w) / twice_area / 2
        rows += [j, k, j, k]
        cols += [k, j, j, k]
        vals += [-half_cot, -half_cot, half_cot, half_cot]
    n = len(vertices)
    return sp.csr_array(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    )


def edges_of(faces: IntArray) -> IntArray:
    """The mesh's distinct undirected edges (E x 2, smaller index first)."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def uniform_laplacian(n: int, faces: IntArray) -> sp.csr_array:
    """(L x)_i = x_i - mean of x over the one-ring (zero rows for isolated vertices)."""
    e = edges_of(faces)
    adjacency = sp.csr_array(
        (np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n)
    )
    degree = adjacency.sum(axis=1)
    inverse = np.divide(1.0, degree, out=np.zeros(n), where=degree > 0)
    return (
        sp.diags_array((degree > 0).astype(float)) - sp.diags_array(inverse) @ adjacency
    ).tocsr()


def surface_area(vertices: Array, faces: IntArray) -> float:
    return float(np.linalg.norm(face_normals(vertices, faces), axis=1).sum() / 2)


def bbox_diagonal(vertices: Array) -> float:
    return float(np.linalg.norm(vertices.max(axis=0) - vertices.min(axis=0)))


# --------------------------------------------------------------------------------------------
# Section 2: bone weights
# --------------------------------------------------------------------------------------------


def segments_blocked(
    origins: Array,
    ends: Array,
    owners: IntArray,
    vertices: Array,
    faces: IntArray,
    chunk: int = 32,
    cells: int = 32,
) -> BoolArray:
    """Whether each segment origin -> end crosses a triangle not incident to its owner vertex.

    Moller-Trumbore, counting hits with segment parameter strictly inside (1e-9, 1 - 1e-9) and
    barycentrics u, v >= 0, u + v <= 1. Brute force over spatially sorted chunks of segments:
    only the triangles whose bounding box meets the chunk's are tested, and a plane-side test
    (with slack) picks the candidate pairs; both only prune pairs Moller-Trumbore rejects.
    """
    p0 = vertices[faces[:, 0]]
    e1 = vertices[faces[:, 1]] - p0
    e2 = vertices[faces[:, 2]] - p0
    normal = np.cross(e1, e2)
    offset = np.einsum("fk,fk->f", normal, p0)
    diagonal = bbox_diagonal(vertices)
    slack = 1e-6 * np.linalg.norm(normal, axis=1) * diagonal
    corners = vertices[faces]
    low, high = corners.min(axis=1), corners.max(axis=1)
    cell = np.floor((origins + ends) / 2 / (diagonal / cells)).astype(np.int64)
    order = np.lexsort(cell.T[::-1])
    blocked = np.zeros(len(origins), dtype=bool)
    for start in range(0, len(origins), chunk):
        index = order[start : start + chunk]
        o, e = origins[index], ends[index]
        lo, hi = np.minimum(o, e).min(axis=0), np.maximum(o, e).max(axis=0)
        near = np.flatnonzero(((high >= lo) & (low <= hi)).all(axis=1))
        s0 = o @ normal[near].T - offset[near]
        s1 = e @ normal[near].T - offset[near]
        tol = slack[near]
        seg, tri = np.nonzero((np.minimum(s0, s1) <= tol) & (np.maximum(s0, s1) >= -tol))
        tri = near[tri]
        incident = (faces[tri] == owners[index[seg]][:, None]).any(axis=1)
        seg, tri = seg[~incident], tri[~incident]
        direction = e[seg] - o[seg]
        pvec = np.cross(direction, e2[tri])
        det = np.einsum("pk,pk->p", e1[tri], pvec)
        ok = det != 0
        inv = np.divide(1.0, det, out=np.zeros_like(det), where=ok)
        tvec = o[seg] - p0[tri]
        u = np.einsum("pk,pk->p", tvec, pvec) * inv
        qvec = np.cross(tvec, e1[tri])
        v = np.einsum("pk,pk->p", direction, qvec) * inv
        s = np.einsum("pk,pk->p", e2[tri], qvec) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (s > SEGMENT_EPS) & (s < 1 - SEGMENT_EPS)
        blocked[index[np.unique(seg[hit])]] = True
    return blocked


def _ties(distance: Array, best: Array) -> BoolArray:
    """Distances within the relative tie tolerance of `best` (per row)."""
    return np.abs(distance - best[:, None]) <= TIE * np.maximum(distance, best[:, None])


@dataclass(frozen=True)
class NearestBones:
    """Per vertex: the bone set P (as a mask), its distance d and whether it saw a bone."""

    nearest: BoolArray
    distance: Array
    sees: BoolArray


def nearest_visible_bones(vertices: Array, faces: IntArray, skeleton: Skeleton) -> NearestBones:
    """Section 2.2-2.3: the nearest visible bone(s), cone preference, head rule, fallbacks."""
    n, bones = len(vertices), len(skeleton.bones)
    _, offsets = bone_coordinates(vertices, skeleton)
    distance = np.linalg.norm(offsets, axis=2)
    ends = vertices[:, None, :] - offsets  # proj_j(v)
    visible = np.zeros((n, bones), dtype=bool)
    tested = np.zeros((n, bones), dtype=bool)
    order = np.argsort(distance, axis=1, kind="stable")
    owners = np.arange(n)

    def test(rows: IntArray, cols: IntArray) -> None:
        blocked = segments_blocked(vertices[rows], ends[rows, cols], rows, vertices, faces)
        visible[rows, cols] = ~blocked
        tested[rows, cols] = True

    # The nearest visible bone: bones in order of distance until one is visible.
    for rank in range(bones):
        pending = owners[~visible.any(axis=1)]
        if not len(pending):
            break
        test(pending, order[pending, rank])
    sees = visible.any(axis=1)
    d_vis = np.where(visible, distance, np.inf).min(axis=1)
    # Every bone within the cone preference's reach must be tested too.
    reach = (distance <= CONE_REACH * d_vis[:, None]) & ~tested & sees[:, None]
    rows, cols = np.nonzero(reach)
    if len(rows):
        test(rows, cols)
    normals = vertex_normal_lines(vertices, faces)
    nearest = visible & _ties(distance, d_vis)
    d = d_vis.copy()
    along_normal = np.abs(np.einsum("nbk,nk->nb", offsets, normals))
    in_cone = along_normal >= CONE_COS * distance * np.linalg.norm(normals, axis=1)[:, None]
    cone = visible & (distance <= CONE_REACH * d_vis[:, None]) & in_cone
    has_cone = cone.any(axis=1)
    d_cone = np.where(cone, distance, np.inf).min(axis=1)
    nearest[has_cone] = (cone & _ties(distance, d_cone))[has_cone]
    d[has_cone] = d_cone[has_cone]
    # Section 2.3: components where no vertex sees a bone, unreferenced and loose vertices.
    graph = sp.csr_array(
        (np.ones(3 * len(faces)), (faces.ravel(), np.roll(faces, 1, axis=1).ravel())),
        shape=(n, n),
    )
    _, component = csgraph.connected_components(graph, directed=False)
    component_sees = np.bincount(component, sees, minlength=component.max() + 1) > 0
    referenced = np.bincount(faces.ravel(), minlength=n) > 0
    keep = non_degenerate(vertices, faces)
    touched = np.bincount(faces[keep].ravel(), minlength=n) > 0
    fallback = ~component_sees[component] | ~referenced | (~touched & ~sees)
    if fallback.any():
        closest = distance.min(axis=1)
        nearest[fallback] = _ties(distance, closest)[fallback]
        d[fallback] = closest[fallback]
        sees = sees | fallback
    head = skeleton.head
    heads = nearest[:, head].copy()
    nearest[heads] = False
    nearest[heads, head] = True
    return NearestBones(nearest, d, sees)


def bone_heat_weights(
    vertices: Array, faces: IntArray, skeleton: Skeleton, nearest: NearestBones | None = None
) -> Array:
    """Section 2: bone-heat weights (n x B), non-negative, each row summing to 1."""
    if nearest is None:
        nearest = nearest_visible_bones(vertices, faces, skeleton)
    d = np.maximum(nearest.distance, MIN_DISTANCE * bbox_diagonal(vertices))
    heat = np.where(nearest.sees, barycentric_areas(vertices, faces) / d**2, 0.0)
    p = nearest.nearest / np.maximum(nearest.nearest.sum(axis=1, keepdims=True), 1)
    system = (cotangent_stiffness(vertices, faces) + sp.diags_array(heat)).tocsc()
    w = spla.splu(system).solve(heat[:, None] * p)
    w = np.maximum(w - THRESHOLD, 0.0)
    return w / w.sum(axis=1, keepdims=True)


# --------------------------------------------------------------------------------------------
# Section 3: binding
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class HeadSphere:
    center: Array
    radius: float
    fitted: bool


def fit_head_sphere(points: Array, weights: Array, skeleton: Skeleton) -> HeadSphere:
    """Eq. 6-7: algebraic weighted sphere fit refined by Gauss-Newton, or the paper's sphere."""
    head = skeleton.head
    a, b = skeleton.a[head], skeleton.b[head]
    length = float(np.linalg.norm(b - a))
    middle = (a + b) / 2
    root = np.sqrt(weights)
    design = np.c_[2 * points, np.ones(len(points))] * root[:, None]
    x = np.linalg.lstsq(design, (points**2).sum(axis=1) * root, rcond=None)[0]
    center, r2 = x[:3], x[3] + x[:3] @ x[:3]
    if r2 > 0:
        radius = float(np.sqrt(r2))
        for _ in range(GAUSS_NEWTON_STEPS):
            rel = points - center
            dist = np.linalg.norm(rel, axis=1)
            jacobian = np.c_[-rel / dist[:, None], -np.ones(len(points))] * root[:, None]
            step = np.linalg.lstsq(jacobian, -(dist - radius) * root, rcond=None)[0]
            center, radius = center + step[:3], radius + step[3]
            if np.linalg.norm(step) < GAUSS_NEWTON_TOL * abs(radius):
                break
        if radius > 0 and np.linalg.norm(center - middle) < length and radius < 2 * length:
            return HeadSphere(center, radius, True)
    radius = float(np.average(np.linalg.norm(points - middle, axis=1), weights=weights))
    return HeadSphere(middle, radius, False)


@dataclass(frozen=True)
class Binding:
    """Section 3: the mesh bound to its skeleton."""

    weights: Array  # w_ij (n x B)
    t: Array  # t_j(v) (n x B)
    offsets: Array  # o_j(v) (n x B x 3)
    dominant: IntArray
    head_sphere: HeadSphere
    limb_radius: Array  # r_j (0: no capsule; only hand and feet bones)
    head_mask: BoolArray
    limb_mask: BoolArray
    marked: BoolArray  # marked vertices


def bind(
    vertices: Array,
    faces: IntArray,
    skeleton: Skeleton,
    weights: Array,
    marked_faces: BoolArray,
    head_radius: float = 0.0,
) -> Binding:
    """Section 3: bone coordinates, dominant bones, head sphere, limb radii and masks."""
    t, offsets = bone_coordinates(vertices, skeleton)
    distance = np.linalg.norm(offsets, axis=2)
    head = skeleton.head
    strong = weights[:, head] >= STRONG
    sphere = fit_head_sphere(vertices[strong], weights[strong, head], skeleton)
    if head_radius > 0:
        sphere = replace(sphere, radius=float(head_radius))
    radius = np.zeros(len(skeleton.bones))
    for j in np.flatnonzero(skeleton.limb):
        member = (weights[:, j] >= STRONG) & (t[:, j] > 0.1) & (t[:, j] < 0.9)
        if member.any():
            radius[j] = np.average(distance[member, j], weights=weights[member, j])
    marked = np.zeros(len(vertices), dtype=bool)
    marked[faces[marked_faces].ravel()] = True
    return Binding(
        weights=weights,
        t=t,
        offsets=offsets,
        dominant=np.argmax(weights, axis=1),
        head_sphere=sphere,
        limb_radius=radius,
        head_mask=weights[:, head] > 0,
        limb_mask=(weights[:, skeleton.limb] > 0).any(axis=1),
        marked=marked,
    )


# --------------------------------------------------------------------------------------------
# Section 4: body width and the target skeleton
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Measured:
    """Proportions measured on a mesh (section 4)."""

    height: float
    head_length: float
    body_width: float

    @property
    def head_proportion(self) -> float:
        return self.height / self.head_length

    @property
    def body_width_proportion(self) -> float:
        return self.body_width / self.head_length


def measure(vertices: Array, skeleton: Skeleton, dominant: IntArray) -> Measured:
    """Height, head length and body width of a mesh along the skeleton's axes."""
    up, lateral = skeleton.axes()
    labels = skeleton.labels[dominant]
    along_up = vertices @ up
    head = along_up[dominant == skeleton.head]
    body = (vertices @ lateral)[np.isin(labels, ["B", "S", "P"])]
    return Measured(float(np.ptp(along_up)), float(np.ptp(head)), float(np.ptp(body)))


def head_share(vertices: Array, skeleton: Skeleton, dominant: IntArray) -> float:
    """The bbox diagonal of the vertices mostly bound to the head over the whole mesh's."""
    head = vertices[dominant == skeleton.head]
    return float(np.linalg.norm(np.ptp(head, axis=0)) / np.linalg.norm(np.ptp(vertices, axis=0)))


def body_width(vertices: Array, skeleton: Skeleton, dominant: IntArray) -> float:
    """W = max(measured body width, sum of the shoulder bones' mean lengths)."""
    shoulders = skeleton.symmetric_lengths()[skeleton.labels == "S"].sum()
    return max(measure(vertices, skeleton, dominant).body_width, float(shoulders))


@dataclass(frozen=True)
class ChainSums:
    head: float  # L_H
    body: float  # Sigma_B
    feet: float  # Sigma_F


def chain_sums(skeleton: Skeleton) -> ChainSums:
    """L_H, Sigma_B and Sigma_F, paired bones counting l_j / 2."""
    lengths = skeleton.symmetric_lengths()
    paired = np.array([b.mirror != b.name for b in skeleton.bones])
    share = np.where(paired, lengths / 2, lengths)
    height = np.array([b.height for b in skeleton.bones])
    labels = skeleton.labels
    return ChainSums(
        float(skeleton.lengths[skeleton.head]),
        float(share[height & (labels == "B")].sum()),
        float(share[height & (labels == "F")].sum()),
    )


def eq1_proportions(skeleton: Skeleton, width: float) -> tuple[float, float, float]:
    """(rho_H, rho_BF, delta_WB) of a skeleton whose body is `width` wide."""
    s = chain_sums(skeleton)
    return (s.body + s.feet + s.head) / s.head, s.body / s.feet, width / s.head


@dataclass(frozen=True)
class TargetSkeleton:
    """Section 4: target lengths, scales and joints J'."""

    skeleton: Skeleton  # J'
    k: Array  # L'_j / L_j
    r: Array  # R_j
    width: float  # W of the input
    target_width: float  # W'
    q: Array  # Q_j (B x 3 x 3): the lifted neck and head turn, the other bones do not


def sd_head(skeleton: Skeleton) -> float:
    """head_proportion 0: 2.5, or the input's own / 2 when that is lower, at least 1.2."""
    s = chain_sums(skeleton)
    return max(1.2, min(2.5, (s.head + s.body + s.feet) / s.head / 2.0))


def rotation(axis_angle: Array) -> Array:
    """Rodrigues: the turn by |v| about v."""
    angle = float(np.linalg.norm(axis_angle))
    if angle == 0:
        return np.eye(3)
    x, y, z = axis_angle / angle
    cross = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross


def neck_turns(skeleton: Skeleton, neck_lift: Array) -> Array:
    """Q_j: the lift's turn for the bone ending at the head's start and every bone beyond it."""
    q = np.tile(np.eye(3), (len(skeleton.bones), 1, 1))
    head_start = skeleton.bones[skeleton.head].parent
    lifted: set[str] = set()
    for j, bone in enumerate(skeleton.bones):
        if bone.child == head_start or bone.parent in lifted:
            q[j] = rotation(neck_lift)
            lifted.add(bone.child)
    return q


def target_skeleton(
    skeleton: Skeleton,
    width: float,
    head_proportion: float,
    body_to_feet_proportion: float,
    body_width_proportion: float,
    grounded_head: float = 0.0,
    neck_lift: Array | None = None,
) -> TargetSkeleton:
    """Eq. 1 and the group scales: J' with root fixed, J'[b_j] = J'[a_j] + k_j Q_j d_j.
    `grounded_head`: the rho_H that head 0 stands for on a quadruped, `neck_lift` the turn
    (axis times angle) of its neck and head (grounded_sd_head)."""
    s = chain_sums(skeleton)
    rho_h = head_proportion or grounded_head or sd_head(skeleton)
    rho_bf = body_to_feet_proportion or s.body / s.feet
    feet = (rho_h - 1) * s.head / (1 + rho_bf)
    body = rho_bf * feet
    # The grounded head lengthens legs and neck; the trunk shrinks as the plain SD head asks.
    trunk = body * (sd_head(skeleton) - 1) / (rho_h - 1) if grounded_head else body
    target_width = body_width_proportion * s.head
    scale = {"F": feet / s.feet, "A": feet / s.feet, "T": trunk / s.body}
    scale |= {"S": target_width / width, "P": target_width / width}
    lengths = skeleton.lengths
    target = np.array(
        [
            lengths[j]
            if bone.label == "H"
            else (body if bone.height else trunk) / s.body * length
            if bone.label == "B"
            else scale[bone.label] * length
            for j, (bone, length) in enumerate(
                zip(skeleton.bones, skeleton.symmetric_lengths(), strict=True)
            )
        ]
    )
    k = target / lengths
    # Across at most twice as much as along (R_j <= 2 k_j): bent parts fold otherwise.
    r = np.where(skeleton.labels == "H", 1.0, np.minimum(target_width / width, 2.0 * k))
    # Stubby limbs: hardly thinner for their length than the input's (R_j >= 0.8 k_j).
    r = np.where(skeleton.limb, np.maximum(r, np.minimum(1.0, STUBBY_LIMB * k)), r)
    q = neck_turns(skeleton, np.zeros(3) if neck_lift is None else neck_lift)
    return TargetSkeleton(skeleton.with_joints(skeleton.pose(k, q)), k, r, width, target_width, q)


def grounded_sd_head(
    vertices: Array, skeleton: Skeleton, dominant: IntArray, width: float, params: Parameters
) -> tuple[float, Array]:
    """A quadruped's head 0, as (rho_H, neck lift): the head must clear the lowest paw's
    ground by 0.3 of its height, or half the input's clearance when that is less. Either longer
    legs: the lowest rho_H from the SD head to the input's own (a grid of 65) at which the
    head, moved with its joint, does. Or a lifted neck: the SD head's legs, or 0.3 of their
    length if those are shorter, and the smallest lift of neck and head (45 degrees / 8 steps,
    about the lateral axis that turns the pelvis-to-neck direction up) that does; taken where
    its legs are the shorter, unless the neck bone is longer than the head bone."""
    plain = sd_head(skeleton)
    s = chain_sums(skeleton)
    own = (s.head + s.body + s.feet) / s.head
    up, _ = skeleton.axes()
    heights = vertices @ up
    head = vertices[dominant == skeleton.head]
    none = np.zeros(3)
    if skeleton.template != "quadruped" or len(head) == 0 or not own > plain:
        return plain, none
    ground = heights.min()
    wanted = min(0.3 * np.ptp(head @ up), 0.5 * ((head @ up).min() - ground))
    if not wanted > 0:
        return plain, none
    paws = [
        b.child
        for b in skeleton.bones
        if b.label in ("F", "A") and b.child not in {other.parent for other in skeleton.bones}
    ]
    head_joint = skeleton.bones[skeleton.head].parent
    (neck,) = (b for b in skeleton.bones if b.child == head_joint)
    forward = skeleton.joints[neck.parent] - skeleton.joints[skeleton.root]
    forward = forward - (forward @ up) * up
    lateral = np.cross(forward, up) / np.linalg.norm(np.cross(forward, up))

    def target(rho: float, lift: Array) -> TargetSkeleton:
        return target_skeleton(
            skeleton,
            width,
            0.0,
            params.body_to_feet_proportion,
            params.body_width_proportion,
            rho,
            lift,
        )

    def clears(rho: float, lift: Array) -> bool:
        t = target(rho, lift)
        posed = t.skeleton.joints
        ground_rise = min((posed[p] - skeleton.joints[p]) @ up for p in paws)
        turned = (head - skeleton.joints[head_joint]) @ t.q[skeleton.head].T + posed[head_joint]
        return (turned @ up).min() - (ground + ground_rise) >= wanted

    legs_rho = next(
        (float(r) for r in plain + (own - plain) * np.arange(65) / 64 if clears(r, none)), own
    )
    legs = chain_sums(target(plain, none).skeleton).feet / s.feet
    lift_rho = plain if legs >= 0.3 else 1 + (plain - 1) * 0.3 / legs
    if (
        lift_rho < legs_rho
        and skeleton.lengths[skeleton.index(neck.name)] <= skeleton.lengths[skeleton.head]
    ):
        for angle in np.pi / 4 * np.arange(1, 9) / 8:
            if clears(lift_rho, angle * lateral):
                return lift_rho, angle * lateral
    return legs_rho, none


# --------------------------------------------------------------------------------------------
# Section 5: signature marks and the stretch
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Intervals:
    """Per bone: the marked interval [t_a, t_b] and offset range [d_min, d_max]."""

    t_a: Array
    t_b: Array
    d_min: Array
    d_max: Array
    touched: BoolArray


def signature_intervals(binding: Binding) -> Intervals:
    """Eq. 11-12: the extent of each bone's counting marked vertices (w_j >= 0.25)."""
    bones = binding.weights.shape[1]
    out = np.zeros((4, bones))
    touched = np.zeros(bones, dtype=bool)
    distance = np.linalg.norm(binding.offsets, axis=2)
    for j in range(bones):
        counting = binding.marked & (binding.weights[:, j] >= MARK_COUNTS)
        if counting.any():
            touched[j] = True
            t, dist = binding.t[counting, j], distance[counting, j]
            out[:, j] = t.min(), t.max(), dist.min(), dist.max()
    return Intervals(*out, touched=touched)


def along_bone(t: Array, k: Array, stretch: float, intervals: Intervals) -> Array:
    """Eq. 11 (our reading): along_j(t) = k_j (t + S (clamp(t, t_a, t_b) - t_a))."""
    t_a, t_b = intervals.t_a, intervals.t_b
    return k * (t + stretch * (np.clip(t, t_a, t_b) - t_a))


def posed_joints(
    skeleton: Skeleton, k: Array, stretch: float, intervals: Intervals, q: Array
) -> Skeleton:
    """J'': root fixed, J''[b_j] = J''[a_j] + along_j(1) Q_j d_j."""
    along = along_bone(np.ones_like(k), k, stretch, intervals)
    return skeleton.with_joints(skeleton.pose(along, q))


# --------------------------------------------------------------------------------------------
# Section 6: energy targets
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Deformation:
    """Everything target_j needs: the input and posed skeletons, scales and intervals."""

    skeleton: Skeleton
    posed: Skeleton  # J''
    k: Array
    r: Array
    stretch: float
    intervals: Intervals
    q: Array  # Q_j


def past_joint(t: Array, offsets: Array, skeleton: Skeleton) -> Array:
    """past: the offset's part along the bone, in bone lengths (0 at a free end past t = 1).

    Computed from the offset that target_j is applied to (o, or Eq. 12's grown o'): with the
    vertex's own o_j, a grown offset's part along the bone would follow R_j, not the bone.
    """
    d = skeleton.d
    past = np.einsum("nbk,bk->nb", offsets, d) / np.einsum("bk,bk->b", d, d)
    return np.where((t >= 1) & skeleton.free_end[None], 0.0, past)


SKULL_RAMP = 0.5  # section 6: the neck's lengths past its end at which the head's R takes over


def across_scales(binding: Binding, deform: Deformation, past: Array) -> Array:
    """R_j per vertex and bone (n x B): past the end of the bone whose child joint is the head
    bone's parent joint (the neck), R blends to the head's, fully at SKULL_RAMP."""
    skeleton = deform.skeleton
    head = skeleton.bones[skeleton.head]
    r = np.broadcast_to(deform.r[None], past.shape).copy()
    for j, bone in enumerate(skeleton.bones):
        if bone.child == head.parent and bone is not head:
            ramp = np.clip(past[:, j] / SKULL_RAMP, 0.0, 1.0) * (binding.t[:, j] >= 1)
            r[:, j] += (deform.r[skeleton.head] - deform.r[j]) * ramp
    return r


def bone_targets(binding: Binding, deform: Deformation, offsets: Array) -> Array:
    """target_j(o) = a''_j + Q_j (along_j(t_j + past) d_j + R_j (o - past d_j)) (n x B x 3)."""
    d = deform.skeleton.d
    past = past_joint(binding.t, offsets, deform.skeleton)
    along = along_bone(binding.t + past, deform.k, deform.stretch, deform.intervals)
    local = along[..., None] * d[None] + across_scales(binding, deform, past)[..., None] * (
        offsets - past[..., None] * d[None]
    )
    return deform.posed.a[None] + np.einsum("bkl,nbl->nbk", deform.q, local)


def blend(binding: Binding, targets: Array) -> Array:
    """Sum_j w_j target_j."""
    return np.einsum("nb,nbk->nk", binding.weights, targets)


def proportion_targets(binding: Binding, deform: Deformation) -> Array:
    """Eq. 3: v* = Sum_j w_j target_j(o_j)."""
    return blend(binding, bone_targets(binding, deform, binding.offsets))


def head_sphere_targets(vertices: Array, binding: Binding, deform: Deformation) -> Array:
    """Eq. 6: the head bone's part projects the vertex onto the (translated) head sphere."""
    targets = bone_targets(binding, deform, binding.offsets)
    head = deform.skeleton.head
    sphere = binding.head_sphere
    rel = vertices - sphere.center
    dist = np.linalg.norm(rel, axis=1)
    q = deform.q[head]
    center = deform.posed.a[head] + q @ (sphere.center - deform.skeleton.a[head])
    on_sphere = center + (rel * (sphere.radius / np.where(dist > 0, dist, 1))[:, None]) @ q.T
    targets[:, head] = np.where((dist > 0)[:, None], on_sphere, targets[:, head])
    return blend(binding, targets)


def limb_capsule_targets(binding: Binding, deform: Deformation) -> Array:
    """Eq. 8: offsets of hand and feet bones rescaled to the capsule radius r_j."""
    skeleton = deform.skeleton
    o = binding.offsets.copy()
    d = skeleton.d
    unit = d / np.linalg.norm(d, axis=1)[:, None]
    t = binding.t
    for j in np.flatnonzero(skeleton.limb & (binding.limb_radius > 0)):
        r = binding.limb_radius[j]
        oj = binding.offsets[:, j]
        norm = np.linalg.norm(oj, axis=1)
        radial = ((t[:, j] > 0) & (t[:, j] < 1)) | ((t[:, j] >= 1) & skeleton.free_end[j])
        scaled = oj * (r / np.where(norm > 0, norm, 1))[:, None]
        along = (oj @ unit[j])[:, None] * unit[j]
        across = oj - along
        across_norm = np.linalg.norm(across, axis=1)
        split = along + across * (r / np.where(across_norm > 0, across_norm, 1))[:, None]
        o[:, j] = np.where(radial[:, None], scaled, split)
        o[norm == 0, j] = oj[norm == 0]
        o[~radial & (across_norm == 0), j] = oj[~radial & (across_norm == 0)]
    return blend(binding, bone_targets(binding, deform, o))


def signature_targets(binding: Binding, deform: Deformation, enlarge: float) -> Array:
    """Eq. 12: offsets of touched bones grown by up to (1 + S_E) with their distance."""
    iv = deform.intervals
    o = binding.offsets.copy()
    distance = np.linalg.norm(o, axis=2)
    grow = iv.touched & (iv.d_max > iv.d_min)
    span = np.where(grow, iv.d_max - iv.d_min, 1.0)
    factor = enlarge * np.clip((distance - iv.d_min) / span, 0, 1) + 1
    o = np.where(grow[None, :, None], o * factor[..., None], o)
    return blend(binding, bone_targets(binding, deform, o))


# --------------------------------------------------------------------------------------------
# Section 7: solve
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Parameters:
    """The filter's parameters (defaults as the filter's)."""

    head_proportion: float = 0.0
    body_to_feet_proportion: float = 0.0
    body_width_proportion: float = 0.8
    stretch_factor: float = 0.0
    enlarge_factor: float = 0.0
    head_radius: float = 0.0
    w_proportion: float = 1.0
    w_head_sphere: float = 0.3
    w_limb_capsule: float = 0.2
    w_smooth: float = 10.0
    w_signature: float = 1.0

    def as_float32(self) -> Parameters:
        """The values MeshLab actually passes (it stores float parameters as float32)."""
        return Parameters(**{k: float(np.float32(v)) for k, v in self.__dict__.items()})


def smoothing_weights(vertices: Array, faces: IntArray, w_smooth: float) -> Array:
    """s_i = w_s (l / h)^4: h the mean edge length (each edge once), l the edge length of the
    same surface evenly meshed with 25,000 vertices; zero for isolated vertices."""
    ell = np.sqrt(2 * surface_area(vertices, faces) / (np.sqrt(3) * REFERENCE_VERTICES))
    e = edges_of(faces)
    h = float(np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1).mean())
    referenced = np.bincount(faces.ravel(), minlength=len(vertices)) > 0
    return np.where(referenced, w_smooth * (ell / h) ** 4, 0.0)


def solve(
    vertices: Array,
    faces: IntArray,
    binding: Binding,
    targets: dict[str, Array],
    params: Parameters,
) -> tuple[Array, float]:
    """Eq. 10 and 14: A X = b; returns X and |A X - b| / |b|."""
    n = len(vertices)
    laplacian = uniform_laplacian(n, faces)
    s = smoothing_weights(vertices, faces, params.w_smooth)
    head = params.w_head_sphere * binding.head_mask
    limb = params.w_limb_capsule * binding.limb_mask
    sign = params.w_signature * binding.marked
    diagonal = params.w_proportion + head + limb + sign
    a = (laplacian.T @ sp.diags_array(s) @ laplacian + sp.diags_array(diagonal)).tocsc()
    b = (
        params.w_proportion * targets["proportion"]
        + head[:, None] * targets["head"]
        + limb[:, None] * targets["limb"]
        + sign[:, None] * targets["signature"]
    )
    x = spla.splu(a).solve(b)
    return x, float(np.linalg.norm(a @ x - b) / np.linalg.norm(b))


def slivers(vertices: Array, faces: IntArray) -> Array:
    """Faces whose height is below 2% of their longest edge (twice the area over it)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    longest = np.max([((b - a) ** 2).sum(1), ((c - b) ** 2).sum(1), ((a - c) ** 2).sum(1)], axis=0)
    return np.linalg.norm(face_normals(vertices, faces), axis=1) < 0.02 * longest


def fold_count(before: Array, after: Array, faces: IntArray) -> int:
    """Faces whose normal turned by more than 90 degrees, slivers of `before` aside (their
    normal turns over when a vertex crosses the near-straight opposite side)."""
    dot = np.einsum("fk,fk->f", face_normals(before, faces), face_normals(after, faces))
    return int(((dot < 0) & ~slivers(before, faces)).sum())


# --------------------------------------------------------------------------------------------
# The whole filter
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Result:
    """The output vertices and the report quantities the filter returns."""

    vertices: Array
    binding: Binding
    target: TargetSkeleton
    deformation: Deformation
    targets: dict[str, Array]
    report: dict[str, float] = field(default_factory=dict)


def stylize(
    vertices: Array,
    faces: IntArray,
    skeleton: Skeleton,
    marked_faces: BoolArray | None = None,
    params: Parameters | None = None,
    weights: Array | None = None,
) -> Result:
    """The SD stylization without the fold repair. `weights` may be given to save their cost."""
    params = params or Parameters()
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    if marked_faces is None:
        marked_faces = np.zeros(len(faces), dtype=bool)
    if weights is None:
        weights = bone_heat_weights(vertices, faces, skeleton)
    binding = bind(vertices, faces, skeleton, weights, marked_faces, params.head_radius)
    width = body_width(vertices, skeleton, binding.dominant)
    grounded, neck_lift = 0.0, np.zeros(3)
    if skeleton.template == "quadruped" and not params.head_proportion:
        grounded, neck_lift = grounded_sd_head(vertices, skeleton, binding.dominant, width, params)
    target = target_skeleton(
        skeleton,
        width,
        params.head_proportion,
        params.body_to_feet_proportion,
        params.body_width_proportion,
        grounded,
        neck_lift,
    )
    intervals = signature_intervals(binding)
    deform = Deformation(
        skeleton,
        posed_joints(skeleton, target.k, params.stretch_factor, intervals, target.q),
        target.k,
        target.r,
        params.stretch_factor,
        intervals,
        target.q,
    )
    targets = {
        "proportion": proportion_targets(binding, deform),
        "head": head_sphere_targets(vertices, binding, deform),
        "limb": limb_capsule_targets(binding, deform),
        "signature": signature_targets(binding, deform, params.enlarge_factor),
    }
    out, residual = solve(vertices, faces, binding, targets, params)
    achieved = eq1_proportions(target.skeleton, target.target_width)
    original = eq1_proportions(skeleton, width)
    measured_in = measure(vertices, skeleton, binding.dominant)
    measured_out = measure(out, skeleton, binding.dominant)
    report = {
        "head_proportion": achieved[0],
        "neck_lift_degrees": float(np.degrees(np.linalg.norm(neck_lift))),
        "body_to_feet_proportion": achieved[1],
        "body_width_proportion": achieved[2],
        "input_head_proportion": original[0],
        "input_body_to_feet_proportion": original[1],
        "input_body_width_proportion": original[2],
        "input_measured_head_proportion": measured_in.head_proportion,
        "input_measured_body_width_proportion": measured_in.body_width_proportion,
        "measured_head_proportion": measured_out.head_proportion,
        "measured_body_width_proportion": measured_out.body_width_proportion,
        "head_share_growth": head_share(out, skeleton, binding.dominant)
        / head_share(vertices, skeleton, binding.dominant),
        "inverted_faces": fold_count(vertices, out, faces),
        "marked_vertices": int(binding.marked.sum()),
        "relative_residual": residual,
    }
    return Result(out, binding, target, deform, targets, report)
