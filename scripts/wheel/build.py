"""Build the binary wheel: the sdstylize package with the plugin and the libraries it needs.

    python scripts/wheel/build.py [SOURCE] [--out build/dist]

SOURCE is the source tree (default: this one) or an sdist. Two steps:

1. `pip wheel` builds the plugin with CMake (scikit-build-core) into the package, linked to
   the pymeshlab of its build environment, with the relative RPATH $ORIGIN/../../pymeshlab/lib;
2. `auditwheel repair` copies CHOLMOD and its BLAS/LAPACK into the wheel (sdstylize.libs) and
   gives it the manylinux tag this machine's libraries allow; pymeshlab's own libraries (its
   libmeshlab-common.so, Qt, libgomp, ...) are excluded: the plugin uses those of the pymeshlab
   it is loaded into. auditwheel keeps the plugin's RPATH to them: it stays inside the
   site-packages folder the wheel unpacks into.

Needs pip, auditwheel and patchelf (PyPI; the set-up's .venv has them) and pymeshlab installed
for this Python (the names of its libraries are the exclusions).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def pymeshlab_libraries() -> list[str]:
    spec = importlib.util.find_spec("pymeshlab")
    if spec is None or not spec.submodule_search_locations:
        sys.exit("build.py: pymeshlab is not installed for this Python (pip install pymeshlab)")
    lib = Path(spec.submodule_search_locations[0]) / "lib"
    return sorted(p.name for p in lib.iterdir() if ".so" in p.name)


def tool_env() -> dict[str, str]:
    """This Python's scripts first on PATH (auditwheel runs patchelf), ccache for the compiler."""
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    if shutil.which("ccache") and "CMAKE_CXX_COMPILER_LAUNCHER" not in env:
        cache = env.get("SDSTYLIZE_CACHE") or Path.home() / ".cache" / "sdstylize"
        env["CMAKE_CXX_COMPILER_LAUNCHER"] = "ccache"
        # scikit-build-core would name Python's compiler (g++), the set-up's CMake names c++:
        # the same compiler, but ccache shares objects only between identical commands.
        env.setdefault("CXX", "c++")
        env.setdefault("CCACHE_DIR", str(Path(cache) / "ccache"))
        # An sdist builds in a fresh temporary folder: paths relative to it hit the cache.
        env.setdefault("CCACHE_BASEDIR", tempfile.gettempdir())
    return env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("source", nargs="?", type=Path, default=REPO)
    parser.add_argument("--out", type=Path, default=REPO / "build" / "dist")
    args = parser.parse_args()
    env = tool_env()
    args.out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as raw:
        start = time.perf_counter()
        pip = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", raw]
        subprocess.run([*pip, str(args.source.resolve())], check=True, env=env)
        built = time.perf_counter()
        (wheel,) = Path(raw).glob("sdstylize-*.whl")
        excludes = [arg for lib in pymeshlab_libraries() for arg in ("--exclude", lib)]
        repaired_dir = Path(raw) / "repaired"
        repair = subprocess.run(
            [sys.executable, "-m", "auditwheel", "repair", *excludes, "-w", repaired_dir, wheel],
            env=env,
            capture_output=True,
            text=True,
        )
        if repair.returncode:
            sys.exit(f"build.py: auditwheel repair failed:\n{repair.stderr}")
        (repaired,) = repaired_dir.glob("*.whl")
        target = args.out / repaired.name
        for old in args.out.glob("sdstylize-*.whl"):
            old.unlink()
        shutil.move(repaired, target)
    print(
        f"{target} ({target.stat().st_size / 1e6:.1f} MB): built in {built - start:.1f} s, "
        f"repaired in {time.perf_counter() - built:.1f} s"
    )


if __name__ == "__main__":
    main()
