"""Rigged characters in, animatable SD characters out (sdstylize.rig, issue 11).

The assets are the procedural biped exported as skinned, animated glTF by sdstylize.rigged: its
joints at the exact skeleton, named after each convention, with a walk and a wave. Every output
must pass the Khronos glTF validator; the identity conversion must give the input back; the SD
output posed by linear blend skinning must hold together as the input does; and the mapping
must find the exact skeleton under every naming convention.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pygltflib
import pymeshlab
import pytest
import rigcheck as rc
import sdstylize
from sdstylize import cli, procedural, rig, rigged, rigmap
from sdstylize import gltf as gl
from sdstylize.gltf_validate import errors

BULGE = 0.02  # posed distance to the bones less rest distance, / SD height
CONVENTIONS = ["mixamo", "vrm1", "vrm0", "unity", "rigify", "makehuman"]


@pytest.fixture(scope="module")
def hero() -> procedural.Character:
    return rigged.hero(3000)


@pytest.fixture(scope="module")
def assets(hero: procedural.Character, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("rigged")
    for convention in CONVENTIONS:
        suffix = ".vrm" if convention.startswith("vrm") else ".glb"
        rigged.export(hero, folder / f"{convention}{suffix}", convention)
    rigged.export(hero, folder / "mixamo_noends.glb", "mixamo", ends=False)
    rigged.export(hero, folder / "mixamo.gltf", "mixamo")
    rigged.export(hero, folder / "swapped.glb", "mixamo", swap=("arm", "leg"))
    rigged.export(hero, folder / "swapped_arms.glb", "unity", swap=("arm",))
    rigged.export(hero, folder / "numbered.glb", "numbered")
    return folder


def _path(assets: Path, name: str) -> Path:
    return next(
        assets / f"{name}{s}" for s in (".glb", ".vrm") if (assets / f"{name}{s}").is_file()
    )


@pytest.fixture(scope="module")
def converted(assets: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("rigged-out")
    done = {}
    for name in ("mixamo", "vrm1"):
        source = _path(assets, name)
        done[name] = out / f"{name}_sd{source.suffix}"
        rig.convert(source, done[name])
    return done


# Mapping ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "bone"),
    [
        ("mixamorig:LeftUpLeg", "leftUpperLeg"),
        ("mixamorig1:RightForeArm", "rightLowerArm"),
        ("mixamorig:HeadTop_End", "headTop"),
        ("mixamorig:Spine2", "spine"),
        ("LeftUpperArm", "leftUpperArm"),
        ("rightLowerLeg", "rightLowerLeg"),
        ("J_Bip_L_UpperArm", "leftUpperArm"),
        ("J_Bip_C_Hips", "hips"),
        ("DEF-thigh.L", "leftUpperLeg"),
        ("DEF-forearm.R", "rightLowerArm"),
        ("upperarm01.L", "leftUpperArm"),
        ("lowerleg01.R", "rightLowerLeg"),
        ("Armature|thigh_r", "rightUpperLeg"),
        ("Bip01 L Thigh", "leftUpperLeg"),
        ("HandL", "leftHand"),
        ("l_foot", "leftFoot"),
        ("LEFT_TOE_END", "leftToesEnd"),
        ("upper_arm.L.001", None),  # a twist segment: goes with its parent
        ("mixamorig:LeftHandIndex1", None),
        ("hair_01", None),
    ],
)
def test_joint_names_of_every_convention(name: str, bone: str | None) -> None:
    assert rigmap.bone_of_name(name) == bone


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_every_convention_maps_to_the_exact_skeleton(
    assets: Path, hero: procedural.Character, convention: str
) -> None:
    path, skeleton = rig.skeleton_from_rig(
        _path(assets, convention), assets / f"{convention}.skeleton.json"
    )
    for joint, truth in hero.joints.items():
        error = np.linalg.norm(skeleton.joints[joint] - truth) / hero.height
        assert error < 1e-6, (joint, skeleton.sources[joint])
    assert skeleton.swapped == []
    document = json.loads(path.read_text())
    assert document["format"] == "sdstylize-skeleton" and document["template"] == "biped"


def test_vrm_mappings_come_from_the_extension(assets: Path) -> None:
    for name, version in (("vrm1", "VRM 1.0"), ("vrm0", "VRM 0.x")):
        document = gl.Document.load(_path(assets, name))
        # Rename every node: the VRM mapping alone must still map the rig.
        for i, node in enumerate(document.gltf.nodes):
            node.name = f"n{i}"
        mesh = gl.skinned_mesh(document)
        mapped = rig._rig(document, mesh, None)
        assert mapped.skeleton is not None, mapped.reason
        assert mapped.mapping.convention == version


def test_missing_end_joints_are_found_on_the_mesh(assets: Path, hero: procedural.Character) -> None:
    _, skeleton = rig.skeleton_from_rig(
        _path(assets, "mixamo_noends"), assets / "noends.skeleton.json"
    )
    for joint in ("head_top", "l_hand", "r_hand", "l_toe", "r_toe"):
        assert skeleton.sources[joint].startswith("mesh:")
        # The surface at the tip, within 4% of the height of the joint placed inside it.
        error = np.linalg.norm(skeleton.joints[joint] - hero.joints[joint]) / hero.height
        assert error < 0.04, joint


def test_left_and_right_mixed_up_are_swapped(assets: Path, hero: procedural.Character) -> None:
    for name, limbs in (("swapped", ["leg", "arm"]), ("swapped_arms", ["arm"])):
        _, skeleton = rig.skeleton_from_rig(_path(assets, name), assets / f"{name}.json")
        assert skeleton.swapped == limbs
        for joint in ("l_hip", "l_shoulder", "r_wrist", "r_ankle"):
            assert np.allclose(skeleton.joints[joint], hero.joints[joint], atol=1e-6)


def test_a_mapping_file_maps_any_names(assets: Path, hero: procedural.Character) -> None:
    bones = {b: rigged.joint_name(b, "numbered") for b, _, _, end in rigged._JOINTS if not end}
    mapping = assets / "numbered.map.json"
    mapping.write_text(json.dumps({"format": "sdstylize-rig-map", "version": 1, "bones": bones}))
    _, skeleton = rig.skeleton_from_rig(_path(assets, "numbered"), assets / "n.json", mapping)
    for joint in ("pelvis", "l_knee", "r_elbow", "neck", "head"):
        assert np.allclose(skeleton.joints[joint], hero.joints[joint], atol=1e-6)
    mapping.write_text(
        json.dumps({"format": "sdstylize-rig-map", "version": 1, "bones": {"hips": "nope"}})
    )
    with pytest.raises(rig.RigError, match="names joints the rig does not have: nope"):
        rig.skeleton_from_rig(_path(assets, "numbered"), assets / "n.json", mapping)


def test_an_unmapped_rig_falls_back_to_the_automatic_skeleton(assets: Path, tmp_path) -> None:
    out = tmp_path / "numbered_sd.glb"
    result = rig.convert(_path(assets, "numbered"), out)
    report = result.report
    assert report.skeleton == "automatic" and report.weights == "heat"
    assert "the rig has no joint for head" in report.fallback
    assert set(report.rig_joints.values()) <= set(rigmap.BIPED_BONES)
    assert errors(out) == []
    with pytest.raises(rig.RigError, match="--weights skin needs a rig that maps"):
        rig.convert(_path(assets, "numbered"), weights="skin")


def test_the_report_says_which_rig_joint_became_which(assets: Path) -> None:
    report = rig.convert(_path(assets, "mixamo")).report
    assert report.convention == "Mixamo names" and report.weights == "skin"
    assert report.template_joints["l_knee"] == "mixamorig:LeftLeg"
    assert report.template_joints["pelvis"].startswith("between mixamorig:LeftUpLeg")
    assert report.rig_joints["mixamorig:LeftToeBase"] == "l_foot"
    assert report.rig_joints["mixamorig:Spine"] == "spine_lower"
    assert report.rig_joints["mixamorig:Spine2"] == "spine_upper"


# The written file ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["mixamo", "vrm1"])
def test_outputs_pass_the_validator_and_keep_everything_else(
    assets: Path, converted: dict[str, Path], name: str
) -> None:
    out = converted[name]
    assert errors(out) == []
    before, after = gl.Document.load(_path(assets, name)), gl.Document.load(out)
    a, b = before.gltf, after.gltf
    assert len(a.nodes) == len(b.nodes) and [n.name for n in a.nodes] == [n.name for n in b.nodes]
    assert [n.children for n in a.nodes] == [n.children for n in b.nodes]
    assert [n.rotation for n in a.nodes] == [n.rotation for n in b.nodes]
    assert a.extensions == b.extensions and a.materials == b.materials
    ma, mb = gl.skinned_mesh(before), gl.skinned_mesh(after)
    np.testing.assert_array_equal(ma.faces, mb.faces)
    np.testing.assert_array_equal(ma.influences, mb.influences)  # skin weights kept
    primitive_a, primitive_b = a.meshes[0].primitives[0], b.meshes[0].primitives[0]
    for attribute in ("TEXCOORD_0",):
        np.testing.assert_array_equal(
            before.read(getattr(primitive_a.attributes, attribute)),
            after.read(getattr(primitive_b.attributes, attribute)),
        )
    np.testing.assert_array_equal(  # the morph target
        before.read(primitive_a.targets[0]["POSITION"]),
        after.read(primitive_b.targets[0]["POSITION"]),
    )
    image = a.images[0]
    view_a, view_b = a.bufferViews[image.bufferView], b.bufferViews[b.images[0].bufferView]
    assert (
        before.buffers[view_a.buffer][view_a.byteOffset : view_a.byteOffset + view_a.byteLength]
        == after.buffers[view_b.buffer][view_b.byteOffset : view_b.byteOffset + view_b.byteLength]
    )
    # Normals: unit, and those of the SD surface.
    normals = after.read(primitive_b.attributes.NORMAL)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)
    faces = rc.face_normals(mb.vertices, mb.faces)
    assert (np.einsum("fa,fa->f", faces, normals[mb.faces].mean(axis=1)) > 0.5).mean() > 0.99


def test_gltf_with_a_bin_file(assets: Path, tmp_path: Path) -> None:
    out = tmp_path / "hero_sd.gltf"
    rig.convert(_path(assets, "mixamo").with_suffix(".gltf"), out)
    assert (tmp_path / "hero_sd.bin").is_file()
    assert errors(out) == []


def test_joints_sit_at_the_target_skeleton(assets: Path) -> None:
    result = rig.convert(_path(assets, "mixamo"), None)
    names = [n.name for n in result.document.gltf.nodes]
    mesh = gl.skinned_mesh(result.document)
    bind = {names[n]: mesh.bind[c, :3, 3] for c, n in enumerate(mesh.joints)}
    for joint, rig_joint in (("l_knee", "LeftLeg"), ("r_wrist", "RightHand"), ("head", "Head")):
        np.testing.assert_allclose(bind[f"mixamorig:{rig_joint}"], result.target[joint], atol=1e-6)
    rest, _ = gl.pose(result.document, mesh, None, 0.0)  # the rest pose is the bind pose
    np.testing.assert_allclose(rest, mesh.vertices, atol=1e-6)
    # On the input's floor, not where the root's shorter legs would leave it.
    assert mesh.vertices[:, 1].min() == pytest.approx(result.mesh.vertices[:, 1].min(), abs=1e-6)


def _narrow(character: procedural.Character) -> procedural.Character:
    """A big-headed, narrow biped whose own proportions are inside the filter's ranges."""
    scale = np.array([0.7, 1.0, 0.7])
    return dataclasses.replace(
        character,
        vertices=character.vertices * scale,
        joints={k: v * scale for k, v in character.joints.items()},
    )


def test_identity_round_trip(tmp_path: Path) -> None:
    character = _narrow(
        procedural.humanoid("A", head_scale=2.0, leg_length=0.85, target_vertices=4000)
    )
    source = rigged.export(character, tmp_path / "narrow.glb", "mixamo")
    own = rig.convert(source).report.filter
    out = tmp_path / "identity.glb"
    rig.convert(
        source,
        out,
        head_proportion=own["input_head_proportion"],
        body_to_feet_proportion=own["input_body_to_feet_proportion"],
        body_width_proportion=own["input_body_width_proportion"],
        w_smooth=0.0,
        w_head_sphere=0.0,
        w_limb_capsule=0.0,
    )
    assert errors(out) == []
    before, after = gl.Document.load(source), gl.Document.load(out)
    ma, mb = gl.skinned_mesh(before), gl.skinned_mesh(after)
    height = character.height
    assert np.abs(ma.vertices - mb.vertices).max() <= 1e-6 * height
    assert np.abs(ma.bind - mb.bind).max() <= 1e-6 * height
    for node_a, node_b in zip(before.gltf.nodes, after.gltf.nodes, strict=True):
        if node_a.translation is not None:
            assert (
                np.abs(np.subtract(node_a.translation, node_b.translation)).max() <= 1e-6 * height
            )
    for anim_a, anim_b in zip(before.gltf.animations, after.gltf.animations, strict=True):
        for channel in anim_a.channels:
            a = before.read(anim_a.samplers[channel.sampler].output)
            b = after.read(anim_b.samplers[channel.sampler].output)
            if channel.target.path == "rotation":
                np.testing.assert_array_equal(a, b)
            else:
                assert np.abs(a - b).max() <= 1e-6 * height


# Posing -------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["mixamo", "vrm1"])
def test_posing_by_linear_blend_skinning(
    assets: Path, converted: dict[str, Path], name: str
) -> None:
    # Posed, no face folds beyond the SD rest pose's own folds (none): the walk, and the wave
    # with its arm raised 60 degrees.
    for animation, (rest, _, posed) in check_posing(_path(assets, name), converted[name]).items():
        assert rest == 0 and posed == 0, animation


def check_posing(
    source_path: Path, output_path: Path, bulge: float = BULGE
) -> dict[str, tuple[int, int, int]]:
    """At 20 frames of each animation, checks that no vertex gets farther from its bones than
    in the SD rest pose by more than 2% of the SD height (what blended joints bulge under linear
    blend skinning: the inputs reach 1.3% of theirs) and that a walk's feet are lowest at the
    same frames; returns the folded faces per animation: (SD rest pose, input's most, SD's
    most). The SD rest pose's folds are against the input; a posed character's against its own
    rest pose (each face's rest normal carried by its dominant joint's rotation): the faces
    posing folds. (Against the input's rest normals instead, a face the stylization turned by
    60 to 90 degrees, as the SD armpit's are, counts as folded once the arm rises a little.)"""
    source = gl.Document.load(source_path)
    output = gl.Document.load(output_path)
    ms, mo = gl.skinned_mesh(source), gl.skinned_mesh(output)
    rest_folds = rc.folded_faces(output, mo, mo.vertices, ms.vertices, None, 0.0)
    found = {}
    for animation, spec in enumerate(source.gltf.animations):
        stretch, folds, lowest = {}, {}, {}
        for label, document, mesh in (("in", source, ms), ("sd", output, mo)):
            height = np.ptp(mesh.vertices[:, 1])
            posed_rest, joints = gl.pose(document, mesh, None, 0.0)
            rest = rc.bone_distance(posed_rest, mesh, *rc.bone_segments(document, mesh, joints))
            worst, most = 0.0, 0
            sides = ("Left", "Right") if spec.name == "walk" else ()
            feet = {side: rc.foot_vertices(document, mesh, side) for side in sides}
            heights = {side: [] for side in feet}
            for t in rc.frames(document, animation):
                posed, joints = gl.pose(document, mesh, animation, t)
                d = rc.bone_distance(posed, mesh, *rc.bone_segments(document, mesh, joints))
                worst = max(worst, float(((d - rest) / height).max()))
                folded = rc.folded_faces(document, mesh, posed, mesh.vertices, animation, t)
                most = max(most, folded)
                for side, owned in feet.items():
                    heights[side].append(posed[owned, 1].min() / height)
            stretch[label], folds[label] = worst, most
            lowest[label] = {side: np.asarray(h) for side, h in heights.items()}
        assert stretch["sd"] <= bulge, (spec.name, stretch)
        found[spec.name] = (rest_folds, folds["in"], folds["sd"])
        if spec.name == "walk":
            # Each foot's lowest frame is one where the other's foot is lowest too (within
            # 0.5% of the height: a planted foot stays low over several frames).
            for side in ("Left", "Right"):
                a, b = lowest["in"][side], lowest["sd"][side]
                assert a[np.argmin(b)] <= a.min() + 0.005, side
                assert b[np.argmin(a)] <= b.min() + 0.005, side
    return found


def test_walk_strides_at_the_height_ratio(assets: Path, converted: dict[str, Path]) -> None:
    source, output = (
        gl.Document.load(_path(assets, "mixamo")),
        gl.Document.load(converted["mixamo"]),
    )
    hips = next(i for i, n in enumerate(source.gltf.nodes) if n.name == "mixamorig:Hips")
    walk = source.gltf.animations[0]
    channel = next(c for c in walk.channels if c.target.node == hips)
    a = source.read(walk.samplers[channel.sampler].output)
    b = output.read(output.gltf.animations[0].samplers[channel.sampler].output)
    ratio = rig.convert(_path(assets, "mixamo")).report.height_ratio
    np.testing.assert_allclose(b[-1, 2] - b[0, 2], ratio * (a[-1, 2] - a[0, 2]), rtol=1e-5)


# Weights, the command and MeshLab -----------------------------------------------------------


def test_skin_weights_replace_the_heat_weights(assets: Path) -> None:
    skin = rig.convert(_path(assets, "mixamo"))
    heat = rig.convert(_path(assets, "mixamo"), weights="heat")
    assert skin.report.weights == "skin" and heat.report.weights == "heat"
    assert skin.report.filter["time_weights"] < heat.report.filter["time_weights"]
    assert np.abs(skin.vertices - heat.vertices).max() > 1e-4


def test_command_line(assets: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "hero.vrm"
    assert cli.main([str(_path(assets, "vrm1")), "-o", str(out), "--head-proportion", "2"]) == 0
    line = capsys.readouterr().out
    assert "rigged: " in line and "skin weights" in line
    report = json.loads((tmp_path / "hero.report.json").read_text())
    assert report["rig"]["convention"].startswith("VRM 1.0")
    assert report["pictures"] == [str(tmp_path / "hero.png")]  # the walk's contact sheet
    assert (tmp_path / "hero.png").is_file()
    assert errors(out) == []
    skeleton = tmp_path / "hero.skeleton.json"
    assert cli.main(["skeleton-from-rig", str(_path(assets, "mixamo")), "-o", str(skeleton)]) == 0
    # The file is one the filter takes (as in MeshLab's dialog).
    sdstylize.load()
    meshes = pymeshlab.MeshSet()
    mesh = gl.skinned_mesh(gl.Document.load(_path(assets, "mixamo")))
    meshes.add_mesh(pymeshlab.Mesh(mesh.vertices, mesh.faces))
    values = meshes.apply_filter(sdstylize.FILTER, skeleton_file=str(skeleton))
    assert not values["skeleton_embedded"]


def test_batch_converts_rigged_files(assets: Path, tmp_path: Path) -> None:
    folder = tmp_path / "in"
    folder.mkdir()
    for name in ("mixamo", "vrm1"):
        source = _path(assets, name)
        (folder / source.name).write_bytes(source.read_bytes())
    out = tmp_path / "out"
    assert cli.main(["batch", str(folder), "-o", str(out), "--no-pictures"]) == 0
    assert errors(out / "mixamo.glb") == [] and errors(out / "vrm1.vrm") == []


# The MakeHuman body, seams -----------------------------------------------------------------

ANNY = Path(__file__).resolve().parents[1] / "build" / "samples" / "anny"


def test_the_makehuman_body_with_its_rig(tmp_path: Path) -> None:
    """anny's 12,272-vertex body with MakeHuman's 163-joint rig (weights: sdstylize.rigged's)."""
    source = rigged.makehuman(ANNY / "notoes.obj", ANNY / "rig.default.json", tmp_path / "a.glb")
    out = tmp_path / "anny_sd.glb"
    report = rig.convert(source, out).report
    assert report.convention == "MakeHuman names" and report.weights == "skin"
    assert report.swapped == [] and len(report.rig_joints) == 163  # the face's out of the skin
    assert report.template_joints["l_knee"] == "lowerleg01.L"
    assert report.template_joints["neck"] == "neck01"
    assert report.filter["inverted_faces"] == 0
    assert errors(source) == [] and errors(out) == []
    # Our made-up weights fold the input's crotch in the walk (6 faces): the SD's as much, but
    # for a face or two of its 24,000.
    for name, (rest, folded, sd) in check_posing(source, out).items():
        assert sd <= folded + 0.0002 * len(rc.faces(out)), (name, rest, folded, sd)


def test_seams_move_as_one_surface(hero: procedural.Character, tmp_path: Path) -> None:
    """A UV seam down the middle (two copies of each position there): the filter welds it, the
    copies come out at one position, with one normal (their input normals agree)."""
    source = rigged.export(hero, tmp_path / "seams.glb", "mixamo", seams=True)
    out = tmp_path / "seams_sd.glb"
    report = rig.convert(source, out).report
    before, after = gl.Document.load(source), gl.Document.load(out)
    mb, ma = gl.skinned_mesh(before), gl.skinned_mesh(after)
    copies = len(mb.vertices) - len(hero.vertices)
    assert copies > 20 and report.filter["welded_vertices"] == copies
    _, group = np.unique(mb.vertices, axis=0, return_inverse=True)
    group = group.ravel()
    normals = after.read(after.gltf.meshes[0].primitives[0].attributes.NORMAL)
    for column in (ma.vertices, normals):
        first = np.full((group.max() + 1, 3), np.nan)
        first[group[::-1]] = column[::-1]
        assert np.abs(column - first[group]).max() < 1e-7
    assert errors(out) == []


def test_a_character_facing_minus_z_keeps_its_sides(
    hero: procedural.Character, tmp_path: Path
) -> None:
    """VRM 0.x characters face -Z: their left is -X, and nothing is swapped."""
    turn = np.array([-1.0, 1.0, -1.0])  # half a turn about +Y
    turned = dataclasses.replace(
        hero,
        vertices=hero.vertices * turn,
        faces=hero.faces,
        joints={k: v * turn for k, v in hero.joints.items()},
    )
    source = rigged.export(turned, tmp_path / "turned.vrm", "vrm0")
    _, skeleton = rig.skeleton_from_rig(source, tmp_path / "turned.skeleton.json")
    assert skeleton.swapped == []
    assert skeleton.joints["l_hip"][0] < 0 < skeleton.joints["r_hip"][0]
    out = tmp_path / "turned_sd.vrm"
    rig.convert(source, out)
    assert errors(out) == []


def _renamed(path: Path, renames: dict[str, str]) -> tuple[list[str], rig._Rig]:
    """The rig mapped with some joints renamed, and the nodes' names."""
    document = gl.Document.load(path)
    for node in document.gltf.nodes:
        node.name = renames.get(node.name, node.name)
    names = [node.name for node in document.gltf.nodes]
    return names, rig._rig(document, gl.skinned_mesh(document), None)


def test_missing_joints(assets: Path, hero: procedural.Character) -> None:
    # No neck joint: the neck goes at shoulder height, the unknown joint with its parent.
    names, mapped = _renamed(_path(assets, "mixamo"), {"mixamorig:Neck": "mixamorig:Thing"})
    assert mapped.skeleton.sources["neck"].startswith("at shoulder height")
    error = np.linalg.norm(mapped.skeleton.joints["neck"] - hero.joints["neck"]) / hero.height
    assert error < 0.02
    thing = names.index("mixamorig:Thing")
    assert mapped.skeleton.node_bone[thing] == "neck"  # an unnamed joint above the chest
    # No hand joint: the rig does not map, and the reason names it.
    _, mapped = _renamed(_path(assets, "mixamo"), {"mixamorig:LeftHand": "mixamorig:Paw"})
    assert mapped.skeleton is None and "leftHand" in mapped.reason


KHRONOS = Path(__file__).resolve().parents[1] / "build" / "samples" / "khronos"


def test_a_real_rigged_gltf_from_debian(tmp_path: Path) -> None:
    """Khronos' RiggedFigure (Debian's qt3d5-examples): unnamed joints, so the automatic
    skeleton; a Z-up skeleton turned upright by its root node (the rest pose is the bind pose
    placed in the world); skin weights that do not sum to 1 (the validator's errors on the
    input), made valid; 19 animations kept."""
    source = KHRONOS / "RiggedFigure" / "RiggedFigure.gltf"
    out = tmp_path / "figure_sd.gltf"
    assert errors(source)  # the input's own weights
    report = rig.convert(source, out).report
    assert report.skeleton == "automatic" and "no joint for head" in report.fallback
    assert report.renormalized_weights > 0 and len(report.animations) == 19
    assert errors(out) == []
    before, after = gl.Document.load(source), gl.Document.load(out)
    mb, ma = gl.skinned_mesh(before), gl.skinned_mesh(after)
    # The output's rest pose is its bind pose placed as the input's is.
    rest_in, _ = gl.pose(before, mb, None, 0.0)
    rest_out, _ = gl.pose(after, ma, None, 0.0)
    up = np.array([0.0, 1.0, 0.0])
    assert (rest_out @ up).min() == pytest.approx((rest_in @ up).min(), abs=1e-5)
    for name, (rest, folded, sd) in check_posing(source, out, bulge=0.05).items():
        assert sd <= folded, (name, rest, folded, sd)


def test_a_mapping_file_maps_the_real_figure(tmp_path: Path) -> None:
    """RiggedFigure's unnamed joints are node<index> to a mapping file: with one, its own
    skeleton and skin weights are used."""
    nodes = {
        "hips": 2, "spine": 11, "upperChest": 12, "neck": 19, "head": 20,
        "leftUpperLeg": 7, "leftLowerLeg": 8, "leftFoot": 9, "leftToes": 10,
        "rightUpperLeg": 3, "rightLowerLeg": 4, "rightFoot": 5, "rightToes": 6,
        "leftUpperArm": 16, "leftLowerArm": 17, "leftHand": 18,
        "rightUpperArm": 13, "rightLowerArm": 14, "rightHand": 15,
    }  # fmt: skip
    mapping = tmp_path / "figure.map.json"
    bones = {bone: f"node{n}" for bone, n in nodes.items()}
    mapping.write_text(json.dumps({"format": "sdstylize-rig-map", "version": 1, "bones": bones}))
    source = KHRONOS / "RiggedFigure" / "RiggedFigure.gltf"
    out = tmp_path / "figure_sd.glb"
    report = rig.convert(source, out, mapping_file=mapping).report
    assert report.skeleton == "rig" and report.weights == "skin"
    assert report.convention == "mapping file" and report.swapped == []
    assert report.template_joints["l_knee"] == "node8"
    assert errors(out) == []
    for name, (rest, folded, sd) in check_posing(source, out, bulge=0.05).items():
        assert sd <= folded, (name, rest, folded, sd)


def test_every_primitive_of_the_skinned_mesh(hero: procedural.Character, tmp_path: Path) -> None:
    """Two primitives on one vertex accessor (one per material, as exporters write them): the
    accessor is the filter's mesh once, both index lists are its faces, and both stay as
    they were."""
    source = rigged.export(hero, tmp_path / "two.glb", "mixamo", primitives=2)
    out = tmp_path / "two_sd.glb"
    result = rig.convert(source, out)
    assert len(result.mesh.vertices) == len(hero.vertices)
    assert len(result.mesh.faces) == len(hero.faces)
    before, after = gl.Document.load(source), gl.Document.load(out)
    for a, b in zip(before.gltf.meshes[0].primitives, after.gltf.meshes[0].primitives, strict=True):
        np.testing.assert_array_equal(before.read_int(a.indices), after.read_int(b.indices))
    assert errors(out) == []


def test_shared_translation_samplers_get_their_own(assets: Path, tmp_path: Path) -> None:
    """Two joints' translation channels on one sampler (valid glTF): each comes out scaled as
    its own bone, the other channels' data untouched."""
    document = gl.Document.load(_path(assets, "mixamo"))
    names = [n.name for n in document.gltf.nodes]
    hips, thigh = names.index("mixamorig:Hips"), names.index("mixamorig:LeftUpLeg")
    walk = document.gltf.animations[0]
    shared = next(c for c in walk.channels if c.target.node == hips).sampler
    walk.channels.append(
        pygltflib.AnimationChannel(
            sampler=shared, target=pygltflib.AnimationChannelTarget(node=thigh, path="translation")
        )
    )
    source = document.save(tmp_path / "shared.glb")
    out = tmp_path / "shared_sd.glb"
    result = rig.convert(source, out)
    assert errors(out) == []
    before, after = gl.Document.load(source), gl.Document.load(out)
    keys = before.read(before.gltf.animations[0].samplers[shared].output)
    for node, scale in ((hips, result.report.height_ratio), (thigh, None)):
        old = np.asarray(before.gltf.nodes[node].translation)
        new = np.asarray(after.gltf.nodes[node].translation)
        if scale is None:
            scale = np.linalg.norm(new) / np.linalg.norm(old)
        channel = next(
            c
            for c in after.gltf.animations[0].channels
            if c.target.node == node and c.target.path == "translation"
        )
        got = after.read(after.gltf.animations[0].samplers[channel.sampler].output)
        np.testing.assert_allclose(got, new + scale * (keys - old), atol=1e-6)


def test_the_static_api_points_to_the_rig_path(assets: Path, tmp_path: Path) -> None:
    with pytest.raises(
        sdstylize.MeshIOError, match=r"is a rigged character: sdstylize.rig.convert"
    ):
        sdstylize.stylize(_path(assets, "vrm1"), tmp_path / "hero.ply")
