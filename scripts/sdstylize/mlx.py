"""Run a saved MeshLab filter script (.mlx) on a mesh, the SD filter included.

MeshLab's "Filters > Show current filter script > Save Script" and pymeshlab's
`save_filter_script` write these scripts. The SD plugin is loaded before the script is read,
because pymeshlab resolves the script's filter names when it loads it. Paths inside the
script (the SD filter's skeleton_file) are used as written: a relative one is relative to the
current directory.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from . import load, meshio


class ScriptError(RuntimeError):
    """The script could not be read or one of its filters failed; the message says which."""


def run_script(
    script: str | os.PathLike[str],
    source: str | os.PathLike[str],
    out: str | os.PathLike[str],
) -> tuple[list[Path], dict[str, float], list[str]]:
    """Apply `script` to the mesh `source` and write the result to `out` atomically.

    Returns the files written, the timings and what could not be written (`save_mesh`). The
    output keeps the optional attributes the input had (colours, texture coordinates), as far
    as the format holds them.
    """
    script, source, out = Path(script), Path(source), Path(out)
    meshio.check_writable_suffix(out)
    if meshio.same_file(source, out):
        raise meshio.MeshIOError(f"refusing to overwrite the input {out}: choose another path")
    if not script.is_file():  # pymeshlab only prints "Failure in opening Script" and goes on
        raise ScriptError(f"filter script {script} does not exist")
    load()
    start = time.perf_counter()
    meshes = meshio.load_mesh(source)
    attributes = meshio.attributes_of(meshes.current_mesh())
    timings = {"load": time.perf_counter() - start}
    with meshio.refusals_as(
        lambda e: ScriptError(f"cannot read the filter script {script}: {meshio.one_line(e)}")
    ):
        meshes.load_filter_script(str(script))
    apply_start = time.perf_counter()
    with meshio.refusals_as(lambda e: ScriptError(f"{script}: {meshio.one_line(e)}")):
        meshes.apply_filter_script()
    timings["script"] = time.perf_counter() - apply_start
    save_start = time.perf_counter()
    warnings: list[str] = []
    written = meshio.save_mesh(meshes, out, attributes, warnings=warnings)
    timings["save"] = time.perf_counter() - save_start
    return written, timings, warnings
