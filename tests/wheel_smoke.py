"""Smoke test of an installed sdstylize wheel, run by tests/test_wheel.py in a fresh virtual
environment (not collected by pytest). Prints one JSON document of what it saw.

    VENV/bin/python wheel_smoke.py WORKDIR
"""

from __future__ import annotations

import json
import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pymeshlab
import sdstylize
from sdstylize import procedural


class _Messages(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def main() -> None:
    work = Path(sys.argv[1])
    handler = _Messages()
    logging.getLogger("sdstylize").addHandler(handler)
    logging.getLogger("sdstylize").setLevel(logging.INFO)

    plugin = sdstylize.load()
    procedural.humanoid(target_vertices=3000).save(work, "humanoid")
    mesh = str(work / "humanoid.ply")

    filtered = pymeshlab.MeshSet()
    filtered.load_new_mesh(mesh)
    report = filtered.apply_filter(
        sdstylize.FILTER,
        skeleton_file=str(work / "humanoid.skeleton.json"),
        head_proportion=2.0,
    )
    np.save(work / "filtered.npy", filtered.current_mesh().vertex_matrix())

    scripted = pymeshlab.MeshSet()
    scripted.load_new_mesh(mesh)
    before = scripted.current_mesh().vertex_matrix().copy()
    scripted.load_filter_script(str(sdstylize.mlx_path()))
    scripted.apply_filter_script()
    after = scripted.current_mesh().vertex_matrix()

    cli = [str(Path(sys.executable).with_name("sdstylize"))]
    version = subprocess.run([*cli, "--version"], capture_output=True, text=True, check=True)
    run = subprocess.run(
        [*cli, mesh, "-o", str(work / "out" / "humanoid.ply")], capture_output=True, text=True
    )
    mapped = {
        line.split(maxsplit=5)[5]
        for line in Path("/proc/self/maps").read_text().splitlines()
        if len(line.split(maxsplit=5)) == 6 and line.split(maxsplit=5)[5].startswith("/")
    }
    print(
        json.dumps(
            {
                "plugin": str(plugin),
                "package": sdstylize.__file__,
                "log": handler.messages,
                "report": {k: v for k, v in report.items() if isinstance(v, (int, float))},
                "mlx": str(sdstylize.mlx_path()),
                "mlx_vertices": [len(before), len(after)],
                "mlx_displacement": float(np.abs(after - before).max()),
                "version": version.stdout,
                "cli_status": run.returncode,
                "cli_stderr": run.stderr[-2000:],
                "cli_outputs": sorted(p.name for p in (work / "out").iterdir()),
                "mapped_files": sorted(mapped),
            }
        )
    )


if __name__ == "__main__":
    main()
