"""Rigged characters in, animatable SD characters out (.gltf, .glb, .vrm).

`convert` reads the skinned mesh (sdstylize.gltf), maps the rig's joints onto the biped
template (sdstylize.rigmap), runs the filter on the positions and triangles with the rig's
skeleton as its skeleton file and, by default, the rig's skin weights summed per template bone
as its bone weights (`use_weight_attributes`: the bone heat is skipped), and writes the file back
with:

- the SD positions in the skin's own accessors (vertex order and every other attribute, texture,
  material, morph target and node as they were) and the normals recomputed;
- every joint moved to its SD rest position by its template bone's map from the input skeleton
  to the target one (the filter's `bone_transform_*`), the joints' rotations kept, the inverse
  bind matrices recomputed, the skin weights kept;
- the animations: rotations as they were, translations scaled as their bones were (the root
  joint's, the hips', by the height ratio, so that a walk strides at the SD legs' length).

A rig that does not map falls back to the automatic skeleton and heat weights; its joints then
move with the nearest bone of the embedded skeleton, and the report says why.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pygltflib
import pymeshlab

from . import FILTER, load, meshio, rigmap
from . import gltf as gl
from .params import UP_AXES, Parameters
from .report import Measured, Report
from .skeleton import BONES

Weights = Literal["auto", "skin", "heat"]
FORMAT = "sdstylize-rig-report"


class RigError(ValueError):
    """The rigged file cannot be converted as asked; the message says why and what to do."""


@dataclass
class RigReport:
    input: str
    output: str | None = None
    status: str = "ok"
    error: str | None = None
    weights: str = ""
    skeleton: str = ""  # "rig" or "automatic"
    fallback: str | None = None  # why the rig was not used
    convention: str = ""
    swapped: list[str] = field(default_factory=list)
    template_joints: dict[str, str] = field(default_factory=dict)
    rig_joints: dict[str, str] = field(default_factory=dict)
    height_ratio: float = 1.0
    lift: list[float] = field(default_factory=list)  # the move onto the input's floor
    renormalized_weights: int = 0  # vertices whose skin weights did not sum to 1 (invalid glTF)
    warnings: list[str] = field(default_factory=list)
    vertices: int = 0
    joints: int = 0
    animations: list[str] = field(default_factory=list)
    parameters: dict[str, Any] = field(default_factory=dict)
    filter: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {"format": FORMAT, "version": 1, **self.__dict__}

    def write(self, path: str | os.PathLike[str]) -> Path:
        text = json.dumps(self.as_dict(), indent=2, allow_nan=False) + "\n"
        return meshio.write_bytes_atomic(Path(path), text.encode())


@dataclass
class RigResult:
    document: gl.Document
    mesh: gl.SkinnedMesh  # the input's, in bind space
    vertices: np.ndarray  # the SD positions (rows as mesh.vertices)
    report: RigReport
    skeleton: dict  # the skeleton file the filter used (input) as JSON
    target: dict[str, np.ndarray]  # the target skeleton's joints

    def save(self, path: str | os.PathLike[str]) -> Path:
        return self.document.save(path)


@dataclass
class _Rig:
    """What the rig gave: its skeleton (None: the automatic one) and each node's bone."""

    nodes: list[int]  # the nodes that move: skin joints and their mesh-less descendants
    position: dict[int, np.ndarray]  # rest positions, in bind space
    space: np.ndarray  # bind space to world (4x4)
    rest_off: float  # how far the rest pose is from the bind pose, over the mesh's size
    skeleton: rigmap.TemplateSkeleton | None
    mapping: rigmap.RigMap | None
    reason: str | None


def _rig(document: gl.Document, mesh: gl.SkinnedMesh, mapping_file) -> _Rig:
    gltf = document.gltf
    parent = document.parents()
    world = document.world_matrices()
    moving = set(mesh.joints)
    changed = True
    while changed:  # end joints outside the skin (HeadTop_End, ...) move too
        changed = False
        for i, node in enumerate(gltf.nodes):
            if (
                i not in moving
                and parent[i] in moving
                and node.mesh is None
                and node.camera is None
            ):
                moving.add(i)
                changed = True
    nodes = sorted(moving)
    # Bind space (the skinned vertices') to world: joint world times inverse bind, the same for
    # every joint when the rest pose is the bind pose (up to the skeleton's own placement: a
    # root node turning a Z-up rig upright, say).
    to_world = world[mesh.joints] @ np.linalg.inv(mesh.bind)
    root = min(range(len(mesh.joints)), key=lambda c: rigmap.node_depth(parent, mesh.joints[c]))
    space = to_world[root]
    from_world = np.linalg.inv(space)
    position = {n: (from_world @ world[n])[:3, 3].copy() for n in nodes}
    for c, n in enumerate(mesh.joints):
        position[n] = mesh.bind[c, :3, 3].copy()
    # How far a vertex could move between the two poses, in parts of the mesh's size.
    size = float(np.ptp(mesh.vertices, axis=0).max()) or 1.0
    difference = to_world - space
    rest_off = float(
        (
            np.abs(difference[:, :3, :3]).sum(axis=2).max(axis=1)
            + np.abs(difference[:, :3, 3]).max(axis=1) / size
        ).max()
    )
    names = [node.name or f"node{i}" for i, node in enumerate(gltf.nodes)]
    mapping = rigmap.read_mapping_file(mapping_file) if mapping_file else None
    try:
        rig = rigmap.map_rig(names, parent, nodes, gltf.extensions, mapping)
        skeleton = rigmap.template_skeleton(
            rig, names, parent, nodes, position, mesh.vertices, mesh.influences, mesh.joints
        )
    except rigmap.RigMapError as error:
        if mapping is not None:
            raise
        return _Rig(nodes, position, space, rest_off, None, None, str(error))
    return _Rig(nodes, position, space, rest_off, skeleton, rig, None)


def convert(
    source: str | os.PathLike[str],
    output: str | os.PathLike[str] | None = None,
    *,
    weights: Weights = "auto",
    mapping_file: str | os.PathLike[str] | None = None,
    parameters: Parameters | None = None,
    **changes: Any,
) -> RigResult:
    """Convert a rigged .gltf/.glb/.vrm; write it to `output` when given (same kinds)."""
    load()
    start = time.perf_counter()
    timings: dict[str, float] = {}
    parameters = (parameters or Parameters()).with_values(**changes)
    if weights not in ("auto", "skin", "heat"):
        raise RigError(f'weights must be "auto", "skin" or "heat", not {weights!r}')
    try:
        document = gl.Document.load(source)
        mesh = gl.skinned_mesh(document)
    except gl.GltfError as error:
        raise RigError(str(error)) from error
    timings["read"] = time.perf_counter() - start
    clock = time.perf_counter()
    try:
        rig = _rig(document, mesh, mapping_file)
    except rigmap.RigMapError as error:
        raise RigError(str(error)) from error
    if rig.skeleton is None and weights == "skin":
        raise RigError(
            f"--weights skin needs a rig that maps onto the biped template, and this one does "
            f"not: {rig.reason}"
        )
    use_skin = rig.skeleton is not None and weights != "heat"
    timings["map"] = time.perf_counter() - clock

    clock = time.perf_counter()
    bones = list(BONES["biped"])
    filter_mesh = pymeshlab.Mesh(mesh.vertices, mesh.faces)
    if use_skin:
        summed = rigmap.bone_weights(mesh.influences, mesh.joints, rig.skeleton.node_bone, bones)
        for c, bone in enumerate(bones):
            filter_mesh.add_vertex_custom_scalar_attribute(
                np.ascontiguousarray(summed[:, c]), f"bone_weight_{bone}"
            )
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(filter_mesh)
    with tempfile.TemporaryDirectory(prefix="sdstylize-rig-") as scratch:
        skeleton_path = Path(scratch) / "rig.skeleton.json"
        saved = Path(scratch) / "used.skeleton.json"
        if rig.skeleton is not None:
            skeleton_path.write_text(json.dumps(rig.skeleton.skeleton_json()))
        kwargs = parameters.filter_kwargs(
            skeleton_file=str(skeleton_path) if rig.skeleton is not None else "",
            skeleton_hints="",
            save_skeleton_file=str(saved),
        )
        kwargs["use_weight_attributes"] = use_skin
        try:
            values = meshes.apply_filter(FILTER, **kwargs)
        except pymeshlab.PyMeshLabException as error:
            raise RigError(meshio.one_line(error)) from error
        used = json.loads(saved.read_text())
    timings["filter"] = time.perf_counter() - clock

    clock = time.perf_counter()
    template = used["template"]
    sd = meshes.current_mesh().vertex_matrix().copy()
    input_joints = {k: np.asarray(v, float) for k, v in used["joints"].items()}
    node_bone = (
        rig.skeleton.node_bone
        if rig.skeleton is not None
        else _nearest_bones(rig.nodes, rig.position, input_joints, BONES[template])
    )
    transforms = {b: np.asarray(values[f"bone_transform_{b}"]) for b in BONES[template]}
    target = {j: np.asarray(values[f"target_joint_{j}"]) for j in input_joints}
    ratio = float(values["head_proportion"]) / float(values["input_head_proportion"])
    # The filter keeps the root in place, so the shorter legs would leave the SD character (and
    # its walk) in the air: everything goes down along the body's up axis to the input's floor.
    if template == "biped":
        up = input_joints["neck"] - input_joints["pelvis"]
    else:
        up = input_joints["chest"] - 0.5 * (input_joints["l_wrist"] + input_joints["r_wrist"])
    up /= np.linalg.norm(up)
    axis = np.eye(3)[np.argmax(np.abs(up))] * np.sign(up[np.argmax(np.abs(up))])
    if up @ axis > np.cos(np.radians(15)):
        up = axis  # a character standing along an axis: its floor is that axis's
    lift = float((mesh.vertices @ up).min() - (sd @ up).min()) * up
    sd += lift
    target = {j: p + lift for j, p in target.items()}
    moved = {
        n: (transforms[node_bone[n]] @ np.r_[rig.position[n], 1.0])[:3] + lift for n in rig.nodes
    }
    try:
        _write_skeleton(document, mesh, rig, moved, ratio)
        _write_mesh(document, mesh, sd)
        renormalized = _normalize_skin_weights(document, mesh)
    except gl.GltfError as error:
        raise RigError(str(error)) from error
    timings["write"] = time.perf_counter() - clock

    names = [n.name or f"node{i}" for i, n in enumerate(document.gltf.nodes)]
    report = RigReport(
        input=str(source),
        weights="skin" if use_skin else "heat",
        skeleton="rig" if rig.skeleton is not None else "automatic",
        fallback=None if rig.skeleton is not None else f"automatic skeleton: {rig.reason}",
        convention=rig.mapping.convention if rig.mapping else "",
        swapped=rig.skeleton.swapped if rig.skeleton else [],
        template_joints=rig.skeleton.sources if rig.skeleton else {},
        rig_joints={names[n]: node_bone[n] for n in rig.nodes},
        height_ratio=ratio,
        vertices=len(mesh.vertices),
        joints=len(mesh.joints),
        animations=[a.name or f"animation{i}" for i, a in enumerate(document.gltf.animations)],
        parameters=parameters.as_dict(),
        filter={k: v for k, v in values.items() if isinstance(v, (bool, int, float))},
    )
    report.lift = [float(v) for v in lift]
    report.renormalized_weights = renormalized
    if renormalized:
        report.warnings.append(
            f"the skin weights of {renormalized} vertices did not sum to 1 (invalid glTF): they "
            "were divided by their sum"
        )
    if rig.rest_off > 1e-4:
        report.warnings.append(
            "the rig's rest pose is not its bind pose: the output's rest pose is its bind pose"
        )
    result = RigResult(document, mesh, sd, report, used, target)
    if output is not None:
        clock = time.perf_counter()
        output = Path(output)
        if output.suffix.lower() not in gl.SUFFIXES:
            raise RigError(f"{output}: a rigged character is written as .glb, .gltf or .vrm")
        result.save(output)
        report.output = str(output)
        timings["save"] = time.perf_counter() - clock
    timings["total"] = time.perf_counter() - start
    report.timings = timings
    return result


def _nearest_bones(nodes, position, joints, bones) -> dict[int, str]:
    """Each node's nearest bone of a skeleton (the automatic one's, for an unmapped rig)."""
    out = {}
    for n in nodes:
        p = position[n]
        best, best_d = None, np.inf
        for name, (a, b) in bones.items():
            a_, d = joints[a], joints[b] - joints[a]
            t = np.clip((p - a_) @ d / max(d @ d, 1e-30), 0.0, 1.0)
            dist = np.linalg.norm(p - a_ - t * d)
            if dist < best_d:
                best, best_d = name, dist
        out[n] = best
    return out


def _write_skeleton(document, mesh, rig: _Rig, moved: dict[int, np.ndarray], ratio: float):
    """Joints to their SD rest positions, inverse bind matrices, translation channels."""
    gltf = document.gltf
    parent = document.parents()
    world = document.world_matrices()
    column = {n: c for c, n in enumerate(mesh.joints)}
    new_world = {}
    from_world = np.linalg.inv(rig.space)
    for n in sorted(rig.nodes, key=lambda n: rigmap.node_depth(parent, n)):
        base = mesh.bind[column[n]] if n in column else from_world @ world[n]
        new_world[n] = base.copy()
        new_world[n][:3, 3] = moved[n]
    old_translation, new_translation, roots = {}, {}, set()
    for n in rig.nodes:
        p = parent[n]
        if p in new_world:
            parent_world = new_world[p]
        else:  # bind space to the unchanged parent's
            parent_world = from_world @ (world[p] if p >= 0 else np.eye(4))
            roots.add(n)
        local = np.linalg.inv(parent_world) @ new_world[n]
        node = gltf.nodes[n]
        old_translation[n] = gl.local_matrix(node)[:3, 3].copy()
        new_translation[n] = local[:3, 3]
        if node.matrix is not None:
            matrix = gl.local_matrix(node)
            matrix[:3, 3] = local[:3, 3]
            node.matrix = matrix.T.ravel().tolist()
        else:
            node.translation = [float(v) for v in local[:3, 3]]
    for s in mesh.skins:
        skin = gltf.skins[s]
        if skin.inverseBindMatrices is None:
            raise RigError("a skin has no inverse bind matrices: re-export the rig with them")
        inverse = np.stack([np.linalg.inv(new_world[j]) for j in skin.joints])
        document.write(skin.inverseBindMatrices, inverse.transpose(0, 2, 1).reshape(-1, 16))
    # Translation channels: the rest translation moves, the motion around it scales. A sampler
    # or output that other channels share gets a copy of its own, the others keep theirs.
    channels_of: dict[tuple[int, int], int] = {}
    samplers_of: dict[int, set[tuple[int, int]]] = {}
    for a, animation in enumerate(gltf.animations):
        for channel in animation.channels:
            key = (a, channel.sampler)
            channels_of[key] = channels_of.get(key, 0) + 1
            samplers_of.setdefault(animation.samplers[channel.sampler].output, set()).add(key)
    original = {}
    for a, animation in enumerate(gltf.animations):
        for channel in animation.channels:
            n = channel.target.node
            if channel.target.path != "translation" or n not in new_translation:
                continue
            old, new = old_translation[n], new_translation[n]
            if n in roots:
                scale = ratio
            else:
                length = np.linalg.norm(old)
                scale = np.linalg.norm(new) / length if length > 0 else 1.0
            sampler = animation.samplers[channel.sampler]
            output = sampler.output
            if output not in original:
                original[output] = document.read(output)
            values = original[output].copy()
            if sampler.interpolation == "CUBICSPLINE":
                keyed = values.reshape(-1, 3, 3)
                keyed[:, 1] = new + scale * (keyed[:, 1] - old)
                keyed[:, 0] *= scale
                keyed[:, 2] *= scale
                values = keyed.reshape(-1, 3)
            else:
                values = new + scale * (values - old)
            if channels_of[(a, channel.sampler)] == 1 and len(samplers_of[output]) == 1:
                document.write(output, values)
            else:
                copy = pygltflib.AnimationSampler(
                    input=sampler.input,
                    output=document.add_accessor_like(output, values),
                    interpolation=sampler.interpolation,
                )
                animation.samplers.append(copy)
                channel.sampler = len(animation.samplers) - 1


def _write_mesh(document: gl.Document, mesh: gl.SkinnedMesh, sd: np.ndarray) -> None:
    """The SD positions into the skin's accessors, and normals recomputed: smooth across a
    seam (copies of a position whose input normals agree), per copy on a hard edge."""
    # Copies of a position: exact duplicates, found by sorting the rows' bytes.
    keys = np.ascontiguousarray(mesh.vertices).view(np.dtype((np.void, 24))).ravel()
    _, groups = np.unique(keys, return_inverse=True)
    groups = groups.ravel()
    welded = gl.vertex_normals(sd, mesh.faces, groups)
    own = gl.vertex_normals(sd, mesh.faces, np.arange(len(sd)))
    count = {p.position: document.gltf.accessors[p.position].count for p in mesh.primitives}
    offsets = {p.position: p.offset for p in mesh.primitives}
    for position, offset in offsets.items():
        rows = slice(offset, offset + count[position])
        document.write(position, sd[rows])
        if position in mesh.normals:
            accessor = mesh.normals[position]
            before = document.read(accessor)
            mean = np.stack(
                [
                    np.bincount(groups[rows], before[:, a], minlength=groups.max() + 1)
                    for a in range(3)
                ],
                axis=1,
            )
            agree = np.einsum("ij,ij->i", before, mean[groups[rows]]) >= 0.999 * np.linalg.norm(
                mean[groups[rows]], axis=1
            )
            normal = np.where(agree[:, None], welded[rows], own[rows])
            missing = np.linalg.norm(normal, axis=1) == 0
            normal[missing] = before[missing]
            document.write(accessor, normal)


def _normalize_skin_weights(document: gl.Document, mesh: gl.SkinnedMesh) -> int:
    """Skin weights that do not sum to 1 (which glTF requires; the validator says so) are
    divided by their sum, float ones in place; returns how many vertices needed it."""
    fixed, done = 0, set()
    for p in mesh.primitives:
        attributes = document.gltf.meshes[p.mesh].primitives[p.primitive].attributes
        accessors = [
            a for a in (getattr(attributes, f"WEIGHTS_{i}", None) for i in (0, 1)) if a is not None
        ]
        if not accessors or tuple(accessors) in done:
            continue
        done.add(tuple(accessors))
        if any(document.gltf.accessors[a].componentType != 5126 for a in accessors):
            continue  # normalised integers: exporters quantize them to sum exactly
        blocks = [document.read(a) for a in accessors]
        total = sum(b.sum(axis=1) for b in blocks)
        bad = (np.abs(total - 1.0) > 5e-7) & (total > 0)
        if bad.any():
            for a, b in zip(accessors, blocks, strict=True):
                b[bad] /= total[bad, None]
                document.write(a, b)
            fixed += int(bad.sum())
    return fixed


def skeleton_from_rig(
    source: str | os.PathLike[str],
    output: str | os.PathLike[str],
    mapping_file: str | os.PathLike[str] | None = None,
) -> tuple[Path, rigmap.TemplateSkeleton]:
    """Write the skeleton file (for the filter's skeleton_file) of a rigged character."""
    try:
        document = gl.Document.load(source)
        mesh = gl.skinned_mesh(document)
        rig = _rig(document, mesh, mapping_file)
    except (gl.GltfError, rigmap.RigMapError) as error:
        raise RigError(str(error)) from error
    if rig.skeleton is None:
        raise RigError(
            f"{source}: the rig does not map onto the biped template ({rig.reason}); leave "
            "skeleton_file empty for the automatic skeleton"
        )
    text = json.dumps(rig.skeleton.skeleton_json(), indent=2) + "\n"
    return meshio.write_bytes_atomic(Path(output), text.encode()), rig.skeleton


def is_rigged(path: str | os.PathLike[str]) -> bool:
    """A .gltf/.glb/.vrm file with a skinned mesh (the others are static meshes)."""
    path = Path(path)
    if path.suffix.lower() not in gl.SUFFIXES or not path.is_file():
        return False
    try:
        document = gl.Document.load(path)
    except gl.GltfError:
        return path.suffix.lower() == ".vrm"  # the rig path says what is wrong with it
    return any(n.mesh is not None and n.skin is not None for n in document.gltf.nodes)


def standard_report(result: RigResult) -> Report:
    """The conversion as the layer's report (the batch summary and the command's line)."""
    values, rig_report = result.report.filter, result.report
    automatic = rig_report.skeleton == "automatic"
    return Report(
        input=rig_report.input,
        output=rig_report.output,
        mode="direct",
        skeleton={
            "embedded": automatic,
            "file": None if automatic else f"the rig ({rig_report.convention})",
            "hints": None,
            "template": result.skeleton["template"],
            "embedding_cost": float(values["embedding_cost"]),
            "up_axis": UP_AXES[int(values["up_axis"])],
            "saved": None,
        },
        parameters=rig_report.parameters,
        mesh={
            "vertices": rig_report.vertices,
            "faces": len(result.mesh.faces),
            "output_vertices": rig_report.vertices,
            "output_faces": len(result.mesh.faces),
        },
        achieved={
            name: float(values[name])
            for name in ("head_proportion", "body_to_feet_proportion", "body_width_proportion")
        },
        measured={
            "ratios_measured_on": "output",
            "input": asdict(Measured.from_filter(values, "input_measured_")),
            "output": asdict(Measured.from_filter(values, "measured_")),
        },
        quality={
            "inverted_faces": int(values["inverted_faces"]),
            "relative_residual": float(values["relative_residual"]),
            "reused_factorization": False,
        },
        filter=values,
        timings=dict(rig_report.timings),
        warnings=list(rig_report.warnings),
        rig={k: v for k, v in rig_report.as_dict().items() if k not in ("filter", "parameters")},
    )


def animation_sheet(
    source: str | os.PathLike[str],
    converted: str | os.PathLike[str],
    path: str | os.PathLike[str],
    *,
    animation: str | int = 0,
    frames: int = 6,
    size: tuple[int, int] = (220, 300),
) -> Path:
    """A contact sheet of `frames` frames of an animation: the input above, the SD below, both
    posed by linear blend skinning, seen three-quarter, each row at its own scale. The
    characters are kept in place (their root motion taken off): a walk stays in its cell."""
    from . import render

    rows = []
    for file in (source, converted):
        document = gl.Document.load(file)
        mesh = gl.skinned_mesh(document)
        names = [a.name for a in document.gltf.animations]
        index = names.index(animation) if isinstance(animation, str) else animation
        start, end = gl.animation_times(document, index)
        times = np.linspace(start, end, frames + 1)[:-1]  # a loop's last frame is its first
        rest_centre = mesh.vertices.mean(axis=0)
        posed = []
        for t in times:
            vertices, _ = gl.pose(document, mesh, index, t)
            drift = vertices.mean(axis=0) - rest_centre
            drift[1] = 0.0  # keep the bounce, take off the travel
            posed.append(vertices - drift)
        rows.append((mesh.faces, posed, times))
    pictures, labels = [], []
    for name, (faces, posed, times) in zip(("input", "SD"), rows, strict=True):
        frame = np.vstack(posed)  # each row at its own scale: the SD is a third as tall
        for vertices, t in zip(posed, times, strict=True):
            pictures.append(render.render(vertices, faces, "three_quarter", size=size, frame=frame))
            labels.append(f"{name}, t = {t:.2f} s")
    return render.contact_sheet(pictures, labels, path, columns=frames)


def picture(
    source: str | os.PathLike[str], converted: str | os.PathLike[str], path: str | os.PathLike[str]
) -> Path:
    """The command's picture of a rigged conversion: six frames of its first animation (input
    above, SD below), or without animations the rest poses before and after."""
    from . import render

    document = gl.Document.load(source)
    if document.gltf.animations:
        return animation_sheet(source, converted, path)
    before = gl.skinned_mesh(document)
    after = gl.skinned_mesh(gl.Document.load(converted))
    return render.before_after(
        (before.vertices, before.faces), (after.vertices, after.faces), path,
        views=("front", "side", "three_quarter"),
    )  # fmt: skip
