"""Skeletons: where a mesh's skeleton comes from, and the skeleton a conversion used.

A mesh's skeleton is a file in the "sdstylize-skeleton" JSON format, or none: then the filter
embeds its biped or quadruped template into the mesh itself, keeping the joints that hints (a
MeshLab picked-points file) pin. The convention is ``<mesh stem>.skeleton.json`` beside the mesh
(or in a skeleton folder); an explicit path overrides it. `find_skeleton` is the one place that
decides between a file and the automatic skeleton.

The filter reads and checks skeleton and hints files and refuses a bad one with a message naming
the joint or bone (raised as sdstylize.FilterError), so the layer does not read them. What the
layer knows of a skeleton it learns from the filter: every run has the filter save the skeleton
it used (`save_skeleton_file`), embedded or given, and reads it back as a `Skeleton`, to orient
and draw the pictures and to write it beside the output for the user to fix and reuse.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

SUFFIX = ".skeleton.json"
Template = Literal["biped", "quadruped"]


class SkeletonError(ValueError):
    """The skeleton sources contradict each other; the message says which to drop."""


def _with_sides(
    central: dict[str, tuple[str, str]], sided: dict[str, tuple[str, str]]
) -> dict[str, tuple[str, str]]:
    """Expand the "{s}" placeholders of the sided bones into their l_* and r_* copies."""
    bones = dict(central)
    for side in "lr":
        for name, (parent, child) in sided.items():
            bones[f"{side}_{name}"] = (parent.format(s=side), child.format(s=side))
    return bones


BIPED_BONES = _with_sides(
    {
        "spine_lower": ("pelvis", "spine"),
        "spine_upper": ("spine", "neck"),
        "neck": ("neck", "head"),
        "head": ("head", "head_top"),
    },
    {
        "clavicle": ("neck", "{s}_shoulder"),
        "upper_arm": ("{s}_shoulder", "{s}_elbow"),
        "forearm": ("{s}_elbow", "{s}_wrist"),
        "hand": ("{s}_wrist", "{s}_hand"),
        "hip": ("pelvis", "{s}_hip"),
        "thigh": ("{s}_hip", "{s}_knee"),
        "shin": ("{s}_knee", "{s}_ankle"),
        "foot": ("{s}_ankle", "{s}_toe"),
    },
)
QUADRUPED_BONES = _with_sides(
    {
        "spine_lower": ("pelvis", "spine"),
        "spine_upper": ("spine", "chest"),
        "neck": ("chest", "head"),
        "head": ("head", "snout"),
        "tail": ("pelvis", "tail_tip"),
    },
    {
        "scapula": ("chest", "{s}_shoulder"),
        "upper_arm": ("{s}_shoulder", "{s}_elbow"),
        "forearm": ("{s}_elbow", "{s}_wrist"),
        "front_foot": ("{s}_wrist", "{s}_front_paw"),
        "hip": ("pelvis", "{s}_hip"),
        "thigh": ("{s}_hip", "{s}_knee"),
        "shin": ("{s}_knee", "{s}_ankle"),
        "hind_foot": ("{s}_ankle", "{s}_hind_paw"),
    },
)
BONES: dict[Template, dict[str, tuple[str, str]]] = {
    "biped": BIPED_BONES,
    "quadruped": QUADRUPED_BONES,
}
"""The filter's templates: bone name -> (parent joint, child joint), parents before children
(the procedural characters are built on them; the pictures draw them)."""


@dataclass(frozen=True)
class SkeletonSource:
    """Where a mesh's skeleton comes from: its `file`, or (file None) the filter's automatic
    embedding, with the joints named in `hints` pinned where the hints put them."""

    file: Path | None = None
    hints: Path | None = None

    @property
    def embedded(self) -> bool:
        return self.file is None

    def describe(self) -> str:
        if self.file is not None:
            return f"the skeleton file {self.file}"
        return "embedded automatically" + (f" with the hints {self.hints}" if self.hints else "")


@dataclass(frozen=True)
class Skeleton:
    """A skeleton as the filter saved it (a valid skeleton file): its template and joints."""

    template: Template
    joints: dict[str, NDArray[np.float64]]
    text: str
    """The file the filter wrote, verbatim: what `Result.save_skeleton` writes."""

    @classmethod
    def parse(cls, text: str) -> Skeleton:
        document = json.loads(text)
        joints = {name: np.asarray(p, dtype=np.float64) for name, p in document["joints"].items()}
        return cls(document["template"], joints, text)

    def drawable(self) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """The joints (J, 3) and the bones as joint-index pairs (B, 2), for the renderer."""
        names = list(self.joints)
        bones = [(names.index(a), names.index(b)) for a, b in BONES[self.template].values()]
        return np.array([self.joints[n] for n in names]), np.array(bones, dtype=np.int64)


def find_skeleton(
    mesh_path: str | os.PathLike[str] | None,
    skeleton: str | os.PathLike[str] | None = None,
    search_dirs: tuple[Path, ...] = (),
    hints: str | os.PathLike[str] | None = None,
) -> SkeletonSource:
    """The skeleton of a mesh: `skeleton` if given, else ``<stem>.skeleton.json`` beside the
    mesh or in one of `search_dirs`, else the automatic one (pinned by `hints`, if given).

    Hints only make sense for the automatic skeleton (the filter would ignore them next to a
    file), so hints with a skeleton file, given or found, raise SkeletonError rather than
    leave one of them unused.
    """
    hints_path = None if hints is None else Path(hints).resolve()
    if skeleton is not None:
        if hints_path is not None:
            raise SkeletonError(
                f"the skeleton hints {hints_path} are for the automatic skeleton, and the "
                f"skeleton file {skeleton} gives the whole skeleton: give only one of them"
            )
        return SkeletonSource(file=Path(skeleton).resolve())
    if mesh_path is None:
        return SkeletonSource(hints=hints_path)
    mesh_path = Path(mesh_path)
    candidates = [mesh_path.with_name(mesh_path.stem + SUFFIX)]
    candidates += [Path(d) / (mesh_path.stem + SUFFIX) for d in search_dirs]
    for candidate in candidates:
        if candidate.is_file():
            if hints_path is not None:
                raise SkeletonError(
                    f"the skeleton hints {hints_path} are for the automatic skeleton, but "
                    f"{mesh_path} has the skeleton file {candidate}: move or rename that file "
                    "to embed the skeleton with the hints, or leave the hints out to use it"
                )
            return SkeletonSource(file=candidate.resolve())
    return SkeletonSource(hints=hints_path)
