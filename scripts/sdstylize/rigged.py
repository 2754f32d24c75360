"""Rigged, animated glTF versions of the procedural characters: the rig path's test assets.

`export` writes a procedural biped (sdstylize.procedural) as a skinned glTF whose joints sit at
its exact skeleton, named after a convention (Mixamo, VRM humanoid, Rigify, MakeHuman), with a
walk and a wave, normals, texture coordinates, a small texture and a morph target (so that a
conversion can be seen to keep them). Skin weights blend the two or three nearest bones
smoothly (exp(-(d - d_min) / 1.5% of the height)). End joints (the crown, hand and toe tips)
are child nodes outside the skin, as exporters write them; `ends=False` leaves them out.

    python -m sdstylize.rigged OUTDIR   # hero_mixamo.glb, hero_vrm.vrm, ...
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path
from typing import Literal

import numpy as np
import pygltflib
from PIL import Image

from . import geometry, procedural

Convention = Literal["mixamo", "vrm0", "vrm1", "rigify", "makehuman", "unity", "numbered"]

# (humanoid bone, parent bone, template joint or a blend of two, end joint?)
_JOINTS = [
    ("hips", None, ("pelvis",), False),
    ("spine", "hips", ("pelvis", "spine", 0.5), False),
    ("chest", "spine", ("spine",), False),
    ("upperChest", "chest", ("spine", "neck", 0.5), False),
    ("neck", "upperChest", ("neck",), False),
    ("head", "neck", ("head",), False),
    ("headTop", "head", ("head_top",), True),
]
for _s, _l in (("left", "l"), ("right", "r")):
    _JOINTS += [
        (f"{_s}Shoulder", "upperChest", ("neck", f"{_l}_shoulder", 0.3), False),
        (f"{_s}UpperArm", f"{_s}Shoulder", (f"{_l}_shoulder",), False),
        (f"{_s}LowerArm", f"{_s}UpperArm", (f"{_l}_elbow",), False),
        (f"{_s}Hand", f"{_s}LowerArm", (f"{_l}_wrist",), False),
        (f"{_s}HandTip", f"{_s}Hand", (f"{_l}_hand",), True),
        (f"{_s}UpperLeg", "hips", (f"{_l}_hip",), False),
        (f"{_s}LowerLeg", f"{_s}UpperLeg", (f"{_l}_knee",), False),
        (f"{_s}Foot", f"{_s}LowerLeg", (f"{_l}_ankle",), False),
        (f"{_s}Toes", f"{_s}Foot", (f"{_l}_ankle", f"{_l}_toe", 0.6), False),
        (f"{_s}ToesEnd", f"{_s}Toes", (f"{_l}_toe",), True),
    ]

_MIXAMO = {
    "hips": "Hips", "spine": "Spine", "chest": "Spine1", "upperChest": "Spine2", "neck": "Neck",
    "head": "Head", "headTop": "HeadTop_End", "Shoulder": "Shoulder", "UpperArm": "Arm",
    "LowerArm": "ForeArm", "Hand": "Hand", "HandTip": "HandMiddle4", "UpperLeg": "UpLeg",
    "LowerLeg": "Leg", "Foot": "Foot", "Toes": "ToeBase", "ToesEnd": "Toe_End",
}  # fmt: skip
_RIGIFY = {
    "hips": "spine", "spine": "spine.001", "chest": "spine.002", "upperChest": "spine.003",
    "neck": "spine.004", "head": "spine.006", "headTop": "spine.006_end",
    "Shoulder": "shoulder", "UpperArm": "upper_arm", "LowerArm": "forearm", "Hand": "hand",
    "HandTip": "hand_end", "UpperLeg": "thigh", "LowerLeg": "shin", "Foot": "foot",
    "Toes": "toe", "ToesEnd": "toe_end",
}  # fmt: skip
_MAKEHUMAN = {
    "hips": "root", "spine": "spine05", "chest": "spine03", "upperChest": "spine01",
    "neck": "neck01", "head": "head", "headTop": "head_end", "Shoulder": "clavicle",
    "UpperArm": "upperarm01", "LowerArm": "lowerarm01", "Hand": "wrist", "HandTip": "wrist_end",
    "UpperLeg": "upperleg01", "LowerLeg": "lowerleg01", "Foot": "foot", "Toes": "toe1-1",
    "ToesEnd": "toe1-1_end",
}  # fmt: skip


def joint_name(bone: str, convention: Convention, swap: tuple[str, ...] = ()) -> str:
    """The joint's name in a convention (VRM files use the VRM names for their nodes);
    the limbs in `swap` ("arm", "leg") get the other side's names (a mixed-up rig)."""
    if convention == "numbered":
        return f"joint_{[b for b, _, _, _ in _JOINTS].index(bone):02d}"
    side = next((s for s in ("left", "right") if bone.startswith(s)), None)
    part = bone[len(side) :] if side else bone
    if side and any(part in _LIMB_PARTS[limb] for limb in swap):
        side = "right" if side == "left" else "left"
    if convention == "mixamo":
        return "mixamorig:" + (side.capitalize() if side else "") + _MIXAMO[part]
    if convention == "rigify":
        name = "DEF-" + _RIGIFY[part]
        return name + (f".{side[0].upper()}" if side else "")
    if convention == "makehuman":
        name = _MAKEHUMAN[part]
        return name + (f".{side[0].upper()}" if side else "")
    if convention == "unity":
        return (side.capitalize() if side else "") + part[0].upper() + part[1:]
    return bone  # VRM


_LIMB_PARTS = {
    "arm": ("Shoulder", "UpperArm", "LowerArm", "Hand", "HandTip"),
    "leg": ("UpperLeg", "LowerLeg", "Foot", "Toes", "ToesEnd"),
}


def _place(joints: dict[str, np.ndarray], spec: tuple) -> np.ndarray:
    if len(spec) == 1:
        return joints[spec[0]]
    a, b, t = spec
    return (1 - t) * joints[a] + t * joints[b]


def _skin_weights(vertices, positions, skinned, children, height) -> np.ndarray:
    """Per vertex, exp(-(d - d_min) / sigma) over each skinned joint's bone, top 4 kept."""
    distance = np.full((len(vertices), len(skinned)), np.inf)
    for c, j in enumerate(skinned):
        for child in children[j][:1]:
            distance[:, c] = geometry.segment_distances(vertices, positions[j], positions[child])
    sigma = 0.015 * height
    w = np.exp(-(distance - distance.min(axis=1, keepdims=True)) / sigma)
    keep = np.argsort(-w, axis=1)[:, :4]
    out = np.zeros_like(w)
    rows = np.arange(len(w))[:, None]
    out[rows, keep] = w[rows, keep]
    out[out < 1e-3] = 0
    return out / out.sum(axis=1, keepdims=True)


def _quaternion(axis, degrees) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    half = np.radians(np.asarray(degrees, float))[..., None] / 2
    return np.concatenate([np.sin(half) * axis, np.cos(half)], axis=-1)


def _animations(bones: list[str], height: float) -> dict[str, dict]:
    """name -> {"times", "rotation": {bone: quats}, "translation": {bone: offsets}}."""
    walk_t = np.linspace(0.0, 1.0, 25)
    phase = 2 * np.pi * walk_t
    swing = 28 * np.sin(phase)
    walk = {
        "times": walk_t,
        "rotation": {
            "leftUpperLeg": _quaternion((1, 0, 0), -swing),
            "rightUpperLeg": _quaternion((1, 0, 0), swing),
            "leftLowerLeg": _quaternion((1, 0, 0), 35 * np.maximum(0, -np.sin(phase - 0.6))),
            "rightLowerLeg": _quaternion((1, 0, 0), 35 * np.maximum(0, np.sin(phase - 0.6))),
            "leftUpperArm": _quaternion((1, 0, 0), 18 * np.sin(phase)),
            "rightUpperArm": _quaternion((1, 0, 0), -18 * np.sin(phase)),
        },
        # Forward at 0.7 heights a second, bobbing twice a stride.
        "translation": {
            "hips": np.c_[
                np.zeros_like(walk_t),
                0.012 * height * np.cos(2 * phase),
                0.7 * height * walk_t,
            ]
        },
    }
    wave_t = np.linspace(0.0, 2.0, 41)
    wave = {
        "times": wave_t,
        "rotation": {
            "rightUpperArm": _quaternion((0, 0, 1), np.full_like(wave_t, -60.0)),
            "rightLowerArm": _quaternion((0, 0, 1), -25 - 25 * np.sin(2 * np.pi * wave_t)),
            "head": _quaternion((0, 1, 0), 10 * np.sin(np.pi * wave_t)),
        },
        "translation": {},
    }
    return {"walk": walk, "wave": wave}


class _Blob:
    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[pygltflib.BufferView] = []
        self.accessors: list[pygltflib.Accessor] = []

    def view(self, raw: bytes, target: int | None = None) -> int:
        self.data.extend(b"\0" * (-len(self.data) % 4))
        self.views.append(
            pygltflib.BufferView(
                buffer=0, byteOffset=len(self.data), byteLength=len(raw), target=target
            )
        )
        self.data.extend(raw)
        return len(self.views) - 1

    def accessor(self, array, kind: str, target=None, bounds=False, component=5126) -> int:
        dtype = {5126: np.float32, 5123: np.uint16, 5125: np.uint32, 5121: np.uint8}[component]
        array = np.ascontiguousarray(array, dtype=dtype)
        view = self.view(array.tobytes(), target)
        rows = array.reshape(len(array), -1)
        accessor = pygltflib.Accessor(
            bufferView=view, componentType=component, count=len(array), type=kind
        )
        if bounds:
            accessor.min = rows.min(axis=0).astype(float).tolist()
            accessor.max = rows.max(axis=0).astype(float).tolist()
        self.accessors.append(accessor)
        return len(self.accessors) - 1


def export(
    character: procedural.Character,
    path: str | Path,
    convention: Convention = "mixamo",
    ends: bool = True,
    swap: tuple[str, ...] = (),
    seams: bool = False,
    primitives: int = 1,
) -> Path:
    """Write `character` (a biped) as a rigged, animated glTF (.glb, .gltf or .vrm).

    `seams` splits the vertices along the mid-plane as a UV seam does (two copies of each
    position there, one per side's faces); `primitives` 2 puts the faces above the hips in a
    second primitive on the same vertices (as one per material)."""
    if character.template != "biped":
        raise ValueError("only bipeds are rigged")
    vertices = np.asarray(character.vertices, float)
    positions, parents, bones = {}, {}, []
    for bone, parent, spec, is_end in _JOINTS:
        if is_end and not ends:
            continue
        bones.append(bone)
        positions[bone] = _place(character.joints, spec)
        parents[bone] = parent
    end_bones = {bone for bone, _, _, is_end in _JOINTS if is_end}
    skinned = [b for b in bones if b not in end_bones]
    # Each skinned joint's bone runs to its child along its chain (the end joint for the last
    # one, at its tip whether or not the file has that joint).
    segment_ends = dict(positions) | {
        "headTop": character.joints["head_top"],
        "leftHandTip": character.joints["l_hand"],
        "rightHandTip": character.joints["r_hand"],
        "leftToesEnd": character.joints["l_toe"],
        "rightToesEnd": character.joints["r_toe"],
    }
    along = {"hips": "spine", "upperChest": "neck"}
    to = {}
    for b in skinned:
        kids = [c for c, p, _, _ in _JOINTS if p == b]
        to[b] = [along.get(b, kids[0])]
    weights = _skin_weights(vertices, segment_ends, skinned, to, character.height)
    index = {b: i for i, b in enumerate(bones)}
    animations = {
        name: {
            "times": spec["times"],
            "rotation": {index[b]: q for b, q in spec["rotation"].items()},
            "translation": {index[b]: t for b, t in spec["translation"].items()},
        }
        for name, spec in _animations(bones, character.height).items()
    }
    extensions = None
    if convention in ("vrm0", "vrm1"):
        humanoid = {b: index[b] + 1 for b in bones if not b.endswith(("Tip", "End", "headTop"))}
        if convention == "vrm1":
            extensions = {
                "VRMC_vrm": {
                    "specVersion": "1.0",
                    "meta": {
                        "name": "sdstylize hero",
                        "authors": ["sdstylize"],
                        "licenseUrl": "https://vrm.dev/licenses/1.0/",
                    },
                    "humanoid": {"humanBones": {b: {"node": n} for b, n in humanoid.items()}},
                }
            }
        else:
            extensions = {
                "VRM": {
                    "specVersion": "0.0",
                    "meta": {"title": "sdstylize hero"},
                    "humanoid": {
                        "humanBones": [{"bone": b, "node": n} for b, n in humanoid.items()]
                    },
                }
            }
    return write_rigged(
        path,
        vertices,
        np.asarray(character.faces, np.int64),
        [joint_name(b, convention, swap) for b in bones],
        [index[parents[b]] if parents[b] else -1 for b in bones],
        np.array([positions[b] for b in bones]),
        [index[b] for b in skinned],
        weights,
        animations,
        extensions,
        seams,
        primitives,
    )  # fmt: skip


def write_rigged(
    path: str | Path,
    vertices: np.ndarray,
    faces: np.ndarray,
    names: list[str],
    parents: list[int],
    positions: np.ndarray,
    skin: list[int],
    weights: np.ndarray,
    animations: dict[str, dict],
    extensions: dict | None = None,
    seams: bool = False,
    primitives: int = 1,
) -> Path:
    """A skinned glTF: joints `names` (rest rotation identity, at `positions`, under an
    "Armature" node; node i + 1 is joint i), the mesh skinned to joints `skin` by `weights`
    (columns: skin), with normals, texture coordinates, a texture and a morph target;
    `animations` name -> {"times", "rotation": {joint: quats}, "translation": {joint: offsets
    from the rest translation}}."""
    path = Path(path)
    height = float(np.ptp(vertices[:, 1]))
    normals = _normals(vertices, faces)
    uv = np.c_[0.5 + np.arctan2(vertices[:, 0], vertices[:, 2]) / (2 * np.pi),
               (vertices[:, 1] - vertices[:, 1].min()) / height]  # fmt: skip
    if seams:
        vertices, faces, normals, uv, weights = _split_midline(
            vertices, faces, normals, uv, weights
        )
    blob = _Blob()
    top = np.argsort(-weights, axis=1)[:, :4]
    rows = np.arange(len(weights))[:, None]
    attributes = pygltflib.Attributes(
        POSITION=blob.accessor(vertices, "VEC3", 34962, bounds=True),
        NORMAL=blob.accessor(normals, "VEC3", 34962),
        TEXCOORD_0=blob.accessor(uv, "VEC2", 34962),
        JOINTS_0=blob.accessor(top, "VEC4", 34962, component=5121),
        WEIGHTS_0=blob.accessor(weights[rows, top], "VEC4", 34962),
    )
    puff = blob.accessor(0.01 * height * normals, "VEC3", 34962, bounds=True)
    if primitives == 2:
        upper = vertices[faces].mean(axis=1)[:, 1] > positions[0][1]
        parts = [faces[~upper], faces[upper]]
    else:
        parts = [faces]
    indices = [blob.accessor(f.ravel(), "SCALAR", 34963, component=5125) for f in parts]
    image = io.BytesIO()
    Image.fromarray(_checker()).save(image, format="PNG")
    image_view = blob.view(image.getvalue())

    nodes: list[pygltflib.Node] = [pygltflib.Node(name="Armature", children=[])]
    for j, name in enumerate(names):
        offset = positions[j] - (positions[parents[j]] if parents[j] >= 0 else 0)
        nodes.append(pygltflib.Node(name=name, translation=[float(v) for v in offset], children=[]))
    for j, parent in enumerate(parents):
        nodes[parent + 1 if parent >= 0 else 0].children.append(j + 1)
    inverse_bind = np.tile(np.eye(4), (len(skin), 1, 1))
    inverse_bind[:, :3, 3] = -positions[skin]
    ibm = blob.accessor(inverse_bind.transpose(0, 2, 1).reshape(-1, 16), "MAT4")
    mesh_node = len(nodes)
    nodes.append(pygltflib.Node(name="Body", mesh=0, skin=0))

    gltf_animations = []
    for name, spec in animations.items():
        times = blob.accessor(spec["times"], "SCALAR", bounds=True)
        channels, samplers = [], []
        for path_name in ("rotation", "translation"):
            for joint, values in spec[path_name].items():
                if path_name == "translation":
                    values = nodes[joint + 1].translation + np.asarray(values)
                output = blob.accessor(values, "VEC4" if path_name == "rotation" else "VEC3")
                samplers.append(pygltflib.AnimationSampler(input=times, output=output))
                target = pygltflib.AnimationChannelTarget(node=joint + 1, path=path_name)
                channels.append(
                    pygltflib.AnimationChannel(sampler=len(samplers) - 1, target=target)
                )
        gltf_animations.append(pygltflib.Animation(name=name, channels=channels, samplers=samplers))

    gltf = pygltflib.GLTF2(
        asset=pygltflib.Asset(version="2.0", generator="sdstylize.rigged"),
        scene=0,
        scenes=[pygltflib.Scene(nodes=[0, mesh_node])],
        nodes=nodes,
        meshes=[pygltflib.Mesh(
            name="Body",
            primitives=[pygltflib.Primitive(attributes=attributes, indices=i, material=0,
                                            targets=[{"POSITION": puff}]) for i in indices],
            weights=[0.0],
            extras={"targetNames": ["puff"]})],
        skins=[pygltflib.Skin(joints=[j + 1 for j in skin], inverseBindMatrices=ibm)],
        animations=gltf_animations,
        materials=[pygltflib.Material(
            name="Skin",
            pbrMetallicRoughness=pygltflib.PbrMetallicRoughness(
                baseColorTexture=pygltflib.TextureInfo(index=0), metallicFactor=0.0))],
        textures=[pygltflib.Texture(source=0, sampler=0)],
        samplers=[pygltflib.Sampler()],
        images=[pygltflib.Image(bufferView=image_view, mimeType="image/png")],
        accessors=blob.accessors,
        bufferViews=blob.views,
        buffers=[pygltflib.Buffer(byteLength=len(blob.data))],
    )  # fmt: skip
    if extensions:
        gltf.extensionsUsed = sorted(extensions)
        gltf.extensions = extensions
    gltf.set_binary_blob(bytes(blob.data))
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gltf":
        gltf.convert_buffers(pygltflib.BufferFormat.DATAURI)
        gltf.save_json(str(path))
    else:
        gltf.save_binary(str(path))
    return path


def _split_midline(vertices, faces, normals, uv, weights):
    """The vertices shared by faces on both sides of x = 0 get a copy for the x < 0 faces (a
    UV seam: same position, normal and weights; another texture coordinate)."""
    left = vertices[faces].mean(axis=1)[:, 0] < 0
    on_left = np.zeros(len(vertices), bool)
    on_left[faces[left].ravel()] = True
    on_right = np.zeros(len(vertices), bool)
    on_right[faces[~left].ravel()] = True
    shared = np.flatnonzero(on_left & on_right)
    copy = np.arange(len(vertices))
    copy[shared] = len(vertices) + np.arange(len(shared))
    faces = faces.copy()
    faces[left] = copy[faces[left]]
    seam_uv = uv[shared] + (0.5, 0.0)
    return (
        np.r_[vertices, vertices[shared]],
        faces,
        np.r_[normals, normals[shared]],
        np.r_[uv, seam_uv],
        np.r_[weights, weights[shared]],
    )


def _normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    corner = vertices[faces]
    face = np.cross(corner[:, 1] - corner[:, 0], corner[:, 2] - corner[:, 0])
    normal = np.zeros_like(vertices)
    for c in range(3):
        np.add.at(normal, faces[:, c], face)
    return normal / np.linalg.norm(normal, axis=1, keepdims=True)


def _checker() -> np.ndarray:
    u, v = np.meshgrid(np.arange(16), np.arange(16))
    light = ((u // 4 + v // 4) % 2).astype(np.uint8)
    return np.stack([200 + 40 * light, 160 + 40 * light, 140 + 40 * light], -1).astype(np.uint8)


# The walk and the wave on MakeHuman's joints.
_MAKEHUMAN_ANIMATED = {
    "hips": "root", "head": "head",
    "leftUpperLeg": "upperleg01.L", "rightUpperLeg": "upperleg01.R",
    "leftLowerLeg": "lowerleg01.L", "rightLowerLeg": "lowerleg01.R",
    "leftUpperArm": "upperarm01.L", "rightUpperArm": "upperarm01.R",
    "leftLowerArm": "lowerarm01.L", "rightLowerArm": "lowerarm01.R",
}  # fmt: skip


def makehuman(obj: str | Path, rig: str | Path, path: str | Path) -> Path:
    """The MakeHuman body of PyPI's anny (notoes.obj) with its 163-joint default rig
    (rig.default.json), as a skinned glTF with the walk and the wave.

    The rig's joints are its bones' heads ("default_position", MakeHuman's Z-up frame: a point
    (x, y, z) is (x, z, -y) in the Y-up mesh). anny ships no skin weights with the rig, so the
    weights are this module's (the nearest bones, blended); the face's and the eyes' bones are
    joints without weights.
    """
    vertices, faces = geometry.read_obj(obj)
    bones = json.loads(Path(rig).read_text())
    order: list[str] = []

    def visit(name: str) -> None:
        if name not in order:
            parent = bones[name].get("parent")
            if parent:
                visit(parent)
            order.append(name)

    for name in bones:
        visit(name)

    def point(name: str, end: str) -> np.ndarray:
        x, y, z = bones[name][end]["default_position"]
        return np.array([x, z, -y])

    index = {name: i for i, name in enumerate(order)}
    parents = [index[bones[n]["parent"]] if bones[n].get("parent") else -1 for n in order]
    positions = np.array([point(n, "head") for n in order])

    def under_head(name: str) -> bool:
        parent = bones[name].get("parent")
        return bool(parent) and (parent == "head" or under_head(parent))

    skinned = [n for n in order if not under_head(n)]
    ends = {n: point(n, "head") for n in order} | {f"{n}/tail": point(n, "tail") for n in order}
    height = float(np.ptp(vertices[:, 1]))
    weights = _skin_weights(vertices, ends, skinned, {n: [f"{n}/tail"] for n in skinned}, height)
    animations = {
        name: {
            "times": spec["times"],
            "rotation": {index[_MAKEHUMAN_ANIMATED[b]]: q for b, q in spec["rotation"].items()},
            "translation": {
                index[_MAKEHUMAN_ANIMATED[b]]: t for b, t in spec["translation"].items()
            },
        }
        for name, spec in _animations([], height).items()
    }
    return write_rigged(
        path, vertices, faces, order, parents, positions, [index[n] for n in skinned], weights,
        animations,
    )  # fmt: skip


def hero(target_vertices: int = 3000) -> procedural.Character:
    return procedural.humanoid("A", target_vertices=target_vertices)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outdir", type=Path)
    parser.add_argument("--vertices", type=int, default=8000)
    args = parser.parse_args(argv)
    character = hero(args.vertices)
    export(character, args.outdir / "hero_mixamo.glb", "mixamo")
    export(character, args.outdir / "hero_vrm.vrm", "vrm1")
    anny = Path(__file__).resolve().parents[2] / "build" / "samples" / "anny"
    if (anny / "notoes.obj").is_file():
        makehuman(anny / "notoes.obj", anny / "rig.default.json", args.outdir / "anny.glb")


if __name__ == "__main__":
    main()
