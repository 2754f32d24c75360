"""The SD Stylization filter's contract, the behaviours a user can check (README), through
pymeshlab, on characters with known skeletons."""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pymeshlab
import pytest
import sdstylize
from scipy.spatial import cKDTree
from sdfilter import (
    REPO,
    SAMPLE_CHARACTERS,
    Character,
    arrays,
    cgal,
    inverted_faces,
    mesh_set,
    procedural,
    select_faces,
    sphere_fit,
    stylize,
    uniform_laplacian,
)
from sdstylize import geometry, quality, render
from sdstylize.params import UP_AXES
from sdstylize.procedural import mirror_map
from sdstylize.skeleton import Skeleton


def height(vertices: np.ndarray) -> float:
    return float(np.ptp(vertices[:, 1]))


def test_same_connectivity_and_every_other_attribute():
    hero = procedural("humanoid_A")
    ms = mesh_set(hero)
    ms.compute_color_by_function_per_vertex(x="x*255", y="y*100", z="128")
    ms.compute_scalar_by_function_per_vertex(q="x+2*y")
    ms.compute_texcoord_parametrization_triangle_trivial_per_wedge()
    before = ms.current_mesh()
    faces = before.face_matrix().copy()
    colors = before.vertex_color_matrix().copy()
    quality = before.vertex_scalar_array().copy()
    uv = before.wedge_tex_coord_matrix().copy()
    vertices = before.vertex_matrix().copy()
    _, _, out = stylize(hero, ms)
    after = ms.current_mesh()
    assert after.vertex_number() == len(vertices)
    assert np.array_equal(after.face_matrix(), faces)
    assert np.array_equal(after.vertex_color_matrix(), colors)
    assert np.array_equal(after.vertex_scalar_array(), quality)
    assert np.array_equal(after.wedge_tex_coord_matrix(), uv)
    assert not np.allclose(out, vertices)


@pytest.mark.parametrize(
    ("rho_h", "rho_bf", "delta"), [(2.5, 0.0, 0.55), (1.5, 0.3, 0.2), (3.7, 1.9, 1.0), (5, 5, 0.4)]
)
@pytest.mark.parametrize("name", ["humanoid", "quadruped"])
def test_target_skeleton_meets_equation_one_exactly(name, rho_h, rho_bf, delta):
    _, r, _ = stylize(
        SAMPLE_CHARACTERS[name](),
        head_proportion=rho_h,
        body_to_feet_proportion=rho_bf,
        body_width_proportion=delta,
    )
    # MeshLab keeps float parameters in single precision: the filter gets float32(value).
    assert r["head_proportion"] == pytest.approx(float(np.float32(rho_h)), rel=1e-9)
    expected_bf = float(np.float32(rho_bf)) if rho_bf else r["input_body_to_feet_proportion"]
    assert r["body_to_feet_proportion"] == pytest.approx(expected_bf, rel=1e-9)
    assert r["body_width_proportion"] == pytest.approx(float(np.float32(delta)), rel=1e-9)


@pytest.mark.parametrize("name", ["humanoid", "armadillo"])
def test_lower_head_proportion_gives_a_bigger_head(name):
    character = SAMPLE_CHARACTERS[name]()
    original = arrays(character)[0]
    head = original[:, 1] > character.joints["head"][1]  # above the chin level
    ratios, reported = [], []
    for rho in (5.0, 4.0, 3.0, 2.5, 2.0, 1.5):
        _, r, out = stylize(character, head_proportion=rho)
        ratios.append(height(out) / np.ptp(out[head, 1]))
        reported.append(r["measured_head_proportion"])
    assert all(np.diff(ratios) < 0), ratios  # height / head falls: the head grows
    assert all(np.diff(reported) < 0), reported


def test_higher_body_to_feet_gives_a_longer_body():
    hero = procedural("humanoid_A")
    joints = hero.joints
    original = arrays(hero)[0]
    legs = original[:, 1] < joints["l_hip"][1]
    head = original[:, 1] > joints["head"][1]
    body_over_legs = []
    for rho_bf in (0.5, 1.0, 2.0, 4.0):
        _, _, out = stylize(hero, body_to_feet_proportion=rho_bf)
        leg = out[legs, 1].max() - out[legs, 1].min()
        body = out[head, 1].min() - out[legs, 1].max()
        body_over_legs.append(body / leg)
    assert all(np.diff(body_over_legs) > 0), body_over_legs


def test_lower_body_width_gives_a_narrower_body():
    hero = procedural("humanoid_A")
    joints = hero.joints
    original = arrays(hero)[0]
    torso = (original[:, 1] > joints["l_hip"][1]) & (original[:, 1] < joints["neck"][1])
    torso &= np.abs(original[:, 0]) < abs(joints["l_shoulder"][0])
    head = original[:, 1] > joints["head"][1]
    widths, reported = [], []
    for delta in (1.0, 0.8, 0.55, 0.3, 0.2):
        _, r, out = stylize(hero, body_width_proportion=delta)
        widths.append(np.ptp(out[torso, 0]) / np.ptp(out[head, 1]))
        reported.append(r["measured_body_width_proportion"])
    assert all(np.diff(widths) < 0), widths
    assert all(np.diff(reported) < 0), reported


@pytest.mark.parametrize("delta", [0.8, 0.2])
def test_legs_stay_stubby_when_the_body_narrows(delta):
    """Stubby limbs (R_j >= 0.8 k_j): narrowing the body to 0.2 head lengths (R far below the
    legs' length scale) leaves each leg nearly as thick for its length as in the input."""
    dog = procedural("quadruped")
    joints = dog.joints
    before = arrays(dog)[0]
    _, report, after = stylize(dog, body_width_proportion=delta)
    for parent, child in [("l_elbow", "l_wrist"), ("l_knee", "l_ankle")]:
        a, b = joints[parent], joints[child]
        a2, b2 = report[f"target_joint_{parent}"], report[f"target_joint_{child}"]
        # The leg's middle: the vertices within 1.5 input radii of the bone's middle third.
        t = (before - a) @ (b - a) / ((b - a) @ (b - a))
        radius = geometry.segment_distances(before, a, b)
        middle = (t > 1 / 3) & (t < 2 / 3)
        leg = middle & (
            radius < 1.5 * np.median(radius[middle & (radius < 0.5 * np.linalg.norm(b - a))])
        )
        thick_in = np.median(radius[leg]) / np.linalg.norm(b - a)
        thick_out = np.median(geometry.segment_distances(after[leg], a2, b2)) / np.linalg.norm(
            b2 - a2
        )
        assert thick_out >= 0.75 * thick_in, (parent, thick_in, thick_out)


def test_head_sphere_weight_makes_the_head_rounder():
    armadillo = cgal("armadillo")
    joints = armadillo.joints
    original = arrays(armadillo)[0]
    middle = (joints["head"] + joints["head_top"]) / 2
    length = np.linalg.norm(joints["head_top"] - joints["head"])
    head = np.linalg.norm(original - middle, axis=1) < 0.6 * length
    roughness = []
    for w in (0.0, 0.3, 1.0, 3.0):
        _, _, out = stylize(armadillo, w_head_sphere=w)
        _, radius, rms = sphere_fit(out[head])
        roughness.append(rms / radius)
    assert all(np.diff(roughness) < 0), roughness


def test_smoothing_weight_smooths():
    armadillo = cgal("armadillo")
    faces = arrays(armadillo)[1]
    mean_laplacian = []
    for w in (0.0, 1.0, 10.0, 100.0):
        _, _, out = stylize(armadillo, w_smooth=w)
        lap = uniform_laplacian(faces, len(out)) @ out
        mean_laplacian.append(np.linalg.norm(lap, axis=1).mean() / height(out))
    assert all(np.diff(mean_laplacian) < 0), mean_laplacian


def neck_marks(character: Character, vertices: np.ndarray, faces: np.ndarray, lo, hi):
    """Faces around the neck bone whose vertices project into [lo, hi] of it."""
    a, b = character.joints["chest"], character.joints["head"]
    axis = b - a
    t = (vertices - a) @ axis / (axis @ axis)
    near = np.linalg.norm(vertices - (a + np.clip(t, 0, 1)[:, None] * axis), axis=1) < 0.12
    inside = near & (t > lo) & (t < hi)
    return inside[faces].all(axis=1), t


def test_stretch_lengthens_the_marked_part_along_its_bone():
    dog = procedural("quadruped_longneck")
    ms = mesh_set(dog)
    vertices, faces = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    marked, _ = neck_marks(dog, vertices, faces, 0.35, 0.65)
    in_marks = np.unique(faces[marked])
    whole_neck = np.unique(neck_marks(dog, vertices, faces, 0.0, 1.0)[0].nonzero()[0])
    neck_vertices = np.unique(faces[whole_neck])
    axis = dog.joints["head"] - dog.joints["chest"]
    axis /= np.linalg.norm(axis)
    marked_length, share = [], []
    for stretch in (0.0, 0.5, 1.0, 2.0):
        ms = mesh_set(dog)
        select_faces(ms, marked)
        _, r, out = stylize(dog, ms, stretch_factor=stretch)
        assert r["marked_vertices"] == len(in_marks)
        along = out @ axis
        marked_length.append(np.ptp(along[in_marks]))
        share.append(marked_length[-1] / np.ptp(along[neck_vertices]))
    assert all(np.diff(marked_length) > 0), marked_length
    assert all(np.diff(share) > 0), share  # longer relative to the rest of the neck too


def test_enlarge_pushes_the_marked_hump_away_from_the_spine():
    camel = cgal("camel")
    ms = mesh_set(camel)
    vertices, faces = ms.current_mesh().vertex_matrix(), ms.current_mesh().face_matrix()
    hump = (vertices[faces, 1].min(axis=1) > 0.3) & (vertices[faces, 2].max(axis=1) < 0.05)
    marked = np.unique(faces[hump])
    prominence = []
    for enlarge in (0.0, 0.5, 1.0):
        ms = mesh_set(camel)
        select_faces(ms, hump)
        _, _, out = stylize(camel, ms, enlarge_factor=enlarge)
        spine = camel.joints["spine"]
        prominence.append(np.linalg.norm(out[marked] - spine, axis=1).max())
    assert all(np.diff(prominence) > 0), prominence


def test_emphasis_without_selection_changes_nothing():
    hero = procedural("humanoid_A")
    _, _, plain = stylize(hero)
    _, r, emphasized = stylize(hero, stretch_factor=1.0, enlarge_factor=1.0)
    assert r["marked_vertices"] == 0
    assert r["emphasis_without_selection"]  # and the log says so
    assert np.array_equal(plain, emphasized)


@pytest.mark.parametrize("name", ["humanoid_A", "humanoid_T", "quadruped"])
def test_symmetric_input_gives_symmetric_output(name):
    character = procedural(name)
    original = arrays(character)[0]
    mirror = mirror_map(original)
    _, _, out = stylize(character)
    mirrored = out[mirror] * np.array([-1.0, 1.0, 1.0])
    assert np.abs(mirrored - out).max() < 1e-9 * height(out)


# The environment the test session started with: Dask's LocalCluster (the batch tests) sets
# OPENBLAS_NUM_THREADS=1 in this process, and a different BLAS thread count changes the last
# bits of a factorization.
_ENVIRONMENT = dict(os.environ)


def test_same_input_gives_the_same_output_bit_for_bit():
    script = (
        "import sys, numpy as np, pymeshlab, sdstylize; sdstylize.load()\n"
        "ms = pymeshlab.MeshSet(); ms.load_new_mesh(sys.argv[1])\n"
        "ms.apply_filter(sdstylize.FILTER, skeleton_file=sys.argv[2], template='biped')\n"
        "sys.stdout.buffer.write(ms.current_mesh().vertex_matrix().tobytes())\n"
    )
    armadillo = cgal("armadillo")
    runs = [
        subprocess.run(
            [sys.executable, "-c", script, str(armadillo.mesh), str(armadillo.skeleton)],
            capture_output=True,
            check=True,
            cwd=REPO,
            env=_ENVIRONMENT,
        ).stdout
        for _ in range(2)
    ]
    assert runs[0] == runs[1]
    # In this process too: a fresh binding and factorization (another mesh in between).
    _, _, first = stylize(armadillo)
    stylize(procedural("quadruped"))
    _, _, second = stylize(armadillo)
    assert first.tobytes() == second.tobytes()


@pytest.mark.parametrize("name", ["humanoid", "quadruped", "armadillo", "camel"])
def test_a_subdivided_mesh_gives_the_same_shape(name):
    character = SAMPLE_CHARACTERS[name]()
    _, _, coarse = stylize(character)
    original = arrays(character)[0]
    ms = mesh_set(character)
    ms.meshing_surface_subdivision_midpoint(iterations=1, threshold=pymeshlab.PercentageValue(0))
    fine_input = ms.current_mesh().vertex_matrix().copy()
    assert len(fine_input) > 3.9 * len(original)  # every face split in four
    distance, same = cKDTree(fine_input).query(original)
    assert distance.max() == 0.0
    _, _, fine = stylize(character, ms)
    assert np.linalg.norm(fine[same] - coarse, axis=1).max() < 0.005 * height(coarse)


def test_the_iterative_solve_of_big_meshes_gives_the_same_shape():
    """Above 150,000 vertices the filter solves by conjugate gradients: the camel subdivided to
    156k vertices (iterative) matches it at 39k (direct) as closely as two resolutions do."""
    camel = cgal("camel")
    ms = mesh_set(camel)
    midpoint = {"iterations": 1, "threshold": pymeshlab.PercentageValue(0)}
    ms.meshing_surface_subdivision_midpoint(**midpoint)
    medium = ms.current_mesh().vertex_matrix().copy()
    _, direct, coarse = stylize(camel, ms)
    ms = mesh_set(camel)
    for _ in range(2):
        ms.meshing_surface_subdivision_midpoint(**midpoint)
    fine_input = ms.current_mesh().vertex_matrix().copy()
    assert len(fine_input) > 150_000
    _, iterative, fine = stylize(camel, ms)
    assert direct["cg_iterations"] == 0
    assert 0 < iterative["cg_iterations"] < 50
    assert iterative["relative_residual"] < 1e-7 and iterative["inverted_faces"] == 0
    distance, same = cKDTree(fine_input).query(medium)
    assert distance.max() == 0.0
    assert np.linalg.norm(fine[same] - coarse, axis=1).max() < 0.005 * height(coarse)


@pytest.mark.parametrize("rho", [2.0, 2.5, 3.0])
@pytest.mark.parametrize("name", ["humanoid", "quadruped", "armadillo", "camel"])
def test_no_folds_on_the_sample_characters(name, rho):
    character = SAMPLE_CHARACTERS[name]()
    ms = mesh_set(character)
    before = ms.current_mesh().vertex_matrix().copy()
    faces = ms.current_mesh().face_matrix()
    _, r, out = stylize(character, ms, head_proportion=rho)
    assert inverted_faces(before, out, faces) == 0
    assert r["inverted_faces"] == 0


@pytest.mark.parametrize("name", ["armadillo", "cow", "man", "diplodocus"])
def test_a_dense_mesh_at_the_lowest_head_proportion_keeps_its_surface_the_right_way_out(name):
    """At head_proportion 1.5, with the automatic skeleton, the targets fold the shoulders
    under the head (575 of the Armadillo's 52,000 faces were left folded, 29 of the cow's
    5,804). Stiffened toward the input's shape there the folds fell to 33 and 3 (the CGAL
    man's to 342, the diplodocus' to 61); untangled vertex by vertex into the half-spaces where
    their faces keep the input's side, none is left, and the surface is not crushed."""
    character = cgal(name)
    ms = mesh_set(character)
    before = ms.current_mesh().vertex_matrix().copy()
    faces = ms.current_mesh().face_matrix()
    report = ms.apply_filter(sdstylize.FILTER, head_proportion=1.5)
    after = ms.current_mesh().vertex_matrix()
    folds = inverted_faces(before, after, faces)
    assert folds == report["inverted_faces"]
    assert folds == 0, f"{folds} of {len(faces)} faces folded"
    assert quality.crushed_share(before, after, faces) <= 0.005


@pytest.mark.parametrize(
    "name",
    [
        "armadillo",
        "bull",
        "camel",
        "cow",
        "diplodocus",
        pytest.param(
            "elephant",
            marks=pytest.mark.xfail(
                strict=True,
                reason="issue 9: its head bone runs up its raised trunk, so the trunk is the "
                "head and the ears are not; the head's hold off the ground keeps its legs long",
            ),
        ),
        "homer",
        "man",
    ],
)
def test_at_the_defaults_every_sample_s_head_grows_against_its_figure(name, tmp_path):
    """The default head proportion means SD for every character: the head's share of the
    figure (the bounding box of the vertices nearest the head bone, over the whole one's; an
    oracle independent of the filter's weights) grows at least 1.5 times, the measured head
    proportion stays above 1.1 (the head does not span the whole height), and the legs get
    shorter against the figure (the legs' vertices' extent along up over the height)."""
    ms = mesh_set(cgal(name))
    before = ms.current_mesh().vertex_matrix().copy()
    skeleton_file = tmp_path / "skeleton.json"
    report = ms.apply_filter(sdstylize.FILTER, save_skeleton_file=str(skeleton_file))
    after = ms.current_mesh().vertex_matrix()
    skeleton = Skeleton.parse(skeleton_file.read_text())
    share = quality.head_share_ratio(before, after, skeleton)
    up = render.axis(UP_AXES[int(report["up_axis"])])
    legs = quality.legs_share_ratio(before, after, skeleton, up)
    assert legs < 1.0, f"legs share x {legs:.3f}"
    assert share >= quality.HEAD_SHARE_GROWTH, f"head share grew {share:.3f}x"
    assert report["measured_head_proportion"] > quality.HEAD_PROPORTION_FLOOR


@pytest.mark.parametrize("name", ["humanoid_A", "humanoid_T"])
def test_the_head_keeps_its_size(name):
    """The SD head keeps its size (the head bone keeps its length and width): the procedural
    biped's head (above its head joint) spans the same box after the filter, within 1% on each
    axis, with the round-head term off (it rounds the head on purpose). With the neck's width
    scale on the neck's weight in the skull, humanoid_A's head came out 8% narrower (0.918)."""
    hero = procedural(name)
    before = arrays(hero)[0]
    head = before[:, 1] > hero.joints["head"][1]
    _, _, after = stylize(hero, w_head_sphere=0.0)
    ratio = np.ptp(after[head], axis=0) / np.ptp(before[head], axis=0)
    assert np.abs(ratio - 1).max() < 0.01, ratio


def test_reports_the_measured_proportions_next_to_the_skeletons():
    hero = procedural("humanoid_A")
    joints = hero.joints
    original = arrays(hero)[0]
    head = original[:, 1] > joints["head"][1]
    _, r, out = stylize(hero, head_proportion=2.5)
    assert r["head_proportion"] == pytest.approx(2.5, rel=1e-7)
    # Measured on the mesh, independently: height over the head's height.
    measured = height(out) / np.ptp(out[head, 1])
    assert r["measured_head_proportion"] == pytest.approx(measured, rel=0.05)
    assert r["input_measured_head_proportion"] == pytest.approx(
        height(original) / np.ptp(original[head, 1]), rel=0.05
    )
    assert r["relative_residual"] < 1e-10
    assert r["inverted_faces"] == 0
    for phase in ("time_weights", "time_assembly", "time_factor", "time_solve"):
        assert r[phase] >= 0


def test_changing_only_the_proportions_reuses_the_factorization():
    armadillo = cgal("armadillo")
    ms = mesh_set(armadillo)
    stylize(armadillo, ms, head_proportion=2.5)
    ms.load_new_mesh(str(armadillo.mesh))  # the same input again, as the GUI preview does
    _, again, reused = stylize(armadillo, ms, head_proportion=3.0)
    assert again["reused_factorization"]
    assert again["time_weights"] == again["time_factor"] == 0.0
    stylize(procedural("quadruped"))  # another mesh: the cache moves on
    _, fresh, recomputed = stylize(armadillo, head_proportion=3.0)
    assert not fresh["reused_factorization"]
    assert np.array_equal(reused, recomputed)


def mlx_parameters(path) -> dict[str, str]:
    (sd,) = [f for f in ET.parse(path).getroot() if f.get("name") == "SD Stylization"]
    return {p.get("name"): p.get("value") for p in sd}


def test_filters_mlx_holds_the_filter_at_its_defaults():
    defaults = mesh_set(procedural("humanoid_A")).filter_parameter_values(sdstylize.FILTER)
    saved = mlx_parameters(REPO / "filters.mlx")
    assert saved.keys() == defaults.keys()
    for name, value in defaults.items():
        if isinstance(value, bool):
            assert saved[name] == str(value).lower(), name
        elif isinstance(value, (int, float)):
            assert float(saved[name]) == pytest.approx(value, rel=1e-6), name
        else:
            assert saved[name] == str(value), name


def test_filters_mlx_gives_the_same_result_as_apply_filter(tmp_path):
    hero = procedural("humanoid_A")
    tree = ET.parse(REPO / "filters.mlx")
    (skeleton,) = [p for p in tree.iter("Param") if p.get("name") == "skeleton_file"]
    skeleton.set("value", str(hero.skeleton))
    script = tmp_path / "sd.mlx"
    tree.write(script)
    ms = mesh_set(hero)
    ms.load_filter_script(str(script))
    ms.apply_filter_script()
    _, _, direct = stylize(hero)
    assert np.array_equal(ms.current_mesh().vertex_matrix(), direct)
