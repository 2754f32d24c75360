"""Which joint of a rig is which joint of the filter's biped template.

A rig's joints are recognised as humanoid bones, in VRM's vocabulary (hips, spine, chest,
upperChest, neck, head, leftShoulder, leftUpperArm, leftLowerArm, leftHand, leftUpperLeg,
leftLowerLeg, leftFoot, leftToes, and the ends headTop, leftHandTip, leftToesEnd), from:

- the VRM extension's humanoid mapping (VRM 0.x ``VRM``, VRM 1.0 ``VRMC_vrm``);
- a mapping file the user gives (`read_mapping_file`): ``{"format": "sdstylize-rig-map",
  "version": 1, "bones": {"hips": "Bip01 Pelvis", "leftUpperArm": "Bip01 L UpperArm", ...}}``;
- the joints' names: Mixamo (``mixamorig:LeftUpLeg``, ``HeadTop_End``), Unity and VRM humanoid
  names, Blender and Rigify (``DEF-thigh.L``, ``spine.006``), MakeHuman (``upperleg01.L``),
  VRoid (``J_Bip_L_UpperArm``), with any namespace or prefix, in any case, with the side as
  Left/Right, L/R, .L/_L/-L or a trailing L/R.

The template's joints then come from them (`TemplateSkeleton`): pelvis between the hip joints,
spine at the spine joint nearest the middle of pelvis and neck, the crown and the tips of hands
and feet from the rig's end joints or, when it has none, from the mesh: along the bone, as far
as the vertices that the bone's skin weights own reach. Every rig joint goes to one template
bone (its skin weights count for that bone): the mapped ones by what they are, the others
(twists, fingers, hair, props) with their nearest mapped ancestor. Left and right are the
character's own: a rig whose Left limbs lie on the character's right (facing from its feet) is
swapped, and the report says so.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .skeleton import BIPED_BONES

SIDED = ("Shoulder", "UpperArm", "LowerArm", "Hand", "HandTip")
SIDED += ("UpperLeg", "LowerLeg", "Foot", "Toes", "ToesEnd")
CENTRAL = ("hips", "neck", "head", "headTop")
CHAIN = ("spine", "chest", "upperChest")
# The bones a rig must have to map (the ends and the chain are found otherwise).
REQUIRED = ("head",) + tuple(
    f"{side}{part}"
    for side in ("left", "right")
    for part in ("UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot")
)

_NAMES_SIDED = {
    "Shoulder": {"shoulder", "clavicle", "collar", "collarbone"},
    "UpperArm": {"arm", "upperarm", "upperarm01", "uparm"},
    "LowerArm": {"forearm", "lowerarm", "lowerarm01", "elbow"},
    "Hand": {"hand", "wrist"},
    "HandTip": {"handend", "handtip", "handmiddle4"},
    "UpperLeg": {"upleg", "upperleg", "upperleg01", "thigh"},
    "LowerLeg": {"leg", "lowerleg", "lowerleg01", "shin", "calf", "knee"},
    "Foot": {"foot", "ankle"},
    "Toes": {"toebase", "toes", "toe", "toe11"},
    "ToesEnd": {"toeend", "toesend", "toebaseend", "toetip"},
}
_NAMES_CENTRAL = {
    "hips": {"hips", "hip", "pelvis"},
    "neck": {"neck", "neck01", "neck1"},
    "head": {"head"},
    "headTop": {"headtop", "headtopend", "headend", "headtip"},
}
_CHAIN_NAME = re.compile(r"^(spine|chest|upperchest|torso|abdomen|waist|ribcage)\d*$")

_NAMESPACE = re.compile(r"^.*[:|]")
_PREFIX = re.compile(r"^(def|org|j_bip|j_sec|bip0*1|bip)(?=[-_. ]|$)[-_. ]*", re.IGNORECASE)
_SIDE_TOKEN = re.compile(r"(?:^|(?<=[-_. ]))(l|r|left|right|c)(?=[-_. ]|$)", re.IGNORECASE)
_SIDE_PREFIX = re.compile(r"^(left|right)", re.IGNORECASE)
_SIDE_SUFFIX = re.compile(r"(?<=[a-z])(L|R)$")


class RigMapError(ValueError):
    """The rig does not map onto the biped template; the message says why."""


def parse_name(name: str) -> tuple[str, str | None]:
    """A joint name as (key, side): key lowercase alphanumerics without namespace, prefix and
    side; side "left", "right" or None."""
    rest = _PREFIX.sub("", _NAMESPACE.sub("", name.strip()))
    side = None
    for pattern in (_SIDE_TOKEN, _SIDE_PREFIX, _SIDE_SUFFIX):
        match = pattern.search(rest)
        if match:
            token = match.group(1).lower()
            if token == "c":
                rest = rest[: match.start()] + rest[match.end() :]
                continue
            side = "left" if token.startswith("l") else "right"
            rest = rest[: match.start()] + rest[match.end() :]
            break
    return re.sub(r"[^a-z0-9]", "", rest.lower()), side


def bone_of_name(name: str) -> str | None:
    """The humanoid bone a joint name says (VRM vocabulary, the chain as "spine"), or None."""
    key, side = parse_name(name)
    if side is not None:
        for part, names in _NAMES_SIDED.items():
            if key in names:
                return side + part
    else:
        for bone, names in _NAMES_CENTRAL.items():
            if key in names:
                return bone
        if _CHAIN_NAME.match(key):
            return "spine"
    if key.endswith("end"):
        # An exporter's leaf after a joint (DEF-hand_end.L, head_end): that joint's tip.
        base = bone_of_name(name[: name.lower().rfind("end")].rstrip("_.- ") + _side_suffix(side))
        for bone, tip in (("head", "headTop"), ("Hand", "HandTip"), ("Toes", "ToesEnd")):
            if base is not None and base.endswith(bone):
                return base[: -len(bone)] + tip
    return None


def _side_suffix(side: str | None) -> str:
    return {"left": ".L", "right": ".R", None: ""}[side]


def _vrm_bone(name: str) -> str | None:
    """A VRM humanoid bone name in this module's vocabulary (fingers, eyes, jaw: None)."""
    if name in CENTRAL or name in CHAIN:
        return "spine" if name in CHAIN else name
    for side in ("left", "right"):
        if name.startswith(side) and name[len(side) :] in SIDED:
            return name
    return None


@dataclass
class RigMap:
    """Humanoid bone -> node index (the chain: several nodes), and how it was found."""

    bones: dict[str, int]
    chain: list[int]
    convention: str
    notes: list[str] = field(default_factory=list)


def vrm_humanoid(extensions: dict | None) -> tuple[dict[str, int], str] | None:
    """The VRM extension's humanoid mapping (VRM vocabulary -> node), with its version."""
    extensions = extensions or {}
    if "VRMC_vrm" in extensions:
        bones = extensions["VRMC_vrm"].get("humanoid", {}).get("humanBones", {})
        return {name: int(entry["node"]) for name, entry in bones.items()}, "VRM 1.0"
    if "VRM" in extensions:
        bones = extensions["VRM"].get("humanoid", {}).get("humanBones", [])
        return {entry["bone"]: int(entry["node"]) for entry in bones if "node" in entry}, "VRM 0.x"
    return None


def read_mapping_file(path: str | os.PathLike[str]) -> dict[str, str]:
    """A user's mapping file: VRM humanoid bone name -> the rig's joint name."""
    path = Path(path)
    try:
        document = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise RigMapError(f"cannot read the mapping file {path}: {error}") from error
    if not isinstance(document, dict) or document.get("format") != "sdstylize-rig-map":
        raise RigMapError(
            f'{path} is not a rig mapping file: it must be {{"format": "sdstylize-rig-map", '
            '"version": 1, "bones": {"hips": "<joint name>", "leftUpperArm": ...}}'
        )
    bones = document.get("bones")
    if not isinstance(bones, dict) or not all(isinstance(v, str) for v in bones.values()):
        raise RigMapError(f'{path}: "bones" must map humanoid bone names to joint names')
    unknown = sorted(b for b in bones if _vrm_bone(b) is None and b not in CHAIN)
    if unknown:
        raise RigMapError(
            f"{path}: unknown humanoid bone(s) {', '.join(unknown)}; the bones are hips, spine, "
            "chest, upperChest, neck, head, headTop and per side (left..., right...) Shoulder, "
            "UpperArm, LowerArm, Hand, HandTip, UpperLeg, LowerLeg, Foot, Toes, ToesEnd"
        )
    return bones


def map_rig(
    names: list[str],
    parent: list[int],
    candidates: list[int],
    extensions: dict | None = None,
    mapping: dict[str, str] | None = None,
) -> RigMap:
    """Recognise the humanoid bones among the nodes `candidates` (joints and their ends).

    `names` and `parent` are per node. The VRM mapping comes first, then the user's mapping,
    then the names; raises RigMapError naming the bones that stay missing.
    """
    depth = [0] * len(names)
    for i in range(len(names)):
        j = parent[i]
        while j >= 0:
            depth[i] += 1
            j = parent[j]
    bones: dict[str, int] = {}
    chain: set[int] = set()
    conventions = []

    def take(bone: str, node: int, fixed: bool) -> None:
        """Given mappings win; among names, the joint nearest the root (Neck before Neck1)."""
        if bone == "spine":
            chain.add(node)
        elif fixed or bone not in bones or (bone not in given and depth[node] < depth[bones[bone]]):
            bones[bone] = node

    given: set[str] = set()
    vrm = vrm_humanoid(extensions)
    if vrm is not None:
        for name, node in vrm[0].items():
            if (bone := _vrm_bone(name)) is not None:
                take(bone, node, fixed=True)
                given.add(bone)
        conventions.append(vrm[1])
    if mapping:
        by_name = {names[i]: i for i in candidates}
        missing = sorted(j for j in mapping.values() if j not in by_name)
        if missing:
            raise RigMapError(
                f"the mapping file names joints the rig does not have: {', '.join(missing)}"
            )
        for name, joint in mapping.items():
            bone = "spine" if name in CHAIN else _vrm_bone(name)
            take(bone, by_name[joint], fixed=True)
            given.add(bone)
        conventions.append("mapping file")
    keys = {i: parse_name(names[i]) for i in candidates}
    rigify = any(key == "spine006" and side is None for key, side in keys.values())
    by_names = 0
    for i in candidates:
        key, side = keys[i]
        if rigify and side is None and key.startswith(("spine004", "spine005", "spine006")):
            # spine.005 is the upper neck; spine.006_end the crown
            bone = {"spine004": "neck", "spine006": "head", "spine006end": "headTop"}.get(key)
        else:
            bone = bone_of_name(names[i])
        if bone is None or bone in given or (bone == "spine" and "spine" in given):
            continue
        take(bone, i, fixed=False)
        by_names += 1
    if by_names:
        conventions.append(_naming(names, candidates, rigify))
    # The hips: the joint the legs hang from (Rigify's "spine", MakeHuman's "root").
    if "leftUpperLeg" in bones and "rightUpperLeg" in bones:
        common = _common_ancestor(parent, bones["leftUpperLeg"], bones["rightUpperLeg"])
        if "hips" not in bones and common >= 0:
            bones["hips"] = common
    chain.discard(bones.get("hips", -1))
    missing = [b for b in REQUIRED if b not in bones]
    if missing:
        raise RigMapError(
            "the rig has no joint for "
            + ", ".join(missing)
            + " (recognised: "
            + (", ".join(sorted(bones)) or "nothing")
            + "): name its joints as Mixamo, Unity/VRM, Rigify or MakeHuman do, or give a "
            "mapping file (--rig-map)"
        )
    return RigMap(bones, sorted(chain, key=lambda n: depth[n]), " + ".join(conventions))


def _naming(names: list[str], candidates: list[int], rigify: bool) -> str:
    text = " ".join(names[i] for i in candidates)
    if "mixamorig" in text.lower() or "HeadTop_End" in text:
        return "Mixamo names"
    if rigify or "DEF-" in text:
        return "Rigify names"
    if "J_Bip_" in text:
        return "VRoid names"
    if re.search(r"upperleg01|lowerarm01", text, re.IGNORECASE):
        return "MakeHuman names"
    return "humanoid names"


def _common_ancestor(parent: list[int], a: int, b: int) -> int:
    seen = set()
    while a >= 0:
        seen.add(a)
        a = parent[a]
    b = parent[b]
    while b >= 0 and b not in seen:
        b = parent[b]
    return b


# --------------------------------------------------------------------------------------------
# The template skeleton
# --------------------------------------------------------------------------------------------

# Template bone of each humanoid bone; joints inherit their nearest mapped ancestor's.
_BONE_OF = {
    "hips": "spine_lower",
    "neck": "neck",
    "head": "head",
    "headTop": "head",
    "Shoulder": "clavicle",
    "UpperArm": "upper_arm",
    "LowerArm": "forearm",
    "Hand": "hand",
    "HandTip": "hand",
    "UpperLeg": "thigh",
    "LowerLeg": "shin",
    "Foot": "foot",
    "Toes": "foot",
    "ToesEnd": "foot",
}


def _template_bone(bone: str, swap: dict[str, bool]) -> str:
    for side, letter in (("left", "l"), ("right", "r")):
        if bone.startswith(side):
            part = bone[len(side) :]
            limb = "arm" if part in SIDED[:5] else "leg"
            if swap[limb]:
                letter = "r" if letter == "l" else "l"
            return f"{letter}_{_BONE_OF[part]}"
    return _BONE_OF[bone]


@dataclass
class TemplateSkeleton:
    """The biped skeleton of a mapped rig, and which rig joint went where."""

    joints: dict[str, np.ndarray]
    sources: dict[str, str]  # template joint -> where it came from
    node_bone: dict[int, str]  # rig node -> template bone
    swapped: list[str]

    def skeleton_json(self) -> dict:
        return {
            "format": "sdstylize-skeleton",
            "version": 1,
            "template": "biped",
            "joints": {name: [float(c) for c in at] for name, at in self.joints.items()},
        }


def template_skeleton(
    rig: RigMap,
    names: list[str],
    parent: list[int],
    nodes: list[int],
    position: dict[int, np.ndarray],
    vertices: np.ndarray,
    influences: np.ndarray,
    influence_nodes: list[int],
) -> TemplateSkeleton:
    """The template's joints and each of `nodes`' template bone.

    `position` is every node's rest position; `influences` the skin weights (columns:
    `influence_nodes`), from which the vertices a template bone owns are found.
    """
    b = rig.bones
    at = {bone: np.asarray(position[node], float) for bone, node in b.items()}
    joints: dict[str, np.ndarray] = {}
    sources: dict[str, str] = {}

    def put(joint: str, where: np.ndarray, source: str) -> None:
        joints[joint] = np.asarray(where, float)
        sources[joint] = source

    # Sides first: the character's own left is up x forward (the feet point forward).
    up_guess = at["head"] - 0.5 * (at["leftUpperLeg"] + at["rightUpperLeg"])
    up = up_guess / np.linalg.norm(up_guess)
    feet = [
        at[f"{s}Toes"] - at[f"{s}Foot"] if f"{s}Toes" in at else None for s in ("left", "right")
    ]
    forward = sum(f for f in feet if f is not None) if any(f is not None for f in feet) else None
    swap = {"arm": False, "leg": False}
    if forward is None:
        # No toe joints: the feet's vertices lie forward of the ankles.
        forward = np.zeros(3)
        for side in ("left", "right"):
            owned = _owned(influences, influence_nodes, [b[f"{side}Foot"]])
            if len(owned):
                forward += vertices[owned].mean(axis=0) - at[f"{side}Foot"]
    forward = forward - forward.dot(up) * up
    swapped = []
    if np.linalg.norm(forward) > 0:
        left = np.cross(up, forward / np.linalg.norm(forward))
        for limb, part in (("leg", "UpperLeg"), ("arm", "UpperArm")):
            if (at[f"left{part}"] - at[f"right{part}"]).dot(left) < 0:
                swap[limb] = True
                swapped.append(limb)

    def side_joint(letter: str, limb: str) -> str:
        """The rig side ("left"/"right") that is the character's side `letter`."""
        own = "left" if letter == "l" else "right"
        if swap[limb]:
            own = "right" if own == "left" else "left"
        return own

    def label(bone: str) -> str:
        return names[b[bone]]

    for letter in "lr":
        leg, arm = side_joint(letter, "leg"), side_joint(letter, "arm")
        for joint, bone in (("hip", "UpperLeg"), ("knee", "LowerLeg"), ("ankle", "Foot")):
            put(f"{letter}_{joint}", at[leg + bone], label(leg + bone))
        for joint, bone in (("shoulder", "UpperArm"), ("elbow", "LowerArm"), ("wrist", "Hand")):
            put(f"{letter}_{joint}", at[arm + bone], label(arm + bone))
    put(
        "pelvis",
        0.5 * (joints["l_hip"] + joints["r_hip"]),
        f"between {label('leftUpperLeg')} and {label('rightUpperLeg')}",
    )
    put("head", at["head"], label("head"))
    if "neck" in b:
        put("neck", at["neck"], label("neck"))
    else:
        # At shoulder height on the line from the pelvis to the head.
        axis = joints["head"] - joints["pelvis"]
        level = 0.5 * (joints["l_shoulder"] + joints["r_shoulder"]) - joints["pelvis"]
        t = np.clip(level.dot(axis) / axis.dot(axis), 0.0, 1.0)
        put("neck", joints["pelvis"] + t * axis, "at shoulder height (the rig has no neck)")
    middle = 0.5 * (joints["pelvis"] + joints["neck"])
    torso = joints["neck"] - joints["pelvis"]
    inside = [
        n
        for n in rig.chain
        if 0.1 < (position[n] - joints["pelvis"]).dot(torso) / torso.dot(torso) < 0.9
    ]
    if inside:
        nearest = min(inside, key=lambda n: np.linalg.norm(position[n] - middle))
        put("spine", position[nearest], names[nearest])
    else:
        put("spine", middle, "halfway between pelvis and neck (no spine joint in between)")

    # Every node's template bone: the mapped ones by what they are, the rest by ancestry.
    by_node = {node: bone for bone, node in b.items()}
    spine_t = (joints["spine"] - joints["pelvis"]).dot(torso) / torso.dot(torso)
    node_bone: dict[int, str] = {}
    order = sorted(nodes, key=lambda n: node_depth(parent, n))
    for node in order:
        if node in by_node:
            bone = _template_bone(by_node[node], swap)
        elif node in rig.chain:
            t = (position[node] - joints["pelvis"]).dot(torso) / torso.dot(torso)
            bone = "spine_lower" if t < spine_t - 1e-9 else "spine_upper"
        else:
            ancestor = parent[node]
            while ancestor >= 0 and ancestor not in node_bone:
                ancestor = parent[ancestor]
            bone = node_bone[ancestor] if ancestor >= 0 else "spine_lower"
            t = (position[node] - joints["pelvis"]).dot(torso) / torso.dot(torso)
            if bone == "spine_upper" and node not in rig.chain and t >= 1.0:
                bone = "neck"  # an unnamed joint above the chest, below the head: the neck's
        node_bone[node] = bone

    # The ends: the rig's end joints, or the mesh along the bone.
    def owned_by(bone: str) -> np.ndarray:
        members = [n for n in influence_nodes if node_bone.get(n) == bone]
        return _owned(influences, influence_nodes, members)

    # (template joint, the rig's end joint, the bone's start, the template bone)
    ends = [("head_top", "headTop", "head", "head")]
    for letter in "lr":
        arm, leg = side_joint(letter, "arm"), side_joint(letter, "leg")
        ends.append((f"{letter}_hand", arm + "HandTip", f"{letter}_wrist", f"{letter}_hand"))
        ends.append((f"{letter}_toe", leg + "ToesEnd", f"{letter}_ankle", f"{letter}_foot"))
    for joint, end, start, template_bone in ends:
        if end in b:
            put(joint, at[end], label(end))
            continue
        owned = owned_by(template_bone)
        if len(owned) == 0:
            raise RigMapError(
                f"no vertex weighs mostly on the rig's {template_bone} joints, so its end "
                f"({joint}) cannot be found on the mesh: add an end joint or a mapping file"
            )
        if joint == "head_top":
            d = joints["head"] - joints["neck"]
        elif joint.endswith("_hand"):
            d = joints[start] - joints[f"{joint[0]}_elbow"]
        else:  # the toe tip lies forward along the ground
            toes = f"{side_joint(joint[0], 'leg')}Toes"
            d = (at[toes] if toes in at else vertices[owned].mean(axis=0)) - joints[start]
            d = d - d.dot(up) * up
        d = d / np.linalg.norm(d)
        reach = float((vertices[owned] - joints[start]).dot(d).max())
        put(
            joint,
            joints[start] + reach * d,
            f"mesh: the farthest of {len(owned)} vertices of {template_bone} along the bone",
        )
    missing_joints = [j for j in _template_joints() if j not in joints]
    assert not missing_joints, missing_joints
    return TemplateSkeleton(joints, sources, node_bone, swapped)


def _owned(influences: np.ndarray, nodes: list[int], members: list[int]) -> np.ndarray:
    """Vertices whose largest skin weight, summed per member set, is the members'."""
    if not members:
        return np.zeros(0, dtype=np.int64)
    columns = [nodes.index(m) for m in members if m in nodes]
    mine = influences[:, columns].sum(axis=1)
    return np.flatnonzero(mine > 0.5 * influences.sum(axis=1))


def node_depth(parent: list[int], node: int) -> int:
    """How many ancestors a node has, `parent` giving each node's parent (-1 at a root)."""
    d = 0
    while parent[node] >= 0:
        node = parent[node]
        d += 1
    return d


def _template_joints() -> list[str]:
    joints = []
    for a, b in BIPED_BONES.values():
        for j in (a, b):
            if j not in joints:
                joints.append(j)
    return joints


def bone_weights(
    influences: np.ndarray, influence_nodes: list[int], node_bone: dict[int, str], bones: list[str]
) -> np.ndarray:
    """The skin weights summed per template bone: n x len(bones)."""
    out = np.zeros((len(influences), len(bones)))
    column = {bone: c for c, bone in enumerate(bones)}
    for c, node in enumerate(influence_nodes):
        out[:, column[node_bone[node]]] += influences[:, c]
    return out
