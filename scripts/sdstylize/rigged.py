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
from pathlib import Path
from typing import Literal

import numpy as np
import pygltflib
from PIL import Image

from . import procedural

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


def _segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    t = np.clip((points - a) @ d / max(d @ d, 1e-30), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


def _skin_weights(vertices, positions, skinned, children, height) -> np.ndarray:
    """Per vertex, exp(-(d - d_min) / sigma) over each skinned joint's bone, top 4 kept."""
    distance = np.full((len(vertices), len(skinned)), np.inf)
    for c, j in enumerate(skinned):
        for child in children[j][:1]:
            distance[:, c] = _segment_distance(vertices, positions[j], positions[child])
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
) -> Path:
    """Write `character` (a biped) as a rigged, animated glTF (.glb, .gltf or .vrm)."""
    if character.template != "biped":
        raise ValueError("only bipeds are rigged")
    path = Path(path)
    vertices = np.asarray(character.vertices, float)
    faces = np.asarray(character.faces, np.int64)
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

    blob = _Blob()
    normals = _normals(vertices, faces)
    uv = np.c_[0.5 + np.arctan2(vertices[:, 0], vertices[:, 2]) / (2 * np.pi),
               vertices[:, 1] / character.height]  # fmt: skip
    top = np.argsort(-weights, axis=1)[:, :4]
    rows = np.arange(len(weights))[:, None]
    attributes = pygltflib.Attributes(
        POSITION=blob.accessor(vertices, "VEC3", 34962, bounds=True),
        NORMAL=blob.accessor(normals, "VEC3", 34962),
        TEXCOORD_0=blob.accessor(uv, "VEC2", 34962),
        JOINTS_0=blob.accessor(top, "VEC4", 34962, component=5121),
        WEIGHTS_0=blob.accessor(weights[rows, top], "VEC4", 34962),
    )
    puff = blob.accessor(0.01 * character.height * normals, "VEC3", 34962, bounds=True)
    indices = blob.accessor(faces.ravel(), "SCALAR", 34963, component=5125)
    image = io.BytesIO()
    Image.fromarray(_checker()).save(image, format="PNG")
    image_view = blob.view(image.getvalue())

    nodes: list[pygltflib.Node] = [pygltflib.Node(name="Armature", children=[])]
    index = {}
    for bone in bones:
        index[bone] = len(nodes)
        parent = parents[bone]
        offset = positions[bone] - (positions[parent] if parent else 0)
        nodes.append(
            pygltflib.Node(
                name=joint_name(bone, convention, swap),
                translation=[float(v) for v in offset],
                children=[],
            )
        )
    for bone in bones:
        parent = parents[bone]
        (nodes[index[parent]] if parent else nodes[0]).children.append(index[bone])
    joint_bones = skinned
    inverse_bind = np.stack([np.eye(4) for _ in joint_bones])
    for k, bone in enumerate(joint_bones):
        inverse_bind[k, :3, 3] = -positions[bone]
    ibm = blob.accessor(inverse_bind.transpose(0, 2, 1).reshape(-1, 16), "MAT4")
    mesh_node = len(nodes)
    nodes.append(pygltflib.Node(name="Body", mesh=0, skin=0))

    animations = []
    for name, spec in _animations(bones, character.height).items():
        times = blob.accessor(spec["times"], "SCALAR", bounds=True)
        channels, samplers = [], []
        for path_name in ("rotation", "translation"):
            for bone, values in spec[path_name].items():
                if path_name == "translation":
                    values = (
                        positions[bone]
                        - (positions[parents[bone]] if parents[bone] else 0)
                        + values
                    )
                output = blob.accessor(values, "VEC4" if path_name == "rotation" else "VEC3")
                samplers.append(pygltflib.AnimationSampler(input=times, output=output))
                channels.append(
                    pygltflib.AnimationChannel(
                        sampler=len(samplers) - 1,
                        target=pygltflib.AnimationChannelTarget(node=index[bone], path=path_name),
                    )
                )
        animations.append(pygltflib.Animation(name=name, channels=channels, samplers=samplers))

    gltf = pygltflib.GLTF2(
        asset=pygltflib.Asset(version="2.0", generator="sdstylize.rigged"),
        scene=0,
        scenes=[pygltflib.Scene(nodes=[0, mesh_node])],
        nodes=nodes,
        meshes=[pygltflib.Mesh(
            name="Body",
            primitives=[pygltflib.Primitive(attributes=attributes, indices=indices, material=0,
                                            targets=[{"POSITION": puff}])],
            weights=[0.0],
            extras={"targetNames": ["puff"]})],
        skins=[pygltflib.Skin(joints=[index[b] for b in joint_bones],
                              inverseBindMatrices=ibm, skeleton=index["hips"])],
        animations=animations,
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
    if convention in ("vrm0", "vrm1"):
        gltf.extensionsUsed = ["VRMC_vrm" if convention == "vrm1" else "VRM"]
        humanoid = {b: index[b] for b in bones if not b.endswith(("Tip", "End", "headTop"))}
        if convention == "vrm1":
            gltf.extensions = {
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
            gltf.extensions = {
                "VRM": {
                    "specVersion": "0.0",
                    "meta": {"title": "sdstylize hero"},
                    "humanoid": {
                        "humanBones": [{"bone": b, "node": n} for b, n in humanoid.items()]
                    },
                }
            }
    gltf.set_binary_blob(bytes(blob.data))
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gltf":
        gltf.convert_buffers(pygltflib.BufferFormat.DATAURI)
        gltf.save_json(str(path))
    else:
        gltf.save_binary(str(path))
    return path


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


if __name__ == "__main__":
    main()
