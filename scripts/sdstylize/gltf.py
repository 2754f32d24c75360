"""Skinned glTF 2.0 (.gltf, .glb) and VRM (.vrm: binary glTF with the VRM extension) files.

`Document` holds a file as pygltflib reads it, with every buffer's bytes in memory, so that
accessors are read and written in place: the vertex order, the layout and every attribute,
texture, material, morph target and node that the SD conversion does not change are kept byte
for byte. `SkinnedMesh` gathers the skinned primitives (every primitive of every skinned mesh
node, its POSITION accessor once) as one vertex array with its triangles and its skin
influences, by joint node. `pose` evaluates an animation and skins the vertices by linear blend
skinning (the tests' and the pictures' posing).

Conventions: skinned vertices are in the skeleton's bind space (glTF ignores the skinned mesh
node's transform); a joint's bind matrix is the inverse of its inverse bind matrix.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pygltflib

SUFFIXES = frozenset({".gltf", ".glb", ".vrm"})

_COMPONENT = {
    5120: np.int8,
    5121: np.uint8,
    5122: np.int16,
    5123: np.uint16,
    5125: np.uint32,
    5126: np.float32,
}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_TRIANGLES = 4


class GltfError(ValueError):
    """A glTF file the rig path cannot convert; the message says why and what to do."""


@dataclass
class Document:
    """A glTF file with its buffers' bytes (one bytearray per buffer)."""

    gltf: pygltflib.GLTF2
    buffers: list[bytearray]
    path: Path

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Document:
        path = Path(path)
        if path.suffix.lower() not in SUFFIXES:
            raise GltfError(f"{path}: not a .gltf, .glb or .vrm file")
        try:
            if path.suffix.lower() == ".gltf":
                gltf = pygltflib.GLTF2().load_json(str(path))
            else:
                gltf = pygltflib.GLTF2().load_binary(str(path))
        except Exception as error:  # pygltflib raises anything on a broken file
            raise GltfError(f"{path}: cannot read it as glTF 2.0 ({error})") from error
        buffers = []
        for index, buffer in enumerate(gltf.buffers):
            if buffer.uri is None:
                data = gltf.binary_blob() if index == 0 else None
            elif buffer.uri.startswith("data:"):
                data = gltf.get_data_from_buffer_uri(buffer.uri)
            else:
                file = path.parent / buffer.uri
                data = file.read_bytes() if file.is_file() else None
            if data is None:
                raise GltfError(f"{path}: buffer {index} ({buffer.uri or 'GLB chunk'}) is missing")
            buffers.append(bytearray(data[: buffer.byteLength]))
        return cls(gltf, buffers, path)

    # Accessors ---------------------------------------------------------------------------------

    def _view(self, index: int) -> np.ndarray:
        """The accessor's elements in its buffer (rows: elements), writable, no sparse part."""
        accessor = self.gltf.accessors[index]
        dtype = np.dtype(_COMPONENT[accessor.componentType])
        width = _WIDTH[accessor.type]
        if accessor.bufferView is None:
            return np.zeros((accessor.count, width), dtype)
        view = self.gltf.bufferViews[accessor.bufferView]
        stride = view.byteStride or width * dtype.itemsize
        offset = (view.byteOffset or 0) + (accessor.byteOffset or 0)
        return np.ndarray(
            (accessor.count, width),
            dtype,
            buffer=self.buffers[view.buffer],
            offset=offset,
            strides=(stride, dtype.itemsize),
        )

    def read(self, index: int) -> np.ndarray:
        """The accessor as float64 (normalised integers in [0, 1] or [-1, 1]), sparse applied."""
        accessor = self.gltf.accessors[index]
        values = self._view(index).astype(np.float64)
        if accessor.normalized:
            values /= np.iinfo(_COMPONENT[accessor.componentType]).max
            values = np.maximum(values, -1.0)
        if accessor.sparse is not None:
            sparse = accessor.sparse
            at = self._raw(
                sparse.indices.bufferView,
                sparse.indices.byteOffset,
                sparse.indices.componentType,
                sparse.count,
                1,
            )[:, 0]
            new = self._raw(
                sparse.values.bufferView,
                sparse.values.byteOffset,
                accessor.componentType,
                sparse.count,
                values.shape[1],
            )
            new = new.astype(np.float64)
            if accessor.normalized:
                new /= np.iinfo(_COMPONENT[accessor.componentType]).max
            values[at.astype(np.int64)] = new
        return values

    def read_int(self, index: int) -> np.ndarray:
        if self.gltf.accessors[index].sparse is not None:
            return self.read(index).astype(np.int64)
        return self._view(index).astype(np.int64)

    def _raw(self, view_index, byte_offset, component, count, width) -> np.ndarray:
        view = self.gltf.bufferViews[view_index]
        dtype = np.dtype(_COMPONENT[component])
        return np.ndarray(
            (count, width),
            dtype,
            buffer=self.buffers[view.buffer],
            offset=(view.byteOffset or 0) + (byte_offset or 0),
        )

    def write(self, index: int, values: np.ndarray) -> None:
        """Overwrite a float accessor in place (its min/max updated when it has them)."""
        accessor = self.gltf.accessors[index]
        if accessor.componentType != 5126 or accessor.sparse is not None:
            raise GltfError(
                f"{self.path}: accessor {index} is not a plain float accessor (sparse or "
                "quantized); re-export the file without sparse accessors or quantization"
            )
        values = np.asarray(values, dtype=np.float64).reshape(accessor.count, -1)
        self._view(index)[:] = values.astype(np.float32)
        stored = self._view(index).astype(np.float64)
        if accessor.min is not None or accessor.max is not None:
            accessor.min = stored.min(axis=0).tolist()
            accessor.max = stored.max(axis=0).tolist()

    def add_accessor_like(self, index: int, values: np.ndarray) -> int:
        """A new float accessor shaped like accessor `index`, holding `values` (appended)."""
        template = self.gltf.accessors[index]
        data = np.ascontiguousarray(values, dtype=np.float32).tobytes()
        buffer = self.buffers[0]
        buffer.extend(b"\0" * (-len(buffer) % 4))
        offset = len(buffer)
        buffer.extend(data)
        self.gltf.buffers[0].byteLength = len(buffer)
        self.gltf.bufferViews.append(
            pygltflib.BufferView(buffer=0, byteOffset=offset, byteLength=len(data))
        )
        accessor = pygltflib.Accessor(
            bufferView=len(self.gltf.bufferViews) - 1,
            componentType=5126,
            count=template.count,
            type=template.type,
        )
        if template.min is not None or template.max is not None:
            rows = np.asarray(values, dtype=np.float32).reshape(template.count, -1)
            accessor.min = rows.min(axis=0).astype(float).tolist()
            accessor.max = rows.max(axis=0).astype(float).tolist()
        self.gltf.accessors.append(accessor)
        return len(self.gltf.accessors) - 1

    # Nodes -------------------------------------------------------------------------------------

    def parents(self) -> list[int]:
        parent = [-1] * len(self.gltf.nodes)
        for index, node in enumerate(self.gltf.nodes):
            for child in node.children or []:
                parent[child] = index
        return parent

    def local_matrices(self) -> np.ndarray:
        return np.stack([local_matrix(node) for node in self.gltf.nodes])

    def world_matrices(self, local: np.ndarray | None = None) -> np.ndarray:
        """Every node's world matrix for the given local matrices (default: the rest pose)."""
        local = self.local_matrices() if local is None else local
        parent = self.parents()
        world = np.empty_like(local)
        done = [False] * len(local)

        def visit(i: int) -> np.ndarray:
            if not done[i]:
                world[i] = local[i] if parent[i] < 0 else visit(parent[i]) @ local[i]
                done[i] = True
            return world[i]

        for i in range(len(local)):
            visit(i)
        return world

    # Saving ------------------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write as .glb/.vrm (one binary chunk) or .gltf (with NAME.bin beside it); external
        images of a .gltf input are copied beside a .gltf output."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in SUFFIXES:
            raise GltfError(f"{path}: write .glb, .gltf or .vrm")
        blob = self._one_buffer()
        path.parent.mkdir(parents=True, exist_ok=True)
        temporary = path.with_name(f".{path.name}.tmp-{os.getpid()}")
        if suffix == ".gltf":
            bin_name = path.with_suffix(".bin").name
            self.gltf.buffers = [pygltflib.Buffer(byteLength=len(blob), uri=bin_name)]
            (path.parent / bin_name).write_bytes(blob)
            self._copy_images(path.parent)
            self.gltf.save_json(str(temporary))
        else:
            self.gltf.buffers = [pygltflib.Buffer(byteLength=len(blob))]
            self.gltf.set_binary_blob(blob)
            self.gltf.save_binary(str(temporary))
        os.replace(temporary, path)
        self.buffers = [bytearray(blob)]
        return path

    def _one_buffer(self) -> bytes:
        """All buffers as one (4-byte aligned), the buffer views moved onto it."""
        starts, blob = [], bytearray()
        for buffer in self.buffers:
            blob.extend(b"\0" * (-len(blob) % 8))
            starts.append(len(blob))
            blob.extend(buffer)
        for view in self.gltf.bufferViews:
            view.byteOffset = starts[view.buffer] + (view.byteOffset or 0)
            view.buffer = 0
        blob.extend(b"\0" * (-len(blob) % 4))
        return bytes(blob)

    def _copy_images(self, folder: Path) -> None:
        for image in self.gltf.images or []:
            if image.uri and not image.uri.startswith("data:"):
                source = self.path.parent / image.uri
                target = folder / image.uri
                if source.is_file() and source.resolve() != target.resolve():
                    target.parent.mkdir(parents=True, exist_ok=True)
                    shutil.copyfile(source, target)


def local_matrix(node: pygltflib.Node) -> np.ndarray:
    if node.matrix is not None:
        return np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T  # column-major
    return trs_matrix(node.translation, node.rotation, node.scale)


def trs_matrix(translation=None, rotation=None, scale=None) -> np.ndarray:
    m = np.eye(4)
    if rotation is not None:
        m[:3, :3] = quaternion_matrix(np.asarray(rotation, dtype=np.float64))
    if scale is not None:
        m[:3, :3] = m[:3, :3] * np.asarray(scale, dtype=np.float64)
    if translation is not None:
        m[:3, 3] = translation
    return m


def quaternion_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions (x, y, z, w), shape (..., 3, 3)."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


@dataclass
class Primitive:
    mesh: int
    primitive: int
    position: int  # accessor
    offset: int  # first row in SkinnedMesh.vertices


@dataclass
class SkinnedMesh:
    """The skinned primitives as one mesh: every POSITION accessor once, in order."""

    vertices: np.ndarray  # bind space
    faces: np.ndarray
    influences: np.ndarray  # n x joints: skin weight of each joint node (columns: `joints`)
    joints: list[int]  # joint node indices (union of the skins')
    skins: list[int]
    primitives: list[Primitive] = field(default_factory=list)
    normals: dict[int, int] = field(default_factory=dict)  # position accessor -> NORMAL one
    bind: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))  # per joint


def skinned_mesh(document: Document) -> SkinnedMesh:
    """Every skinned primitive of the document as one mesh (GltfError when there is none)."""
    gltf = document.gltf
    skinned = [
        (i, n) for i, n in enumerate(gltf.nodes) if n.mesh is not None and n.skin is not None
    ]
    if not skinned:
        raise GltfError(
            f"{document.path}: no skinned mesh (no node with both a mesh and a skin): give a "
            "rigged character, or convert the file as a static mesh (.ply, .obj ...)"
        )
    skins = sorted({n.skin for _, n in skinned})
    joints = sorted({j for s in skins for j in gltf.skins[s].joints})
    column = {node: c for c, node in enumerate(joints)}
    skin_column = np.full(len(gltf.nodes), -1)
    skin_column[joints] = np.arange(len(joints))
    bind = np.full((len(joints), 4, 4), np.nan)
    for s in skins:
        skin = gltf.skins[s]
        if skin.inverseBindMatrices is None:
            inverse = np.tile(np.eye(4), (len(skin.joints), 1, 1))
        else:
            inverse = document.read(skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
        for node, matrix in zip(skin.joints, inverse, strict=True):
            if np.isnan(bind[column[node], 0, 0]):
                bind[column[node]] = np.linalg.inv(matrix)
    vertex_blocks, face_blocks, influence_blocks = [], [], []
    primitives: list[Primitive] = []
    normals: dict[int, int] = {}
    offset_of: dict[int, int] = {}
    count = 0
    for mesh_index in sorted({n.mesh for _, n in skinned}):
        skin = gltf.skins[next(n.skin for _, n in skinned if n.mesh == mesh_index)]
        for p_index, primitive in enumerate(gltf.meshes[mesh_index].primitives):
            if (primitive.mode if primitive.mode is not None else _TRIANGLES) != _TRIANGLES:
                raise GltfError(
                    f"{document.path}: mesh {mesh_index} primitive {p_index} is not a triangle "
                    "list (points, lines, strips or fans): re-export with triangles"
                )
            attributes = primitive.attributes
            position = attributes.POSITION
            if position not in offset_of:
                offset_of[position] = count
                vertices = document.read(position)
                influence = np.zeros((len(vertices), len(joints)))
                for j_name, w_name in (("JOINTS_0", "WEIGHTS_0"), ("JOINTS_1", "WEIGHTS_1")):
                    j_acc, w_acc = (
                        getattr(attributes, j_name, None),
                        getattr(attributes, w_name, None),
                    )
                    if j_acc is None or w_acc is None:
                        continue
                    slots = document.read_int(j_acc)
                    weights = document.read(w_acc)
                    cols = skin_column[np.asarray(skin.joints)][slots]
                    flat = np.arange(len(vertices))[:, None] * len(joints) + cols
                    influence += np.bincount(
                        flat.ravel(), weights.ravel(), minlength=influence.size
                    ).reshape(influence.shape)
                vertex_blocks.append(vertices)
                influence_blocks.append(influence)
                if attributes.NORMAL is not None:
                    normals[position] = attributes.NORMAL
                count += len(vertices)
            offset = offset_of[position]
            n_vertices = gltf.accessors[position].count
            if primitive.indices is None:
                faces = np.arange(n_vertices).reshape(-1, 3)
            else:
                faces = document.read_int(primitive.indices).reshape(-1, 3)
            face_blocks.append(faces + offset)
            primitives.append(Primitive(mesh_index, p_index, position, offset))
    if np.isnan(bind).any():
        raise GltfError(f"{document.path}: a joint has no inverse bind matrix")
    influences = np.concatenate(influence_blocks)
    if not (influences.sum(axis=1) > 0).all():
        bad = int(np.flatnonzero(~(influences.sum(axis=1) > 0))[0])
        raise GltfError(
            f"{document.path}: skinned vertex {bad} has no joint weight: every skinned vertex "
            "must weigh on some joint (re-export the skin with normalized weights)"
        )
    return SkinnedMesh(
        np.concatenate(vertex_blocks),
        np.concatenate(face_blocks).astype(np.int64),
        influences,
        joints,
        skins,
        primitives,
        normals,
        bind,
    )


def vertex_normals(vertices: np.ndarray, faces: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """Area-weighted normals summed over each vertex's group (its position's copies)."""
    corner = vertices[faces]
    face_normal = np.cross(corner[:, 1] - corner[:, 0], corner[:, 2] - corner[:, 0])
    count = int(groups.max()) + 1
    corners = groups[faces].ravel()
    summed = np.stack(
        [np.bincount(corners, np.repeat(face_normal[:, a], 3), minlength=count) for a in range(3)],
        axis=1,
    )
    normal = summed[groups]
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    return np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)


# Animation -----------------------------------------------------------------------------------


def animation_times(document: Document, animation: int) -> tuple[float, float]:
    """The first and last key time of an animation."""
    inputs = [document.read(s.input)[:, 0] for s in document.gltf.animations[animation].samplers]
    return min(float(t[0]) for t in inputs), max(float(t[-1]) for t in inputs)


def _sample(document: Document, sampler: pygltflib.AnimationSampler, path: str, t: float):
    times = document.read(sampler.input)[:, 0]
    values = document.read(sampler.output)
    if sampler.interpolation == "CUBICSPLINE":  # (in-tangent, value, out-tangent) per key
        values = values.reshape(len(times), 3, -1)[:, 1]
    values = values.reshape(len(times), -1)
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    k = int(np.searchsorted(times, t, side="right")) - 1
    if sampler.interpolation == "STEP":
        return values[k]
    u = (t - times[k]) / (times[k + 1] - times[k])
    a, b = values[k], values[k + 1]
    if path == "rotation":
        if np.dot(a, b) < 0:
            b = -b
        q = (1 - u) * a + u * b  # nlerp: close to slerp at key spacings of animations
        return q / np.linalg.norm(q)
    return (1 - u) * a + u * b


def posed_locals(document: Document, animation: int | None, t: float) -> np.ndarray:
    """Every node's local matrix at time t of the animation (None: the rest pose)."""
    nodes = document.gltf.nodes
    trs = [
        [
            None if n.translation is None else np.asarray(n.translation, float),
            None if n.rotation is None else np.asarray(n.rotation, float),
            None if n.scale is None else np.asarray(n.scale, float),
        ]
        for n in nodes
    ]
    if animation is not None:
        anim = document.gltf.animations[animation]
        slot = {"translation": 0, "rotation": 1, "scale": 2}
        for channel in anim.channels:
            if channel.target.path in slot and channel.target.node is not None:
                value = _sample(document, anim.samplers[channel.sampler], channel.target.path, t)
                trs[channel.target.node][slot[channel.target.path]] = value
    local = np.empty((len(nodes), 4, 4))
    for i, node in enumerate(nodes):
        if node.matrix is not None:
            local[i] = local_matrix(node)
        else:
            local[i] = trs_matrix(*trs[i])
    return local


def pose(document: Document, mesh: SkinnedMesh, animation: int | None, t: float):
    """Linear blend skinning of `mesh` at time t: (vertices, joint world positions)."""
    world = document.world_matrices(posed_locals(document, animation, t))
    joint_world = world[mesh.joints]
    skinning = joint_world @ np.linalg.inv(mesh.bind)
    homogeneous = np.c_[mesh.vertices, np.ones(len(mesh.vertices))]
    per_joint = np.einsum("jab,nb->jna", skinning[:, :3, :], homogeneous)
    posed = np.einsum(
        "nj,jna->na", mesh.influences / mesh.influences.sum(1, keepdims=True), per_joint
    )
    return posed, joint_world[:, :3, 3]
