"""The plugin against the independent numpy oracle (tests/reference_sd.py, from docs/algorithm.md).

The filter's output vertices must agree with the oracle's to 1e-6 of the bounding-box diagonal,
and its report (Eq. 1 proportions, measured proportions, folds) with the oracle's, on a small
procedural biped and quadruped. The cases avoid folds: the fold repair is not reproduced. When
a full case disagrees, the per-term cases (every other term's weight 0) say which term does.
The oracle's own pieces are checked against exact facts first.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import reference_sd as ref
import sdstylize
from sdstylize import marks as mark_tools
from sdstylize import procedural

TOLERANCE = 1e-6  # max |plugin - oracle| / bounding-box diagonal


@dataclass(frozen=True)
class Character:
    """A test character: its files, arrays, oracle skeleton, oracle weights and marks."""

    mesh: Path
    skeleton_file: Path
    vertices: np.ndarray
    faces: np.ndarray
    skeleton: ref.Skeleton
    weights: np.ndarray
    marked: np.ndarray
    head_radius: float

    @property
    def diagonal(self) -> float:
        return ref.bbox_diagonal(self.vertices)


def _marks(vertices: np.ndarray, faces: np.ndarray, skeleton: ref.Skeleton) -> np.ndarray:
    """Faces around the neck (biped) or on the back (quadruped)."""
    centers = vertices[faces].mean(axis=1)
    joints = skeleton.joints
    if skeleton.template == "biped":
        middle = (joints["neck"] + joints["head"]) / 2
        return np.linalg.norm(centers - middle, axis=1) < 0.09
    middle = (joints["spine"] + joints["chest"]) / 2
    return (centers[:, 1] > middle[1] + 0.08) & (np.abs(centers[:, 2] - middle[2]) < 0.25)


def _character(folder: Path, name: str, head_radius: float) -> Character:
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(folder / f"{name}.ply"))
    vertices = meshes.current_mesh().vertex_matrix().copy()
    faces = meshes.current_mesh().face_matrix().astype(np.int64)
    skeleton_file = folder / f"{name}.skeleton.json"
    skeleton = ref.Skeleton.from_file(skeleton_file)
    weights = ref.bone_heat_weights(vertices, faces, skeleton)
    return Character(
        folder / f"{name}.ply",
        skeleton_file,
        vertices,
        faces,
        skeleton,
        weights,
        _marks(vertices, faces, skeleton),
        head_radius,
    )


@pytest.fixture(scope="module")
def hero(characters: Path) -> Character:
    """The conftest's 3,000-vertex biped, bound by the oracle."""
    return _character(characters, "hero", head_radius=0.14)


@pytest.fixture(scope="module")
def dog(characters: Path) -> Character:
    """The conftest's 4,000-vertex quadruped, bound by the oracle."""
    return _character(characters, "dog", head_radius=0.15)


@pytest.fixture(params=["hero", "dog"])
def character(request: pytest.FixtureRequest) -> Character:
    return request.getfixturevalue(request.param)


def run_plugin(
    character: Character, marked: np.ndarray, **params: float
) -> tuple[np.ndarray, dict]:
    """The filter's output vertices and report for `params` and face marks `marked`."""
    sdstylize.load()
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(character.mesh))
    mark_tools.select(meshes, marked)
    report = meshes.apply_filter(
        sdstylize.FILTER,
        skeleton_file=str(character.skeleton_file),
        template=character.skeleton.template,
        **params,
    )
    return meshes.current_mesh().vertex_matrix().copy(), report


def run_oracle(character: Character, marked: np.ndarray, **params: float) -> ref.Result:
    """The oracle with the float32 parameter values MeshLab passes to the plugin."""
    parameters = ref.Parameters(**params).as_float32()
    return ref.stylize(
        character.vertices,
        character.faces,
        character.skeleton,
        marked,
        parameters,
        weights=character.weights,
    )


def relative_difference(character: Character, a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / character.diagonal)


def compare(character: Character, marks: bool, **params: float) -> float:
    """Run both, assert agreement of vertices and report; returns the relative difference."""
    marked = character.marked if marks else np.zeros(len(character.faces), dtype=bool)
    out, report = run_plugin(character, marked, **params)
    result = run_oracle(character, marked, **params)
    expected = result.report
    assert report["repaired_faces"] == 0, "the case triggers the fold repair: pick another"
    assert report["inverted_faces"] == expected["inverted_faces"]
    assert report["marked_vertices"] == expected["marked_vertices"] == result.binding.marked.sum()
    assert report["relative_residual"] < 1e-10
    assert report["neck_lift_degrees"] == pytest.approx(expected["neck_lift_degrees"], abs=1e-9)
    difference = relative_difference(character, out, result.vertices)
    assert difference <= TOLERANCE, f"max |plugin - oracle| / diagonal = {difference:.3e}"
    for name in (
        "head_proportion",
        "body_to_feet_proportion",
        "body_width_proportion",
        "input_head_proportion",
        "input_body_to_feet_proportion",
        "input_body_width_proportion",
        "input_measured_head_proportion",
        "input_measured_body_width_proportion",
    ):
        assert report[name] == pytest.approx(expected[name], rel=1e-12, abs=0), name
    for name in ("measured_head_proportion", "measured_body_width_proportion", "head_share_growth"):
        assert report[name] == pytest.approx(expected[name], rel=10 * TOLERANCE), name
    return difference


# --------------------------------------------------------------------------------------------
# The plugin against the oracle
# --------------------------------------------------------------------------------------------

PROPORTIONS = {"head_proportion": 2.2, "body_to_feet_proportion": 1.2, "body_width_proportion": 0.8}
SIGNATURE = {"stretch_factor": 1.0, "enlarge_factor": 0.5}


def test_defaults(character: Character) -> None:
    compare(character, marks=False)


def test_other_proportions(character: Character) -> None:
    """rho_H 2.2, rho_BF 1.2, delta_WB 0.8 (with rho_H 1.8 and rho_BF 1.2 both characters'
    ankles fold, and the fold repair, which the oracle does not reproduce, runs)."""
    compare(character, marks=False, **PROPORTIONS)


def test_a_short_quadruped(dog: Character) -> None:
    """rho_H 1.8 is fold-free on the quadruped with rho_BF 0.6."""
    compare(
        dog,
        marks=False,
        head_proportion=1.8,
        body_to_feet_proportion=0.6,
        body_width_proportion=0.8,
    )


def test_signature_marks(character: Character) -> None:
    """Marks around the neck (biped) or on the back (quadruped), stretched and enlarged."""
    assert character.marked.sum() > 50
    compare(character, marks=True, **SIGNATURE)


def test_head_radius(character: Character) -> None:
    compare(character, marks=False, head_radius=character.head_radius)


TERMS = {
    "proportion": {"w_smooth": 0.0, "w_head_sphere": 0.0, "w_limb_capsule": 0.0},
    "head_sphere": {"w_smooth": 0.0, "w_limb_capsule": 0.0},
    "limb_capsule": {"w_smooth": 0.0, "w_head_sphere": 0.0},
    "signature": {"w_smooth": 0.0, "w_head_sphere": 0.0, "w_limb_capsule": 0.0, **SIGNATURE},
    "smoothing": {"w_head_sphere": 0.0, "w_limb_capsule": 0.0},
}


@pytest.mark.parametrize("term", TERMS)
def test_each_term_with_the_proportion_term(character: Character, term: str) -> None:
    """Each term alone beside Eq. 3 (w_proportion must be positive): a disagreement of a full
    case shows up here in the term that causes it."""
    compare(character, marks=term == "signature", **TERMS[term])


def test_eq1_is_met_by_the_plugin(character: Character) -> None:
    """The reported proportions of J' are the requested ones (as float32), rho_BF 0 keeping
    the input's."""
    _, report = run_plugin(character, np.zeros(len(character.faces), dtype=bool), **PROPORTIONS)
    for name, value in PROPORTIONS.items():
        assert report[name] == pytest.approx(float(np.float32(value)), rel=1e-12)
    _, report = run_plugin(character, np.zeros(len(character.faces), dtype=bool))
    assert report["body_to_feet_proportion"] == pytest.approx(
        report["input_body_to_feet_proportion"], rel=1e-12
    )


# --------------------------------------------------------------------------------------------
# The oracle against exact facts
# --------------------------------------------------------------------------------------------


def test_weights_are_non_negative_and_sum_to_one(character: Character) -> None:
    w = character.weights
    assert w.shape == (len(character.vertices), len(character.skeleton.bones))
    assert (w >= 0).all()
    np.testing.assert_allclose(w.sum(axis=1), 1.0, rtol=0, atol=1e-12)
    # Every limb and the head bind vertices of their own.
    dominant = set(np.unique(w.argmax(axis=1)))
    skeleton = character.skeleton
    assert {skeleton.head, *np.flatnonzero(skeleton.limb)} <= dominant


def _grid(size: int = 9, jitter: float = 0.3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A jittered flat grid in a tilted plane: vertices, faces and the plane's unit normal."""
    rng = np.random.default_rng(7)
    u, v = np.meshgrid(np.arange(size, dtype=float), np.arange(size, dtype=float))
    inner = (u > 0) & (u < size - 1) & (v > 0) & (v < size - 1)
    u = u + inner * rng.uniform(-jitter, jitter, u.shape)
    v = v + inner * rng.uniform(-jitter, jitter, v.shape)
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    flat = np.c_[u.ravel(), v.ravel(), np.zeros(u.size)]
    vertices = flat @ rotation.T + rng.normal(size=3)
    index = np.arange(size * size).reshape(size, size)
    a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
    c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
    faces = np.r_[np.c_[a, b, d], np.c_[a, d, c]]
    return vertices, faces, rotation[:, 2]


def test_cotangent_stiffness_is_the_dirichlet_energy() -> None:
    """For a linear function u = g.x on a flat mesh, u^T C u = |g_tangential|^2 * area."""
    vertices, faces, normal = _grid()
    stiffness = ref.cotangent_stiffness(vertices, faces)
    area = ref.surface_area(vertices, faces)
    np.testing.assert_allclose(stiffness.sum(axis=1), 0.0, atol=1e-12)
    assert abs(stiffness - stiffness.T).max() < 1e-14
    for g in np.random.default_rng(3).normal(size=(5, 3)):
        u = vertices @ g
        tangential = g - (g @ normal) * normal
        assert u @ (stiffness @ u) == pytest.approx(tangential @ tangential * area, rel=1e-12)


@pytest.mark.parametrize(
    "proportions", [(2.5, 0.0, 0.55), (1.8, 1.2, 0.8), (4.0, 0.5, 0.3), (1.5, 3.0, 1.0)]
)
def test_eq1_holds_for_the_target_skeleton(
    character: Character, proportions: tuple[float, float, float]
) -> None:
    skeleton = character.skeleton
    dominant = character.weights.argmax(axis=1)
    width = ref.body_width(character.vertices, skeleton, dominant)
    head, body_to_feet, body_width = proportions
    target = ref.target_skeleton(skeleton, width, head, body_to_feet, body_width)
    rho_h, rho_bf, delta = ref.eq1_proportions(target.skeleton, target.target_width)
    _, input_rho_bf, _ = ref.eq1_proportions(skeleton, width)
    assert rho_h == pytest.approx(head, rel=1e-13)
    assert rho_bf == pytest.approx(body_to_feet or input_rho_bf, rel=1e-13)
    assert delta == pytest.approx(body_width, rel=1e-13)
    # R_j: the width scale of Eq. 1's third line, at most twice the bone's own length scale;
    # a limb's at least 0.8 its length scale (up to 1): stubby, hardly thinner for its length.
    across = np.minimum(target.target_width / width, 2.0 * target.k)
    limb = np.isin(skeleton.labels, ["A", "F"])
    across = np.where(limb, np.maximum(across, np.minimum(1.0, 0.8 * target.k)), across)
    expected = np.where(skeleton.labels == "H", 1.0, across)
    np.testing.assert_allclose(target.r, expected, rtol=1e-13)
    lengths = target.skeleton.lengths
    mirror = [skeleton.index(b.mirror) for b in skeleton.bones]
    np.testing.assert_allclose(lengths, lengths[mirror], rtol=1e-13)
    np.testing.assert_allclose(lengths, target.k * skeleton.lengths, rtol=1e-13)
    assert lengths[skeleton.head] == pytest.approx(skeleton.lengths[skeleton.head], rel=1e-13)
    root = skeleton.root
    assert np.array_equal(target.skeleton.joints[root], skeleton.joints[root])


@pytest.mark.parametrize("marks", [False, True])
def test_own_proportions_without_other_terms_are_the_identity(
    character: Character, marks: bool
) -> None:
    """The input's own Eq. 1 proportions, no smoothing, head or limb term: output = input."""
    skeleton = character.skeleton
    width = ref.body_width(character.vertices, skeleton, character.weights.argmax(axis=1))
    head, body_to_feet, body_width = ref.eq1_proportions(skeleton, width)
    parameters = ref.Parameters(
        head_proportion=head,
        body_to_feet_proportion=body_to_feet,
        body_width_proportion=body_width,
        w_smooth=0.0,
        w_head_sphere=0.0,
        w_limb_capsule=0.0,
    )
    marked = character.marked if marks else np.zeros(len(character.faces), dtype=bool)
    result = ref.stylize(
        character.vertices, character.faces, skeleton, marked, parameters, character.weights
    )
    np.testing.assert_allclose(result.target.k, 1.0, rtol=1e-13)
    np.testing.assert_allclose(result.target.r, 1.0, rtol=1e-13)
    assert relative_difference(character, result.vertices, character.vertices) < 1e-14


def test_along_bone_stretches_the_marked_interval() -> None:
    """Eq. 11: the marked interval grows (1 + S) times, the rest of the bone keeps k."""
    intervals = ref.Intervals(
        np.array([0.2, 0.0]), np.array([0.6, 0.0]), np.zeros(2), np.zeros(2), np.array([1, 0]) > 0
    )
    k, s = np.array([0.7, 1.3]), 1.5
    along = lambda t: ref.along_bone(np.full(2, t), k, s, intervals)  # noqa: E731
    assert along(0.6)[0] - along(0.2)[0] == pytest.approx(0.7 * 2.5 * 0.4)
    assert along(1.0)[0] - along(0.6)[0] == pytest.approx(0.7 * 0.4)
    assert along(0.1)[0] == pytest.approx(0.07)
    assert along(0.5)[1] == pytest.approx(0.65)  # an untouched bone


def test_head_sphere_fit_recovers_a_sphere(hero: Character) -> None:
    skeleton = hero.skeleton
    head = skeleton.head
    center = (skeleton.a[head] + skeleton.b[head]) / 2 + [0.003, 0.01, -0.02]
    directions = np.random.default_rng(5).normal(size=(400, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    points = center + 0.11 * directions[directions[:, 1] > -0.5]
    weights = np.random.default_rng(6).uniform(0.5, 1.0, len(points))
    sphere = ref.fit_head_sphere(points, weights, skeleton)
    assert sphere.fitted
    np.testing.assert_allclose(sphere.center, center, atol=1e-12)
    assert sphere.radius == pytest.approx(0.11, rel=1e-12)


def test_segments_blocked_is_plain_moller_trumbore(hero: Character) -> None:
    """The pruned visibility test against Moller-Trumbore with every triangle."""
    vertices, faces = hero.vertices, hero.faces
    _, offsets = ref.bone_coordinates(vertices, hero.skeleton)
    rng = np.random.default_rng(11)
    owners = rng.choice(len(vertices), 300, replace=False)
    bones = rng.integers(0, len(hero.skeleton.bones), 300)
    ends = vertices[owners] - offsets[owners, bones]
    pruned = ref.segments_blocked(vertices[owners], ends, owners, vertices, faces)
    p0, e1, e2 = (
        vertices[faces[:, 0]],
        *(vertices[faces[:, i]] - vertices[faces[:, 0]] for i in (1, 2)),
    )
    for i, (owner, end) in enumerate(zip(owners, ends, strict=True)):
        origin = vertices[owner]
        direction = end - origin
        pvec = np.cross(direction, e2)
        det = np.einsum("fk,fk->f", e1, pvec)
        with np.errstate(divide="ignore", invalid="ignore"):
            tvec = origin - p0
            u = np.einsum("fk,fk->f", tvec, pvec) / det
            qvec = np.cross(tvec, e1)
            v = (qvec @ direction) / det
            t = np.einsum("fk,fk->f", e2, qvec) / det
        hit = (det != 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9) & (t < 1 - 1e-9)
        hit &= ~(faces == owner).any(axis=1)
        assert pruned[i] == hit.any()
    assert 0 < pruned.sum() < len(pruned)


def test_fold_count() -> None:
    """A face folds when its normal turns by more than 90 degrees."""
    vertices = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    faces = np.array([[0, 1, 2], [1, 3, 2]])
    moved = vertices.copy()
    assert ref.fold_count(vertices, moved, faces) == 0
    moved[3] = [0.2, 0.2, 0.1]  # across the shared edge: the second face flips
    assert ref.fold_count(vertices, moved, faces) == 1
    # A sliver (height 1% of its longest edge) that flips is no fold; at 3% it is.
    for height, folds in ((0.01, 0), (0.03, 1)):
        sliver = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, height, 0]])
        flipped = sliver * [1, -1, 1]
        assert ref.fold_count(sliver, flipped, np.array([[0, 1, 2]])) == folds


def _midpoint_subdivision(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every triangle into four at its edges' midpoints (the same surface, non-manifold or not)."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    unique, index = np.unique(edges, axis=0, return_inverse=True)
    middle = len(vertices) + index.reshape(-1, 3)
    a, b, c = faces.T
    ab, bc, ca = middle.T
    fine = np.stack([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]], axis=0)
    fine = fine.transpose(0, 2, 1).reshape(-1, 3)
    return np.vstack([vertices, vertices[unique].mean(axis=1)]), fine


def test_a_drooping_quadruped_head_is_grounded(tmp_path: Path) -> None:
    """The pig's plain SD head (1.2) would sink its head into the ground: head 0 becomes the
    oracle's grounded rho_H, and the output's head clears the lowest paw as it asks."""
    from sdstylize import corpus

    sdstylize.load()
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(corpus.folder() / "pig.ply"))
    meshes.meshing_remove_duplicate_vertices()  # the oracle does not weld
    vertices = meshes.current_mesh().vertex_matrix().copy()
    faces = meshes.current_mesh().face_matrix().astype(np.int64)
    # Past kWeightVertices (2,500), the filter's bone heat is on these vertices, as the oracle's.
    while len(vertices) < 2500:
        vertices, faces = _midpoint_subdivision(vertices, faces)
    meshes.add_mesh(pymeshlab.Mesh(vertices, faces), "pig, subdivided")
    saved = tmp_path / "pig.skeleton.json"
    report = meshes.apply_filter(sdstylize.FILTER, save_skeleton_file=str(saved))
    after = meshes.current_mesh().vertex_matrix()
    skeleton = ref.Skeleton.from_file(saved)
    dominant = ref.bone_heat_weights(vertices, faces, skeleton).argmax(axis=1)
    width = ref.body_width(vertices, skeleton, dominant)
    grounded, lift = ref.grounded_sd_head(vertices, skeleton, dominant, width, ref.Parameters())
    assert grounded > ref.sd_head(skeleton) + 0.1
    assert np.linalg.norm(lift) == 0 and report["neck_lift_degrees"] == 0
    assert report["head_proportion"] == pytest.approx(grounded, rel=1e-9)
    up, _ = skeleton.axes()
    head = dominant == skeleton.head
    height = np.ptp(after @ up)
    clearance = (after[head] @ up).min() - (after @ up).min()
    assert clearance > 0.1 * np.ptp(after[head] @ up), (clearance, height)


def test_a_hung_head_is_lifted_at_the_neck(tmp_path: Path) -> None:
    """A dog whose long head hangs forward and down: on legs shrunk to 0.3 of their length
    the head would touch the ground, and the neck is lifted by the smallest of the oracle's
    angles that clears it. The whole output is the oracle's, the turned neck and head
    included."""
    procedural.quadruped(target_vertices=4000, head_hung=True).save(tmp_path, "hung")
    character = _character(tmp_path, "hung", head_radius=0.0)
    skeleton = character.skeleton
    dominant = character.weights.argmax(axis=1)
    width = ref.body_width(character.vertices, skeleton, dominant)
    params = ref.Parameters().as_float32()
    grounded, lift = ref.grounded_sd_head(character.vertices, skeleton, dominant, width, params)
    assert grounded > ref.sd_head(skeleton)
    assert np.degrees(np.linalg.norm(lift)) > 0
    assert compare(character, marks=False) <= TOLERANCE
