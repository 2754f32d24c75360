"""The corpus of real game characters (issue 9), each loaded exactly as it comes and stylized at
the defaults with no skeleton file, measured by the four checks of sdstylize.quality. The
characters that come out clean stay clean; the issue's target, 90% clean, is not reached yet
(the README's "Real characters" lists every failure and its reason).

The characters are built by `make setup` (scripts/setup/fetch_corpus.sh) from Debian's game
data packages into build/samples/corpus; sdstylize.corpus lists them.
"""

from __future__ import annotations

import numpy as np
import pymeshlab
import pytest
from sdstylize import FILTER, corpus, load, quality, render

TARGET = 0.9
"""The share of the corpus that must come out clean (issue 9)."""
CLEAN = {
    "anubis_warrior", "battlemage", "behemoth", "boar", "bull", "camel", "donkey", "fox",
    "giraffe",
    "gladiator", "horse", "indian_archer", "indian_horseman", "lion", "minetest_player", "mummy",
    "ortnok",
    "princess", "rhino", "roman_cavalry", "roman_general", "sarge", "shaman", "sheep", "shevaar",
    "taman", "tribune", "ufo_soldier", "valkyrie", "war_elephant", "wild_sow",
}  # fmt: skip
"""The characters clean today (make corpus): a change that breaks one is a regression."""


@pytest.fixture(scope="module")
def runs() -> dict[str, quality.Run]:
    folder = corpus.folder()
    return {
        c.name: quality.run(folder / c.file, expected_template=c.template, up=c.up)
        for c in corpus.CHARACTERS
    }


def loaded(character: corpus.Character) -> tuple[np.ndarray, np.ndarray, bool]:
    """The file's vertices and faces as pymeshlab reads them, and whether it has texture
    coordinates (copies: a Mesh is a view into its living MeshSet)."""
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(corpus.folder() / character.file))
    mesh = meshes.current_mesh()
    textured = mesh.has_vertex_tex_coord() or mesh.has_wedge_tex_coord()
    return mesh.vertex_matrix().copy(), mesh.face_matrix().copy(), textured


def test_the_corpus_has_what_issue_9_asks_for():
    templates = [c.template for c in corpus.CHARACTERS]
    assert len(templates) >= 20
    assert templates.count("biped") >= 8 and templates.count("quadruped") >= 8
    seams = parts = low_poly = textured = 0
    for character in corpus.CHARACTERS:
        vertices, faces, has_uv = loaded(character)
        seams += len(quality.coincident_pairs(vertices)) > 0
        parts += quality.welded_parts(vertices, faces).max() > 0
        low_poly += 100 <= len(vertices) <= 2000
        textured += has_uv
    assert min(seams, parts, low_poly, textured) >= 5, (seams, parts, low_poly, textured)


@pytest.mark.parametrize("character", corpus.CHARACTERS, ids=lambda c: c.name)
def test_pymeshlab_reads_each_file_as_it_was_written(character: corpus.Character):
    """Nothing welded or dropped on the way: every vertex and face the game stores."""
    vertices, faces, has_uv = loaded(character)
    size = corpus.written(character.name)
    assert (len(vertices), len(faces)) == (size["vertices"], size["faces"])
    assert has_uv


@pytest.mark.parametrize(
    "character", [c for c in corpus.CHARACTERS if c.source == "pmd"], ids=lambda c: c.name
)
def test_an_animal_stands_in_its_bind_pose_as_modelled(character: corpus.Character):
    """0 A.D.'s animals as read from their PMD: on the ground plane (y = 0; the boar's hooves
    4% of its height above it) with +Y up, mirrored left to right across x = 0, closed once the
    seam copies are welded but for a few open edges (the pig's 27, 6% of its edges, the most)."""
    vertices, faces, _ = loaded(character)
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    size = high - low
    assert abs(low[1]) <= 0.05 * size[1], "the feet on the ground"
    assert abs(low[0] + high[0]) <= 0.01 * size[0], "left and right mirrored"
    assert size[1] > size[0], "standing, not lying on a side"
    _, welded = np.unique(vertices, axis=0, return_inverse=True)
    corners = welded.ravel()[faces]
    edges = np.sort(corners[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    _, uses = np.unique(edges, axis=0, return_counts=True)
    assert (uses == 1).sum() <= 0.1 * len(uses), "closed but for a few open edges"
    assert len(np.unique(vertices, axis=0)) < len(vertices), "UV seams as duplicated vertices"


def test_a_box_figure_keeps_a_vertex_per_corner_of_each_side():
    (player,) = (c for c in corpus.CHARACTERS if c.name == "minetest_player")
    vertices = loaded(player)[0]
    assert len(vertices) == 168 and len(np.unique(vertices, axis=0)) < len(vertices) / 2


def test_a_box_figure_is_rigged_by_its_boxes(runs: dict[str, quality.Run]):
    """The player's boxes: legs x in [-2.1, 0] and [0, 2.1] up to y 6.3, the torso to 12.6, the
    arms against its sides (|x| 2.1 to 4.2), the head up to 16.8."""
    run = runs["minetest_player"]
    assert run.skeleton is not None, run.error
    joints = run.skeleton.joints
    for side, sign in (("l", 1.0), ("r", -1.0)):
        for joint in ("hip", "knee", "ankle", "toe"):
            x, y, _ = joints[f"{side}_{joint}"] * [sign, 1, 1]
            assert 0 < x < 2.1 and 0 <= y <= 6.3, (side, joint)
        for joint in ("shoulder", "elbow", "wrist", "hand"):
            x, y, _ = joints[f"{side}_{joint}"] * [sign, 1, 1]
            assert 2.1 < x < 4.2 and 6.3 <= y <= 12.6, (side, joint)
    assert 6.3 < joints["pelvis"][1] < joints["neck"][1] < 12.6
    assert 12.6 - 0.5 < joints["head"][1] < joints["head_top"][1] <= 16.8


@pytest.mark.parametrize("name", sorted(CLEAN))
def test_the_clean_characters_stay_clean(runs: dict[str, quality.Run], name: str):
    run = runs[name]
    assert run.quality is not None, run.error
    assert run.quality.clean, "; ".join(run.quality.failures())


@pytest.mark.xfail(
    strict=True,
    reason="issue 9 stays open: 31 of 36 clean (a refusal, the pig's low head, a trunk head, props "
    "counted in the head)",
)
def test_at_least_90_percent_of_the_corpus_comes_out_clean(runs: dict[str, quality.Run]):
    failures = {
        name: run.error or "; ".join(run.quality.failures())
        for name, run in runs.items()
        if run.quality is None or not run.quality.clean
    }
    clean = len(runs) - len(failures)
    listed = "\n".join(f"  {name}: {reason}" for name, reason in failures.items())
    assert clean >= TARGET * len(runs), (
        f"{clean} of {len(runs)} characters clean, the target is {TARGET:.0%}; failures:\n{listed}"
    )


LONGER_LEGS = {
    "boar": "its snout joint is drawn back to the middle of its head (the snout hangs too far "
    "below the head for the snout rule), so the rule that holds a low head up sees a short head "
    "and keeps the legs at 0.7 of their length while the body shrinks: 1.21",
    "roman_cavalry": "its rider and spear, carried at their size, make most of the output's "
    "height, and the horse's low head keeps its legs long: 1.08",
    "african_elephant": "its trunk is its head bone and reaches the ground, so its legs keep "
    "their length: 1.00",
}
"""The characters whose legs do not get shorter against the figure at the defaults, and why."""


@pytest.mark.parametrize(
    "name",
    [
        pytest.param(
            c.name,
            marks=[pytest.mark.xfail(strict=True, reason=LONGER_LEGS[c.name])]
            if c.name in LONGER_LEGS
            else [],
        )
        for c in corpus.CHARACTERS
    ],
)
def test_at_the_defaults_the_legs_get_shorter_against_the_figure(
    runs: dict[str, quality.Run], name: str
):
    """Issue 9's "its legs get shorter relative to its height": the vertical extent of the
    vertices nearest the leg bones, over the figure's height, shrinks (quality.legs_share_ratio,
    an oracle independent of the filter's weights and target skeleton)."""
    run = runs[name]
    if run.quality is None:
        pytest.skip(f"{name} is refused: {run.error}")
    assert run.quality.legs_share_ratio < 1.0, f"legs share x {run.quality.legs_share_ratio:.3f}"


FACING = {"0ad-data": -1.0, "megaglest-data": 1.0}
"""Along z, where each package's animals look: every 0 A.D. animal towards -z, every MegaGlest
mount towards +z (seen in their pictures)."""


@pytest.mark.parametrize("name", [c.name for c in corpus.CHARACTERS if c.template == "quadruped"])
def test_a_quadruped_looks_the_way_it_was_modelled(runs: dict[str, quality.Run], name: str):
    """The snout ahead of the chest and of the tail's tip: the fox's bushy tail is thicker
    than its head, and read by thickness alone the fox was fitted tail first (its ears then hang
    off the tail's chain, which now costs the fit)."""
    (character,) = (c for c in corpus.CHARACTERS if c.name == name)
    run = runs[name]
    if run.skeleton is None:
        pytest.skip(f"refused: {run.error}")
    forward = FACING[character.package]
    joint = run.skeleton.joints
    assert forward * (joint["snout"][2] - joint["chest"][2]) > 0
    assert forward * (joint["snout"][2] - joint["tail_tip"][2]) > 0


@pytest.mark.parametrize("name", ["rhino", "war_elephant", "boar", "pig", "fox"])
def test_a_low_head_is_held_up_on_legs_as_short_as_it_can_be(
    runs: dict[str, quality.Run], name: str
):
    """Where the SD head's legs would sink a low head into the ground, the head is held up
    either by a lifted neck on short legs (at least 0.3 of their length) or by longer legs,
    whichever leaves the legs shorter. The rhino and the war elephant lift their necks; the
    pig's and the fox's heads need longer legs (a lift of 45 degrees is not enough on legs at
    0.3), and so does the boar's, whose head bone is its snout (its neck is not lifted: that
    tilted its forequarters into a wedge)."""
    run = runs[name]
    report = run.report
    lifted = report["neck_lift_degrees"] > 0
    assert lifted == (name in ("rhino", "war_elephant"))
    if lifted:
        assert report["neck_lift_degrees"] <= 45 + 1e-9
    assert report["head_proportion"] < report["input_head_proportion"]
    assert run.quality is not None and run.quality.head_proportion > 1.1


RIDERS = ("war_elephant", "indian_horseman", "roman_cavalry", "tribune")


@pytest.mark.parametrize("name", RIDERS)
def test_a_rider_rides_its_mount(runs: dict[str, quality.Run], name: str):
    """No template fits a horse or an elephant with its rider, but the quadruped fits the mount
    without it (the rider left out as a prop, or the largest part alone): the rider and what it
    holds are carried as parts, on the body."""
    run = runs[name]
    assert run.quality is not None, run.error
    assert run.skeleton.template == "quadruped"
    assert run.report["attached_parts"] >= 1
    assert run.quality.parts_attached, f"a part drifted by {run.quality.part_drift:.3g}"


@pytest.mark.parametrize("name", ["anubis_warrior", "sorceress"])
def test_a_biped_with_a_prop_is_fitted_as_a_biped_without_it(
    runs: dict[str, quality.Run], name: str
):
    """A staff or a big hat spoils the fit of the whole figure (anubis_warrior fitted the
    quadruped best, at 0.51; the sorceress was refused, at 0.69): left out of the fit as a
    prop, the biped fits, and its largest part is not taken for a mount."""
    run = runs[name]
    assert run.quality is not None, run.error
    assert run.skeleton.template == "biped"
    assert run.report["embedding_cost"] < 0.4


@pytest.mark.parametrize("name", [c.name for c in corpus.CHARACTERS if c.template == "biped"])
def test_a_biped_s_head_bone_points_up(runs: dict[str, quality.Run], name: str):
    """From the chin to the top of the head. Slicing down anubis_warrior's tall jackal ear put
    its head's top below its chin and its neck at the top of its head (its shoulders then
    hung from there)."""
    run = runs[name]
    if run.skeleton is None:
        pytest.skip(f"{name} is refused: {run.error}")
    up = render.axis(next(c.up for c in corpus.CHARACTERS if c.name == name))
    head = run.skeleton.joints["head_top"] - run.skeleton.joints["head"]
    assert head @ up > 0.5 * np.linalg.norm(head)
    assert run.skeleton.joints["neck"] @ up < run.skeleton.joints["head"] @ up


def test_a_hunched_biped_s_head_bone_goes_through_its_head(runs: dict[str, quality.Run]):
    """The behemoth holds his horned head ahead of his shoulders, over no neck: the slices down
    from a horn widen into his hump all the way to the shoulders. Read from the widest slice,
    his head bone went up through the hump behind his head (its top 0.02 of his height ahead
    of the shoulders' middle, against his face's 0.15 to 0.4), and his head share grew 1.47
    times; read from the top of his head, 1.67."""
    run = runs["behemoth"]
    assert run.skeleton is not None, run.error
    joints = run.skeleton.joints
    height = quality.height(run.before, render.axis("+Y"))
    shoulders = 0.5 * (joints["l_shoulder"] + joints["r_shoulder"])
    assert joints["head_top"][2] - shoulders[2] > 0.08 * height  # MegaGlest units face +z
    assert run.quality.head_share_ratio >= quality.HEAD_SHARE_GROWTH


# Thor's horn tips, his highest vertices on either side of his helmet.
THOR_HORNS = np.array([[-0.221, 3.003, 0.031], [0.227, 3.002, 0.033]])


def test_a_horned_head_s_bone_goes_through_the_head_between_the_horns(
    runs: dict[str, quality.Run],
):
    """Thor's head chain ends on a horn: the slices down from its tip merge into his helmet,
    which was read as his head merging into his body, so his head bone stood on the horn's
    side, 0.07 of his height off his helmet's middle, beside his head; his hammer's handle
    behind his neck was nearest to it (his hammer then grew with his head, and his head share
    only 1.28 times). A merge that narrows to a neck below is read from the merge: the head
    and its top lie between the horns."""
    run = runs["thor"]
    assert run.skeleton is not None, run.error
    height = quality.height(run.before, render.axis("+Y"))
    middle = THOR_HORNS.mean(axis=0)
    for joint in ("head", "head_top"):
        assert abs(run.skeleton.joints[joint][0] - middle[0]) < 0.02 * height, joint
    assert run.skeleton.joints["head_top"][1] > run.skeleton.joints["head"][1] + 0.1 * height


@pytest.mark.parametrize("name", [c.name for c in corpus.CHARACTERS if c.template == "biped"])
def test_a_biped_is_fitted_with_its_head_over_its_body(runs: dict[str, quality.Run], name: str):
    """Thor's hammer left out of the fit, his face too made it cheaper (0.34 against 0.49): his
    helmet then floated off the body, and the head went on the hand that holds the hammer, 0.20
    of his height off his pelvis. Such a fit is no better: his face stays in."""
    run = runs[name]
    if run.skeleton is None:
        pytest.skip(f"{name} is refused: {run.error}")
    up = render.axis(next(c.up for c in corpus.CHARACTERS if c.name == name))
    assert quality.head_offset(run.before, run.skeleton, up) <= quality.HEAD_OVER_BODY


@pytest.mark.parametrize("name", ["thor", "valkyrie"])
def test_a_posed_arm_is_still_an_arm(runs: dict[str, quality.Run], name: str):
    """Thor holds his hammer over his shoulder, one hand high; the valkyrie holds her sword
    before her with both hands, off her mirror plane. The hands' distance to each other's mirror
    image cost thor's right fit 0.78 (refused) and sent one of the valkyrie's hands down her
    sword to its tip (0.33 of her height below the other): a hand may now lie half its arm's
    length from that image for free. Both fit as bipeds, their feet the lowest joints, thor's
    hands more than a tenth of his height apart in height, the valkyrie's less."""
    run = runs[name]
    assert run.skeleton is not None, run.error
    assert run.skeleton.template == "biped" and run.report["embedding_cost"] < 0.6
    up = render.axis(next(c.up for c in corpus.CHARACTERS if c.name == name))
    height = {joint: at @ up for joint, at in run.skeleton.joints.items()}
    lowest = sorted(height, key=height.get)[:2]
    assert set(lowest) <= {"l_toe", "r_toe", "l_ankle", "r_ankle"}, lowest
    apart = abs(height["l_hand"] - height["r_hand"]) / quality.height(run.before, up)
    assert apart > 0.1 if name == "thor" else apart < 0.1


FOLDED = ("african_elephant", "war_elephant", "pig")
"""Characters whose SD targets fold (84, 34 and 42 faces: bone maps blended too steeply on a
coarse mesh), which the smoothing cut cannot repair: the region is stiffened toward the
input's shape instead (docs/algorithm.md, section 7)."""


@pytest.mark.parametrize("name", FOLDED)
def test_folded_targets_are_repaired_without_crushing_the_surface(
    runs: dict[str, quality.Run], name: str
):
    run = runs[name]
    assert run.quality is not None, run.error
    assert run.quality.no_folds, f"{run.quality.folds} of {run.quality.faces} faces folded"
    # Stiffened toward smoothness alone, as before, the pig's legs collapsed into spikes and
    # the elephant's shoulders into sheets: 3% and 5% of their faces crushed.
    assert quality.crushed_share(run.before, run.after, run.faces) <= 0.005


@pytest.mark.parametrize("name", ["pig", "boar", "giraffe"])
def test_folds_elsewhere_are_repaired_around_the_head(runs: dict[str, quality.Run], name: str):
    """The head keeps its size, its bone is not scaled: folds in the body or the legs are
    repaired around it. Grown through the head, the repair gave it the body's smaller scale:
    these heads came out at 0.81, 0.81 and 0.80 of their size (bbox diagonal), and their
    share of the figure grew 1.39, 1.76 and 2.73 times (now 1.48, 1.86, 3.49)."""
    run = runs[name]
    assert run.quality is not None, run.error
    assert run.report["repaired_faces"] > 0
    head = quality.head_vertices(run.before, run.skeleton)

    def diagonal(points: np.ndarray) -> float:
        return float(np.linalg.norm(np.ptp(points, axis=0)))

    assert diagonal(run.after[head]) >= 0.88 * diagonal(run.before[head])


@pytest.mark.parametrize("name", ["valkyrie", "taman", "mummy", "shevaar"])
def test_at_the_papers_lowest_head_proportion_the_body_keeps_its_form(name: str):
    """At head_proportion 1.5 (the paper's Fig. 8(b)) the targets fold the small body under
    the head (7, 15, 9 and 10 faces left before); stiffened toward smoothness alone it
    crumpled into a knot, a fifth to a quarter of its faces crushed."""
    (character,) = (c for c in corpus.CHARACTERS if c.name == name)
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(corpus.folder() / character.file))
    before = meshes.current_mesh().vertex_matrix().copy()
    faces = meshes.current_mesh().face_matrix().astype(np.int64)
    load()
    meshes.apply_filter(FILTER, head_proportion=1.5)
    after = meshes.current_mesh().vertex_matrix()
    folds = quality.inverted_faces(before, after, faces)
    assert folds <= quality.FOLD_SHARE * len(faces), f"{folds} of {len(faces)} faces folded"
    assert quality.crushed_share(before, after, faces) <= 0.005
