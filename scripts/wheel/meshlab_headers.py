"""Copy the MeshLab 2025.07 headers the plugin includes into plugin/meshlab-sdk, for the sdist.

An sdist then builds with no MeshLab source tree around (plugin/cmake/meshlab_sdk.cmake looks
there). The headers are those the compiler read for the plugin in the set-up's build
(ninja's dependency log of build/plugin), taken from the MeshLab tree that build used, with
MeshLab's license beside them.

    python scripts/wheel/meshlab_headers.py [--build build/plugin] [--out plugin/meshlab-sdk]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def cached_source_dir(build: Path) -> Path:
    """The MESHLAB_SOURCE_DIR the build was configured with."""
    cache = (build / "CMakeCache.txt").read_text()
    match = re.search(r"^MESHLAB_SOURCE_DIR:PATH=(.+)$", cache, re.MULTILINE)
    if not match:
        sys.exit(f"{build} was not configured with a MeshLab source tree: run `make setup`")
    return Path(match.group(1)).resolve()


def plugin_headers(build: Path, meshlab: Path) -> list[Path]:
    """The files under `meshlab` that the plugin's objects were compiled from."""
    objects = sorted(
        str(o.relative_to(build))
        for o in (build / "meshlab" / "CMakeFiles" / "filter_sd_stylization.dir").rglob("*.o")
    )
    if not objects:
        sys.exit(f"the plugin is not built in {build}: run `make setup`")
    deps = subprocess.run(
        ["ninja", "-C", str(build), "-t", "deps", *objects],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    used = {(build / line.strip()).resolve() for line in deps.splitlines() if line.startswith(" ")}
    return sorted(path for path in used if path.is_relative_to(meshlab))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--build", type=Path, default=REPO / "build" / "plugin")
    parser.add_argument("--out", type=Path, default=REPO / "plugin" / "meshlab-sdk")
    args = parser.parse_args()
    meshlab = cached_source_dir(args.build)
    headers = plugin_headers(args.build, meshlab)
    shutil.rmtree(args.out, ignore_errors=True)
    for header in headers:
        target = args.out / header.relative_to(meshlab)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(header, target)
    shutil.copy2(meshlab / "LICENSE.txt", args.out / "LICENSE.txt")
    (args.out / "README").write_text(
        "Headers of MeshLab 2025.07 (GPL-3.0, LICENSE.txt) that the SD Stylization plugin\n"
        f"includes, copied from {meshlab.name} by scripts/wheel/meshlab_headers.py.\n"
    )
    size = sum(h.stat().st_size for h in headers)
    print(f"{len(headers)} headers ({size / 1e6:.1f} MB) in {args.out}")


if __name__ == "__main__":
    main()
