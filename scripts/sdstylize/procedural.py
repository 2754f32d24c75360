"""Procedural test characters: the ground truth of the stylizer's tests and demo.

A character is a union of spheres and capsules whose signed distance fields are blended by a
local smooth minimum, so that joints get soft creases while limb shafts keep their exact radius.
The field is meshed into a closed, 2-manifold, exactly mirror-symmetric triangle mesh, and the
skeleton the primitives were laid on is kept alongside as exact ground truth.

Conventions: Y up, the character faces +Z, its left side is at +X and it stands on y = 0.

    python -m sdstylize.procedural OUTDIR   # writes the STANDARD characters
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Literal

import numpy as np
import scipy.sparse as sp
from skimage.measure import marching_cubes

from .skeleton import BONES, Template

ArmPose = Literal["T", "A", "down"]

# Width of the smooth union: two fields are blended only where they differ by less than this,
# so a limb's surface keeps its capsule radius wherever it is farther than BLEND from the rest.
BLEND = 0.03
# Grid spacing of the rough pass that measures the surface area.
_AREA_SPACING = 0.03
# Marching cubes puts a vertex on each grid edge the surface crosses: 1.5 per h^2 of surface
# in theory (the mean of |nx|+|ny|+|nz|), 1.43 as measured on these characters. The spacing h
# that meets a vertex budget follows from the surface area.
_VERTICES_PER_CELL_AREA = 1.43
# Marching cubes loses a limb thinner than this many grid spacings (or splits it).
_MIN_RADIUS_IN_SPACINGS = 1.2
# Uniform-Laplacian relaxation steps, each followed by a projection back onto the surface.
_RELAX_STEPS = 8
_RELAX_RATE = 0.5
_MIRROR = np.array([-1.0, 1.0, 1.0])


@dataclass(frozen=True, eq=False)
class Character:
    """A generated character: its mesh, its exact skeleton and the truth the tests compare to.

    `limb_radius` maps each bone whose capsule surfaces untouched by any blend around the
    bone's midpoint to that capsule's radius, which is then the mesh's exact cross-section
    radius there. Bones whose middle is buried in the body or blended into a neighbour are
    left out. `head_center` and `head_radius` give the head's sphere (the skull of a quadruped).
    """

    template: Template
    vertices: np.ndarray
    faces: np.ndarray
    joints: dict[str, np.ndarray]
    limb_radius: dict[str, float]
    head_center: np.ndarray
    head_radius: float
    height: float

    @property
    def bones(self) -> dict[str, tuple[str, str]]:
        """Bone name -> (parent joint, child joint) of this character's template."""
        return BONES[self.template]

    def skeleton_json(self) -> dict[str, Any]:
        """The skeleton in the project's "sdstylize-skeleton" exchange format."""
        return {
            "format": "sdstylize-skeleton",
            "version": 1,
            "template": self.template,
            "joints": {name: position.tolist() for name, position in self.joints.items()},
        }

    def truth_json(self) -> dict[str, Any]:
        """The construction metadata that the stylizer's tests measure their outputs against."""
        return {
            "format": "sdstylize-truth",
            "version": 1,
            "template": self.template,
            "height": self.height,
            "head_center": self.head_center.tolist(),
            "head_radius": self.head_radius,
            "limb_radius": self.limb_radius,
            "bones": {name: list(ends) for name, ends in self.bones.items()},
        }

    def save(self, directory: str | os.PathLike[str], name: str) -> None:
        """Write <name>.ply, <name>.skeleton.json and <name>.truth.json into `directory`.

        Each file is replaced atomically, so a reader never sees a half-written file. The PLY
        stores doubles, so that the mesh's exact symmetry survives the round trip.
        """
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        _write_atomic(directory / f"{name}.ply", _ply_bytes(self.vertices, self.faces))
        for kind, document in (("skeleton", self.skeleton_json()), ("truth", self.truth_json())):
            text = json.dumps(document, indent=2) + "\n"
            _write_atomic(directory / f"{name}.{kind}.json", text.encode())


def mirror_map(vertices: np.ndarray) -> np.ndarray:
    """Index of each vertex's mirror image under x -> -x, for an exactly symmetric vertex set.

    Raises ValueError when a vertex has no bit-exact mirror image or positions repeat, since
    then no such permutation exists, or it is ambiguous.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    mirrored = vertices * _MIRROR
    order = np.lexsort(vertices.T[::-1])
    mirrored_order = np.lexsort(mirrored.T[::-1])
    ranked = vertices[order]
    if np.any(np.all(ranked[1:] == ranked[:-1], axis=1)):
        raise ValueError("vertex positions repeat: the mirror map is ambiguous")
    if not np.array_equal(ranked, mirrored[mirrored_order]):
        raise ValueError("the vertices are not exactly mirror-symmetric about x = 0")
    mirror = np.empty(len(vertices), dtype=np.int64)
    mirror[mirrored_order] = order
    return mirror


def humanoid(
    arms: ArmPose = "A",
    leg_length: float = 1.0,
    head_scale: float = 1.0,
    neck_length: float = 1.0,
    target_vertices: int = 8000,
) -> Character:
    """A biped about 1.8 tall, arms in a T, in an A (45 degrees down) or hanging (70 degrees).

    The factors, each within [0.5, 2], scale the legs, the head's radius and the neck.
    """
    arm_drop = {"T": 0.0, "A": 45.0, "down": 70.0}
    if arms not in arm_drop:
        raise ValueError(f"arms must be one of {sorted(arm_drop)}, not {arms!r}")
    _check_factors(leg_length=leg_length, head_scale=head_scale, neck_length=neck_length)
    design = _Design(
        "biped",
        radius={
            "spine_lower": 0.12,
            "spine_upper": 0.05,  # inside the chest but for its top, the base of the neck
            "neck": 0.055,
            "l_clavicle": 0.045,
            "l_upper_arm": 0.045,
            "l_forearm": 0.037,
            "l_hand": 0.042,
            "l_hip": 0.09,
            "l_thigh": 0.07,
            "l_shin": 0.055,
            "l_foot": 0.04,
        },
        head_radius=0.115 * head_scale,
    )
    # The ankle is one shin radius up, so that the heel (the shin's end sphere) meets the floor.
    ankle_y = design.radius["l_shin"]
    hip_y = ankle_y + 0.84 * leg_length
    neck_y = hip_y + 0.555
    design.place(
        pelvis=(0.0, hip_y, 0.0),
        spine=(0.0, hip_y + 0.275, 0.0),
        neck=(0.0, neck_y, 0.0),
        head=(0.0, neck_y + 0.14 * neck_length, 0.0),
        l_shoulder=(0.22, neck_y - 0.03, 0.0),
        l_hip=(0.095, hip_y, 0.0),
        l_knee=(0.095, ankle_y + 0.42 * leg_length, 0.015),
        l_ankle=(0.095, ankle_y, 0.0),
        l_toe=(0.095, design.radius["l_foot"], 0.15),
    )
    joints = design.joints
    # The head joint is at chin level, just inside the bottom of the head's sphere.
    design.head_center = joints["head"] + (0.0, 0.85 * design.head_radius, 0.0)
    joints["head_top"] = design.head_center + (0.0, 0.95 * design.head_radius, 0.0)
    drop = np.radians(arm_drop[arms])
    upper_arm = np.array([np.cos(drop), -np.sin(drop), 0.0])
    # A slight forward bend at the elbow keeps the forearm off the upper arm's axis.
    forearm = upper_arm + (0.0, 0.0, 0.15)
    forearm /= np.linalg.norm(forearm)
    joints["l_elbow"] = joints["l_shoulder"] + 0.29 * upper_arm
    joints["l_wrist"] = joints["l_elbow"] + 0.25 * forearm
    joints["l_hand"] = joints["l_wrist"] + 0.11 * forearm
    # The chest tucks under the clavicles but stays a blend width away from the shoulder balls
    # and the hanging arms: a narrow contact there would leave a tunnel under each clavicle.
    chest_y = neck_y - 0.14
    design.central.append(_Capsule((-0.045, chest_y, 0.0), (0.045, chest_y, 0.0), 0.125))
    design.sided.append(_Capsule(joints["l_shoulder"], joints["l_shoulder"], 0.05))
    return design.build(target_vertices)


def quadruped(
    neck_length: float = 1.0,
    leg_length: float = 1.0,
    tail: bool = True,
    target_vertices: int = 8000,
    head_hung: bool = False,
) -> Character:
    """A dog-like quadruped about 1.5 long and 0.9 tall, with droopy ears.

    The factors, each within [0.5, 2], scale the neck and the legs. Without a tail it still
    gets a short stub, so that every joint of the template exists. A hung head (a grazing
    animal's, a rhino's) hangs forward and down from the chest, with a muzzle 1.6 times as
    long.
    """
    _check_factors(neck_length=neck_length, leg_length=leg_length)
    design = _Design(
        "quadruped",
        radius={
            "spine_lower": 0.15,
            "spine_upper": 0.165,
            "neck": 0.075,
            "tail": 0.035 if tail else 0.045,
            "l_upper_arm": 0.055,
            "l_forearm": 0.042,
            "l_front_foot": 0.04,
            "l_thigh": 0.07,
            "l_shin": 0.048,
            "l_hind_foot": 0.04,
        },
        head_radius=0.11,
    )
    # The paws lie flat at one foot radius up, so that their soles meet the floor.
    paw_y = design.radius["l_front_foot"]
    wrist_y = paw_y + 0.07 * leg_length
    back_y = wrist_y + 0.42 * leg_length
    design.place(
        pelvis=(0.0, back_y, -0.35),
        spine=(0.0, back_y + 0.02, 0.0),
        chest=(0.0, back_y, 0.35),
        l_shoulder=(0.12, back_y, 0.35),
        l_elbow=(0.12, wrist_y + 0.2 * leg_length, 0.3),
        l_wrist=(0.12, wrist_y, 0.33),
        l_front_paw=(0.12, paw_y, 0.42),
        l_hip=(0.12, back_y, -0.35),
        l_knee=(0.12, back_y - 0.2 * leg_length, -0.27),
        l_ankle=(0.12, paw_y + 0.13 * leg_length, -0.4),
        l_hind_paw=(0.12, paw_y, -0.32),
    )
    joints = design.joints
    neck = (0.0, -0.3, 0.2) if head_hung else (0.0, 0.2, 0.14)
    joints["head"] = joints["chest"] + neck_length * np.array(neck)
    joints["tail_tip"] = joints["pelvis"] + ((0.0, 0.2, -0.3) if tail else (0.0, 0.04, -0.17))
    skull = design.head_center = joints["head"] + (0.0, 0.03, 0.07)
    joints["snout"] = skull + np.array([0.0, -0.03, 0.2]) * (1.6 if head_hung else 1.0)
    # The muzzle runs from inside the skull to the nose; the ears hang down its sides.
    design.central.append(_Capsule(skull + (0.0, -0.02, 0.05), joints["snout"], 0.05))
    design.sided.append(_Capsule(skull + (0.07, 0.06, -0.02), skull + (0.11, -0.03, -0.03), 0.035))
    return design.build(target_vertices)


STANDARD: dict[str, partial[Character]] = {
    "humanoid_A": partial(humanoid, arms="A"),
    "humanoid_T": partial(humanoid, arms="T"),
    "humanoid_down": partial(humanoid, arms="down"),
    "humanoid_longlegs": partial(humanoid, arms="A", leg_length=1.3),
    "quadruped": partial(quadruped),
    "quadruped_longneck": partial(quadruped, neck_length=1.6),
}
"""The characters that the CLI writes, by file name."""


def _check_factors(**factors: float) -> None:
    for name, value in factors.items():
        if not 0.5 <= value <= 2.0:
            raise ValueError(f"{name} must be within [0.5, 2], not {value}")


@dataclass(frozen=True)
class _Capsule:
    """The points within `radius` of the segment a-b (a sphere when a == b)."""

    a: np.ndarray
    b: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "a", np.asarray(self.a, dtype=np.float64))
        object.__setattr__(self, "b", np.asarray(self.b, dtype=np.float64))

    def mirrored(self) -> _Capsule:
        return _Capsule(self.a * _MIRROR, self.b * _MIRROR, self.radius)

    def distance(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Signed distance at the points of broadcastable coordinate arrays."""
        ba = self.b - self.a
        x, y, z = x - self.a[0], y - self.a[1], z - self.a[2]
        length2 = ba @ ba
        if length2 > 0.0:
            t = np.clip((x * ba[0] + y * ba[1] + z * ba[2]) / length2, 0.0, 1.0)
            x, y, z = x - t * ba[0], y - t * ba[1], z - t * ba[2]
        return np.sqrt(x * x + y * y + z * z) - self.radius


def _field(capsules: list[_Capsule], x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Smooth union of the capsules: exactly their minimum wherever two differ by >= BLEND."""
    union = capsules[0].distance(x, y, z)
    for capsule in capsules[1:]:
        d = capsule.distance(x, y, z)
        overlap = np.maximum(BLEND - np.abs(union - d), 0.0)
        union = np.minimum(union, d) - overlap * overlap / (4.0 * BLEND)
    return union


@dataclass
class _Design:
    """The left half and the middle of a character, as its template builder lays them out.

    `radius` gives the capsule swept along each central or left bone that has one (the others
    lie inside the body); `central` and `sided` (left side only) are the other primitives.
    """

    template: Template
    radius: dict[str, float]
    head_radius: float
    head_center: np.ndarray = field(default_factory=lambda: np.zeros(3))
    joints: dict[str, np.ndarray] = field(default_factory=dict)
    central: list[_Capsule] = field(default_factory=list)
    sided: list[_Capsule] = field(default_factory=list)

    def place(self, **joints: tuple[float, float, float]) -> None:
        self.joints |= {name: np.array(position) for name, position in joints.items()}

    def build(self, target_vertices: int) -> Character:
        """Mirror the design, mesh it and find the limbs that keep their radius."""
        bones = BONES[self.template]
        half = self.joints | {
            "r" + name[1:]: p * _MIRROR for name, p in self.joints.items() if name[:2] == "l_"
        }
        joints = {name: half[name] for ends in bones.values() for name in ends}
        radius = self.radius | {
            "r" + name[1:]: r for name, r in self.radius.items() if name[:2] == "l_"
        }
        limbs = {bone: _Capsule(*(joints[j] for j in bones[bone]), r) for bone, r in radius.items()}
        capsules = [
            _Capsule(self.head_center, self.head_center, self.head_radius),
            *self.central,
            *limbs.values(),
            *self.sided,
            *(capsule.mirrored() for capsule in self.sided),
        ]
        limb_radius = {
            bone: capsule.radius
            for bone, capsule in limbs.items()
            if _midshaft_exposed(capsules, capsule)
        }
        vertices, faces = _mesh(capsules, target_vertices)
        # Blends at the ankles dip a little below the floor as designed: stand on the lowest point.
        lift = np.array([0.0, -vertices[:, 1].min(), 0.0])
        vertices[:, 1] += lift[1]
        return Character(
            template=self.template,
            vertices=vertices,
            faces=faces,
            joints={name: p + lift for name, p in joints.items()},
            limb_radius=limb_radius,
            head_center=self.head_center + lift,
            head_radius=self.head_radius,
            height=float(vertices[:, 1].max()),
        )


def _midshaft_exposed(capsules: list[_Capsule], capsule: _Capsule) -> bool:
    """Whether the ring around the capsule's middle lies exactly on the blended surface."""
    axis = capsule.b - capsule.a
    axis /= np.linalg.norm(axis)
    side = np.cross(axis, (0.0, 0.0, 1.0) if abs(axis[2]) < 0.9 else (1.0, 0.0, 0.0))
    side /= np.linalg.norm(side)
    up = np.cross(axis, side)
    angle = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)[:, None]
    middle = (capsule.a + capsule.b) / 2.0
    ring = middle + capsule.radius * (np.cos(angle) * side + np.sin(angle) * up)
    return bool(np.all(np.abs(_field(capsules, *ring.T)) < 1e-12))


def _mesh(capsules: list[_Capsule], target_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Mesh the zero set of a mirror-symmetric field with about `target_vertices` vertices.

    Only the half x >= 0 is meshed, on a grid with a plane at x = 0, and its mirror image is
    welded to it along that plane: this makes the mesh symmetric bit for bit, which marching
    cubes over the whole grid is not (it may split an ambiguous cell and its mirror alike).
    """
    if target_vertices <= 0:
        raise ValueError(f"target_vertices must be positive, not {target_vertices}")
    half_area = _area(*_half_mesh(capsules, _AREA_SPACING))
    spacing = np.sqrt(_VERTICES_PER_CELL_AREA * 2.0 * half_area / target_vertices)
    thinnest = min(capsule.radius for capsule in capsules)
    if spacing * _MIN_RADIUS_IN_SPACINGS > thinnest:
        needed = int(target_vertices * (spacing * _MIN_RADIUS_IN_SPACINGS / thinnest) ** 2) + 1
        raise ValueError(
            f"target_vertices={target_vertices} cannot resolve a limb of radius {thinnest}: "
            f"ask for at least {needed}"
        )
    half, half_faces = _half_mesh(capsules, spacing)
    seam = half[:, 0] == 0.0
    n_half = len(half)
    image = np.empty(n_half, dtype=np.int64)
    image[seam] = np.flatnonzero(seam)
    image[~seam] = n_half + np.arange(np.count_nonzero(~seam))
    faces = np.vstack([half_faces, image[half_faces][:, ::-1]]).astype(np.int32)

    def whole(half: np.ndarray) -> np.ndarray:
        half[seam, 0] = 0.0
        return np.vstack([half, half[~seam] * _MIRROR])

    # Relaxing towards the neighbours' average evens out marching cubes' slivers; projecting
    # back onto the zero set after each step keeps the vertices on the exact surface (and so
    # the limbs at their radius). Only the half is kept from each step, to stay symmetric.
    vertices = whole(half)
    average = _neighbour_average(faces, len(vertices))
    for _ in range(_RELAX_STEPS):
        vertices += _RELAX_RATE * (average @ vertices - vertices)
        vertices = whole(_project(capsules, vertices[:n_half], spacing))
    return vertices, faces


def _half_mesh(capsules: list[_Capsule], spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Marching cubes of the field over x >= 0, open along the plane x = 0."""
    margin = BLEND + 2.0 * spacing
    low = np.min([np.minimum(c.a, c.b) - c.radius for c in capsules], axis=0) - margin
    high = np.max([np.maximum(c.a, c.b) + c.radius for c in capsules], axis=0) + margin
    low[0] = 0.0
    counts = np.ceil((high - low) / spacing).astype(int) + 1
    axes = [lo + spacing * np.arange(n) for lo, n in zip(low, counts, strict=True)]
    samples = _field(capsules, *np.ix_(*axes))
    # A sample exactly on the surface would make the vertices of its edges coincide.
    samples[np.abs(samples) < 1e-6 * spacing] = 1e-6 * spacing
    vertices, faces, _, _ = marching_cubes(samples, 0.0, spacing=(spacing,) * 3)
    return vertices + low, faces


def _area(vertices: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    return float(np.linalg.norm(np.cross(b - a, c - a), axis=1).sum() / 2.0)


def _neighbour_average(faces: np.ndarray, n_vertices: int) -> sp.csr_array:
    """The operator that maps per-vertex values to the mean over each vertex's neighbours."""
    edges = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    shape = (n_vertices, n_vertices)
    adjacency = sp.coo_array((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=shape)
    adjacency = ((adjacency + adjacency.T) > 0).astype(np.float64).tocsr()
    return sp.diags_array(1.0 / adjacency.sum(axis=1)) @ adjacency


def _project(capsules: list[_Capsule], points: np.ndarray, spacing: float) -> np.ndarray:
    """Newton steps along the field's gradient (by central differences) onto its zero set."""
    step = 1e-4 * spacing
    for _ in range(2):
        gradient = np.column_stack(
            [
                _field(capsules, *(points + offset).T) - _field(capsules, *(points - offset).T)
                for offset in np.eye(3) * step
            ]
        ) / (2.0 * step)
        value = _field(capsules, *points.T)
        points = points - (value / np.einsum("ij,ij->i", gradient, gradient))[:, None] * gradient
    return points


def _ply_bytes(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    """A binary little-endian PLY of the mesh, with double coordinates."""
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(vertices)}\n"
        "property double x\nproperty double y\nproperty double z\n"
        f"element face {len(faces)}\n"
        "property list uchar int vertex_indices\nend_header\n"
    )
    records = np.empty(len(faces), dtype=[("count", "u1"), ("indices", "<i4", (3,))])
    records["count"] = 3
    records["indices"] = faces
    return header.encode() + vertices.astype("<f8").tobytes() + records.tobytes()


def _write_atomic(path: Path, data: bytes) -> None:
    descriptor, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(descriptor, "wb") as file:
            file.write(data)
            # mkstemp makes the file private; the result is data meant to be shared.
            os.fchmod(file.fileno(), 0o644)
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m sdstylize.procedural",
        description="Write the standard procedural test characters (mesh, skeleton, truth).",
    )
    parser.add_argument("outdir", type=Path, help="directory to write the characters into")
    args = parser.parse_args(argv)
    for name, make in STANDARD.items():
        start = time.perf_counter()
        character = make()
        character.save(args.outdir, name)
        print(
            f"{name}: {len(character.vertices)} vertices, {len(character.faces)} faces, "
            f"{time.perf_counter() - start:.2f} s"
        )


if __name__ == "__main__":
    main()
