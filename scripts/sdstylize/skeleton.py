"""Skeleton files: where a mesh's skeleton is found, its template, and the body's axes.

Until automatic skeleton embedding lands in the filter, every mesh needs a skeleton file in
the "sdstylize-skeleton" JSON format. The convention is ``<mesh stem>.skeleton.json`` next to
the mesh; an explicit path overrides it. `find_skeleton` is the one place that decides, so that
"no skeleton given" can later mean "embed one automatically" without changing any caller.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .params import TEMPLATES, Template

SUFFIX = ".skeleton.json"

# The filter's templates (plugin/core/src/skeleton.cpp), mirrored so that a bad skeleton is
# refused here with the filter's own words: a refusal inside pymeshlab corrupts the process
# (see sdstylize.meshio.pymeshlab_state).
_CENTRAL: dict[str, tuple[tuple[str, str], ...]] = {
    "biped": (("pelvis", "spine"), ("spine", "neck"), ("neck", "head"), ("head", "head_top")),
    "quadruped": (
        ("pelvis", "spine"),
        ("spine", "chest"),
        ("chest", "head"),
        ("head", "snout"),
        ("pelvis", "tail_tip"),
    ),
}
# Left bones; "*" is the side ("l_" or "r_").
_SIDED: dict[str, tuple[tuple[str, str], ...]] = {
    "biped": (
        ("neck", "*shoulder"),
        ("*shoulder", "*elbow"),
        ("*elbow", "*wrist"),
        ("*wrist", "*hand"),
        ("pelvis", "*hip"),
        ("*hip", "*knee"),
        ("*knee", "*ankle"),
        ("*ankle", "*toe"),
    ),
    "quadruped": (
        ("chest", "*shoulder"),
        ("*shoulder", "*elbow"),
        ("*elbow", "*wrist"),
        ("*wrist", "*front_paw"),
        ("pelvis", "*hip"),
        ("*hip", "*knee"),
        ("*knee", "*ankle"),
        ("*ankle", "*hind_paw"),
    ),
}
BONES: dict[str, tuple[tuple[str, str], ...]] = {
    template: (
        *_CENTRAL[template],
        *(
            (a.replace("*", f"{side}_"), b.replace("*", f"{side}_"))
            for side in "lr"
            for a, b in _SIDED[template]
        ),
    )
    for template in _CENTRAL
}
"""Each template's bones as (parent joint, child joint)."""
JOINTS: dict[str, frozenset[str]] = {
    template: frozenset(joint for bone in bones for joint in bone)
    for template, bones in BONES.items()
}
"""Each template's joints: every one must be in a skeleton file, and no other."""
_KEYS = frozenset({"format", "version", "template", "joints", "comment"})


class SkeletonError(ValueError):
    """No usable skeleton file for a mesh; the message says where it was looked for."""


@dataclass(frozen=True)
class SkeletonFile:
    """A skeleton file and what the automation layer needs from it (the filter reads the rest)."""

    path: Path
    template: Template
    joints: dict[str, NDArray[np.float64]]

    def check_fits(self, vertices: NDArray[np.float64]) -> None:
        """Refuse, as the filter would, a skeleton that belongs to another mesh: a joint more
        than a quarter of the bounding-box diagonal outside the box, or a zero-length bone."""
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        diagonal = float(np.linalg.norm(high - low))
        for name, p in self.joints.items():
            outside = float(np.linalg.norm(p - np.clip(p, low, high)))
            if outside > 0.25 * diagonal:
                raise SkeletonError(
                    f"skeleton {self.path}: joint {name!r} at {np.round(p, 6).tolist()} lies far "
                    f"outside the mesh (bounding box diagonal {diagonal:.6g}): the skeleton "
                    "belongs to another mesh, or uses other units or axes"
                )
        for a, b in BONES[self.template]:
            if not np.linalg.norm(self.joints[a] - self.joints[b]) > 1e-9 * diagonal:
                raise SkeletonError(
                    f"skeleton {self.path}: the bone from {a!r} to {b!r} has zero length "
                    "(the joints coincide)"
                )

    def axes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(up, lateral) unit vectors, exactly as the filter's body_axes computes them.

        The filter measures the height along `up` and the body width along `lateral` (from
        the character's right to its left); using the same axes makes our measurements of an
        output mesh agree with the filter's.
        """
        j = self.joints
        if self.template == "quadruped":
            paws = ("l_front_paw", "r_front_paw", "l_hind_paw", "r_hind_paw")
            feet = np.mean([j[name] for name in paws], axis=0)
            top = 0.5 * (j["pelvis"] + j["chest"])
            lateral = j["l_shoulder"] - j["r_shoulder"] + j["l_hip"] - j["r_hip"]
        else:
            feet = 0.5 * (j["l_ankle"] + j["r_ankle"])
            top = j["head_top"]
            lateral = j["l_shoulder"] - j["r_shoulder"]
        up = (top - feet) / np.linalg.norm(top - feet)
        lateral = lateral - lateral.dot(up) * up
        return up, lateral / np.linalg.norm(lateral)

    def view_axes(self) -> tuple[str, str]:
        """The renderer's (up, front) axis names: the body's axes snapped to +-X/Y/Z.

        The character faces lateral x up (its left hand x its up is its front, for a
        right-handed frame), so pictures show the face in "front" views whichever way the
        model was authored (the armadillo faces -Z, the procedural characters +Z).
        """
        up, lateral = self.axes()
        up_name = _snap(up)
        front = np.cross(lateral, up)
        front[_index(up_name)] = 0.0  # the front is never the up axis
        return up_name, _snap(front)


def _index(name: str) -> int:
    return "XYZ".index(name[1])


def _snap(vector: NDArray[np.float64]) -> str:
    k = int(np.argmax(np.abs(vector)))
    return ("+" if vector[k] >= 0 else "-") + "XYZ"[k]


def find_skeleton(
    mesh_path: str | os.PathLike[str] | None,
    skeleton: str | os.PathLike[str] | None = None,
    search_dirs: tuple[Path, ...] = (),
) -> SkeletonFile:
    """The skeleton of a mesh: `skeleton` if given, else ``<stem>.skeleton.json`` beside the
    mesh or in one of `search_dirs`.

    Raises SkeletonError when there is none. (When the filter can embed a skeleton itself,
    this is where "none found" will turn into "automatic".)
    """
    if skeleton is not None:
        return read_skeleton(skeleton)
    if mesh_path is None:
        raise SkeletonError(
            "no skeleton for an in-memory mesh: pass skeleton=PATH (a .skeleton.json file); "
            "automatic skeleton embedding is not available yet"
        )
    mesh_path = Path(mesh_path)
    candidates = [mesh_path.with_name(mesh_path.stem + SUFFIX)]
    candidates += [Path(d) / (mesh_path.stem + SUFFIX) for d in search_dirs]
    for candidate in candidates:
        if candidate.is_file():
            return read_skeleton(candidate)
    raise SkeletonError(
        f"no skeleton for {mesh_path}: looked for {', '.join(map(str, candidates))}; put the "
        f"character's skeleton there or pass it explicitly (--skeleton FILE); automatic "
        "skeleton embedding is not available yet"
    )


def read_skeleton(path: str | os.PathLike[str]) -> SkeletonFile:
    """Read the parts of a skeleton file that this layer uses; the filter validates the rest."""
    path = Path(path)
    try:
        document = json.loads(path.read_text())
    except FileNotFoundError:
        raise SkeletonError(f"skeleton file {path} does not exist") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise SkeletonError(f"skeleton file {path} is not readable JSON: {error}") from None
    unknown = sorted(set(document) - _KEYS) if isinstance(document, dict) else []
    if unknown:
        raise SkeletonError(
            f'skeleton file {path}: unknown key "{unknown[0]}" (expected format, version, '
            "template, joints, comment)"
        )
    if not isinstance(document, dict) or document.get("format") != "sdstylize-skeleton":
        raise SkeletonError(
            f'skeleton file {path}: "format" must be "sdstylize-skeleton" (is it a skeleton file?)'
        )
    template = document.get("template")
    if template not in TEMPLATES:
        raise SkeletonError(
            f'skeleton file {path}: "template" must be one of {", ".join(TEMPLATES)}, '
            f"not {template!r}"
        )
    raw = document.get("joints")
    if not isinstance(raw, dict):
        raise SkeletonError(f'skeleton file {path}: "joints" must map joint names to [x, y, z]')
    if document.get("version") != 1:
        raise SkeletonError(f'skeleton file {path}: "version" must be 1')
    joints = {}
    for name, value in raw.items():
        if name not in JOINTS[template]:
            raise SkeletonError(
                f'skeleton file {path}: unknown joint "{name}" for the {template} template'
            )
        numbers = value if isinstance(value, list) else []
        if len(numbers) != 3 or not all(
            isinstance(c, (int, float)) and not isinstance(c, bool) for c in numbers
        ):
            raise SkeletonError(
                f'skeleton file {path}: joint "{name}" must be an array of three numbers'
            )
        joints[name] = np.asarray(numbers, dtype=np.float64)
        if not np.isfinite(joints[name]).all():
            raise SkeletonError(f'skeleton file {path}: joint "{name}" is not finite')
    missing = sorted(name for name in JOINTS[template] if name not in joints)
    if missing:
        raise SkeletonError(
            f'skeleton file {path}: joint "{missing[0]}" of the {template} template is missing'
        )
    return SkeletonFile(path.resolve(), template, joints)
