"""The four checks of sdstylize.quality on synthetic meshes whose answers are known by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sdstylize import quality
from sdstylize.skeleton import BONES, Skeleton

UP = np.array([0.0, 1.0, 0.0])


def box(low, high) -> tuple[np.ndarray, np.ndarray]:
    """An axis-aligned box as exporters write a hard-edged one: each side its own four
    vertices (12 seam copies of the 8 corners), triangles facing outwards."""
    low, high = np.asarray(low, float), np.asarray(high, float)
    vertices, faces = [], []
    for axis in range(3):
        for side in (0, 1):
            u, v = (axis + 1) % 3, (axis + 2) % 3
            corners = []
            for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
                p = low.copy()
                p[axis] = (low, high)[side][axis]
                p[u] = (low, high)[a][u]
                p[v] = (low, high)[b][v]
                corners.append(p)
            base = len(vertices)
            vertices += corners
            quad = [[0, 1, 2], [0, 2, 3]] if side else [[0, 2, 1], [0, 3, 2]]
            faces += [[base + i for i in tri] for tri in quad]
    return np.array(vertices), np.array(faces)


def join(*meshes):
    vertices, faces, base = [], [], 0
    for v, f in meshes:
        vertices.append(v)
        faces.append(f + base)
        base += len(v)
    return np.vstack(vertices), np.vstack(faces)


def test_box_faces_outwards():
    vertices, faces = box([0, 0, 0], [1, 1, 1])
    centres = vertices[faces].mean(axis=1) - 0.5
    assert (np.einsum("fk,fk->f", quality.face_normals(vertices, faces), centres) > 0).all()


def test_seams_of_a_split_box_stay_closed_when_it_is_scaled():
    before, _ = box([0, 0, 0], [1, 1, 1])
    assert len(quality.coincident_pairs(before)) == 8 * 3  # three copies of each corner
    assert quality.seam_gap(before, 2 * before + 5, UP) == 0.0


def test_a_seam_opened_by_hand_is_measured():
    before, _ = box([0, 0, 0], [1, 1, 1])
    after = before.copy()
    after[0] += [0.0, 0.0, 0.01]  # one copy of a corner moved off the other two
    assert quality.seam_gap(before, after, UP) == pytest.approx(0.01)
    assert quality.seam_gap(before, after, UP) > quality.SEAM_TOLERANCE


def test_point_triangle_distances_in_every_region():
    triangle = np.array([[[0.0, 0, 0], [2, 0, 0], [0, 2, 0]]])
    points = np.array(
        [
            [0.5, 0.5, 3.0],  # above the inside: the height
            [-1.0, -1.0, 0.0],  # beyond corner a
            [3.0, -1.0, 0.0],  # beyond corner b
            [1.0, -2.0, 0.0],  # beside edge ab
            [2.0, 2.0, 0.0],  # beside edge bc
            [-3.0, 1.0, 0.0],  # beside edge ca
        ]
    )
    expected = [3.0, math.sqrt(2), math.sqrt(2), 2.0, math.sqrt(2), 3.0]
    assert quality.point_triangle_distances(points, triangle) == pytest.approx(expected)


def hatted():
    """A 1 x 1 x 1 body and a 0.2-wide hat standing on the middle of its top: the hat's
    corners are far from the body's corners, but its base lies on the body's top."""
    body = box([0, 0, 0], [1, 1, 1])
    hat = box([0.4, 1.0, 0.4], [0.6, 1.2, 0.6])
    return join(body, hat), len(body[0])


def test_parts_are_found_after_welding_and_gaps_are_to_surfaces():
    (vertices, faces), body = hatted()
    part = quality.welded_parts(vertices, faces)
    assert part.max() == 1 and len(set(part[:body])) == 1
    assert quality.part_gaps(vertices, faces, part) == pytest.approx([0.0, 0.0])


@pytest.mark.parametrize("lift, attached", [(0.01, True), (0.1, False)])
def test_a_part_moved_off_fails(lift: float, attached: bool):
    (before, faces), body = hatted()
    after = before.copy()
    after[body:] += [0.0, lift, 0.0]
    drift, parts = quality.part_drift(before, after, faces, UP)
    assert parts == 2
    assert drift == pytest.approx(lift / (1.2 + lift))
    assert (drift <= quality.TOUCHING) == attached


def test_a_far_part_may_move():
    body = box([0, 0, 0], [1, 1, 1])
    moon = box([3, 0, 0], [3.2, 0.2, 0.2])
    before, faces = join(body, moon)
    after = before.copy()
    after[len(body[0]) :] += [2.0, 0.0, 0.0]
    assert quality.part_drift(before, after, faces, UP)[0] == 0.0


def test_a_flipped_face_is_a_fold_and_a_flipped_sliver_is_not():
    before = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 0.5, 0], [0.5, 0.005, 0]])
    faces = np.array([[0, 1, 2], [0, 1, 3]])  # a real triangle, then a sliver on its base
    after = before * [1.0, -1.0, 1.0]  # both apexes mirrored across the base
    assert quality.sliver_faces(before, faces).tolist() == [False, True]
    assert quality.inverted_faces(before, after, faces) == 1
    assert quality.inverted_faces(before, 3 * before, faces) == 0


def test_a_box_mirrored_in_x_folds_except_where_it_faces_x():
    # A mirror turns every normal n into -M n: the y and z sides turn over; the x sides swap
    # places and keep their normals (inside out, but not turned).
    before, faces = box([0, 0, 0], [1, 1, 1])
    assert quality.inverted_faces(before, before * [-1.0, 1.0, 1.0], faces) == 8


def column_skeleton() -> Skeleton:
    """A biped whose head bone runs from y = 10 to 12, every other bone below y = 10."""
    joints = {name: np.array([0.0, 0.0, 0.0]) for bone in BONES["biped"].values() for name in bone}
    joints |= {
        "pelvis": np.array([0.0, 4.0, 0.0]),
        "spine": np.array([0.0, 6.0, 0.0]),
        "neck": np.array([0.0, 9.0, 0.0]),
        "head": np.array([0.0, 10.0, 0.0]),
        "head_top": np.array([0.0, 12.0, 0.0]),
    }
    for side, x in (("l", 1.0), ("r", -1.0)):
        for name, y in (("shoulder", 8.5), ("elbow", 7), ("wrist", 5.5), ("hand", 4.5)):
            joints[f"{side}_{name}"] = np.array([x, y, 0.0])
        for name, y in (("hip", 4), ("knee", 2), ("ankle", 0.2), ("toe", 0.0)):
            joints[f"{side}_{name}"] = np.array([x / 2, y, 0.0])
    return Skeleton("biped", joints, "")


def column():
    """Points up the spine (y 0..8) and a head box (x, z in [-1, 1], y in [10.5, 12])."""
    spine = np.column_stack([np.zeros(9), np.arange(9.0), np.zeros(9)])
    grid = np.array(np.meshgrid([-1, 1], [10.5, 12], [-1, 1])).reshape(3, -1).T.astype(float)
    return np.vstack([spine, grid]), len(spine)


def test_head_share_of_a_head_doubled_in_size():
    before, body = column()
    skeleton = column_skeleton()
    assert quality.head_vertices(before, skeleton).tolist() == [False] * body + [True] * 8
    after = before.copy()
    centre = np.array([0.0, 11.25, 0.0])
    after[body:] = centre + 2 * (before[body:] - centre)
    # Head box: half-extents (1, 0.75, 1), then (2, 1.5, 2); whole: y 0..12, then 0..12.75.
    share_in = math.sqrt(4 + 2.25 + 4) / math.sqrt(4 + 144 + 4)
    share_out = math.sqrt(16 + 9 + 16) / math.sqrt(16 + 12.75**2 + 16)
    ratio = quality.head_share_ratio(before, after, skeleton)
    assert ratio == pytest.approx(share_out / share_in)
    assert quality.head_share_ratio(before, 3 * before, skeleton) == pytest.approx(1.0)


def test_legs_share_of_legs_halved_in_length():
    """Two legs of points (x = +-0.5, y 0..3.5) under the column's spine from the pelvis up:
    halved in length, with the body and head lowered by 1.75 onto them, their share of the
    height goes from 3.5 / 12 to 1.75 / 10.25."""
    column_points, _ = column()
    legs = np.array([[x, y, 0.0] for x in (-0.5, 0.5) for y in np.linspace(0.0, 3.5, 8)])
    body = column_points[column_points[:, 1] >= 4.0]
    before = np.vstack([legs, body])
    skeleton = column_skeleton()
    bones = quality.nearest_bones(before, skeleton)
    assert all(name.endswith(("_thigh", "_shin", "_foot")) for name in bones[: len(legs)])
    assert not any(
        name.endswith(("_hip", "_thigh", "_shin", "_foot")) for name in bones[len(legs) :]
    )
    after = before.copy()
    after[: len(legs), 1] /= 2
    after[len(legs) :, 1] -= 1.75
    expected = (1.75 / 10.25) / (3.5 / 12)
    assert quality.legs_share_ratio(before, after, skeleton, UP) == pytest.approx(expected)
    assert quality.legs_share_ratio(before, 3 * before, skeleton, UP) == pytest.approx(1.0)


def sd_quality(after, expected="biped", proportion=2.5):
    before, _ = column()
    faces = np.array([[0, 1, len(before) - 1]])
    return quality.measure(
        before,
        after,
        faces,
        up=UP,
        expected_template=expected,
        skeleton=column_skeleton(),
        head_proportion=proportion,
    )


def grown_head():
    before, body = column()
    after = before.copy()
    after[body:] = [0.0, 11.25, 0.0] + 2 * (before[body:] - [0.0, 11.25, 0.0])
    return after


def test_reads_sd_needs_the_template_a_grown_head_and_a_real_proportion():
    assert sd_quality(grown_head()).reads_sd
    assert sd_quality(grown_head()).clean
    unchanged = sd_quality(column()[0])
    assert not unchanged.reads_sd and unchanged.head_share_ratio == pytest.approx(1.0)
    assert unchanged.failures() == ["head share grew 1.00x (< 1.5)"]
    wrong = sd_quality(grown_head(), expected="quadruped")
    assert wrong.failures() == ["template biped, not quadruped"]
    whole = sd_quality(grown_head(), proportion=1.0)
    assert not whole.clean and whole.failures() == ["measured head proportion 1.00"]


def test_a_biped_s_head_must_stand_over_its_body():
    """The column's head is right over its pelvis; moved 2.5 of its 12 across (on a raised
    hand), the same output no longer reads SD, however much its head grew."""
    before, _ = column()
    assert quality.head_offset(before, column_skeleton(), UP) == 0.0
    skeleton = column_skeleton()
    skeleton.joints["head"] = skeleton.joints["head"] + [2.5, 0.0, 0.0]
    assert quality.head_offset(before, skeleton, UP) == pytest.approx(2.5 / 12)
    faces = np.array([[0, 1, len(before) - 1]])
    off = quality.measure(
        before, grown_head(), faces, up=UP, expected_template="biped", skeleton=skeleton,
        head_proportion=2.5,
    )  # fmt: skip
    assert not off.reads_sd and off.failures()[-1] == "head 0.21 of the height off the body"
    quadruped = Skeleton("quadruped", skeleton.joints, "")
    assert quality.head_offset(before, quadruped, UP) == 0.0


def test_the_pruned_surface_gap_is_the_least_distance_to_every_triangle():
    rng = np.random.default_rng(9)
    triangles = rng.uniform(0, 1, (300, 3, 3)) * [1, 1, 0.05] + [0, 0, 0.5]
    points = rng.uniform(0, 1, (200, 3))
    corners = triangles.reshape(-1, 3)
    brute = quality.point_triangle_distances(points, triangles).min()
    assert quality.surface_gap(points, corners, triangles) == pytest.approx(brute, rel=1e-12)


def test_run_measures_the_filter_on_a_file_as_it_comes(characters):
    """The whole path on the procedural biped (one closed part, no seams), which the filter
    stylizes cleanly: the skeleton it saved is read back and the result reads as SD."""
    result = quality.run(characters / "hero.ply", expected_template="biped", up="+Y")
    assert result.error is None and result.skeleton.template == "biped"
    q = result.quality
    assert q.parts == 1 and q.seam_gap == 0.0 and q.part_drift == 0.0
    assert q.folds == quality.inverted_faces(result.before, result.after, result.faces)
    assert (
        q.head_share_ratio > 1.0 and q.head_proportion == result.report["measured_head_proportion"]
    )
