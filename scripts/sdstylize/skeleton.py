"""Skeleton files: where a mesh's skeleton is found, and what the layer reads from it.

Until automatic skeleton embedding lands in the filter, every mesh needs a skeleton file in
the "sdstylize-skeleton" JSON format. The convention is ``<mesh stem>.skeleton.json`` next to
the mesh; an explicit path overrides it. `find_skeleton` is the one place that decides, so that
"no skeleton given" can later mean "embed one automatically" without changing any caller.

The filter reads and checks the file (its format, its template's joints, its fit to the mesh,
zero-length bones) and refuses a bad one with a message naming the joint or bone, which the
layer raises as sdstylize.FilterError. The layer reads only the template's name (to pass it
on) and the joint positions (to orient the pictures' camera), as far as the file holds them.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

SUFFIX = ".skeleton.json"


class SkeletonError(ValueError):
    """No skeleton file for a mesh; the message says where it was looked for."""


@dataclass(frozen=True)
class SkeletonFile:
    """A skeleton file and its template's name (the filter reads and checks the rest)."""

    path: Path
    template: str | None
    """The file's "template", or None when it has none the layer can read (the filter then
    refuses the file, saying why)."""

    def joints(self) -> dict[str, NDArray[np.float64]]:
        """The joint positions by name, for a file the filter has accepted (pictures)."""
        document = json.loads(self.path.read_text())
        return {name: np.asarray(p, dtype=np.float64) for name, p in document["joints"].items()}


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
    """The skeleton file at `path` and its template's name. A file that cannot be read, or
    has no template, is left for the filter to refuse with the reason."""
    path = Path(path)
    try:
        document: Any = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError):
        document = None
    template = document.get("template") if isinstance(document, dict) else None
    return SkeletonFile(path.resolve(), template if isinstance(template, str) else None)
