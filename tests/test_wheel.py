"""The binary wheel and the sdist (issue 12), as a pymeshlab user gets them.

The wheel is built from this tree (`scripts/wheel/build.py`: pip wheel, then auditwheel repair)
and installed with its pinned dependencies into a fresh virtual environment outside the
repository; there, wheel_smoke.py runs with a clean environment, and the installed plugin's
libraries are checked with ldd. The sdist must build the plugin with no MeshLab source tree
around: it is configured and the plugin's sources preprocessed against the headers it carries.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tarfile
import time
import zipfile
from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import sdstylize

REPO = Path(__file__).resolve().parents[1]
PLUGIN = "sdstylize/plugins/libfilter_sd_stylization.so"
# What a manylinux system provides (glibc, the GCC runtime); the rest comes from the wheel or
# from pymeshlab's package, or is what pymeshlab's own libraries need from the system.
BASE_SYSTEM = re.compile(
    r"^(linux-vdso|ld-linux-x86-64|libc|libm|libdl|libpthread|librt|libstdc\+\+|libgcc_s|libgomp)"
    r"\.so"
)
SOLVER = re.compile(r"cholmod|suitesparse|amd|colamd|camd|metis|blas|lapack|gfortran|quadmath")


def clean_env(venv: Path) -> dict[str, str]:
    """The user's environment: the venv's scripts on PATH, nothing pointing at this tree."""
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in {"PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV", "SDSTYLIZE_PLUGIN"}
        and not k.startswith(("MESHLAB_", "CMAKE_"))
    }
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["OPENBLAS_NUM_THREADS"] = "1"  # bit-for-bit comparable to the build tree's run
    return env


def hidden(folders: list[Path], command: list[str]) -> list[str]:
    """`command` run where `folders` look empty (a private mount namespace, tmpfs over each),
    when this machine allows it (root, or user namespaces); else `command` as it is, and only
    the check of what the process mapped tells that it used none of them."""
    if subprocess.run(["unshare", "-rm", "true"], capture_output=True).returncode:
        return command
    mounts = " && ".join(f"mount -t tmpfs none '{f}'" for f in folders if f.is_dir())
    return ["unshare", "-rm", "sh", "-c", f'{mounts} && exec "$@"', "sh", *command]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel of this tree, as `make wheel` builds it (build/wheel keeps the CMake build)."""
    dist = tmp_path_factory.mktemp("dist")
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "scripts/wheel/build.py", "--out", str(dist)], cwd=REPO, check=True
    )
    print(f"wheel built in {time.perf_counter() - start:.1f} s")
    (built,) = dist.glob("sdstylize-*.whl")
    return built


@pytest.fixture(scope="module")
def venv(wheel: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fresh venv with the wheel and its dependencies at the set-up's pins."""
    root = tmp_path_factory.mktemp("user")
    assert not root.resolve().is_relative_to(REPO)
    shutil.copy(REPO / "scripts" / "setup" / "requirements.txt", root / "constraints.txt")
    shutil.copy(wheel, root / wheel.name)
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(root / "venv")], check=True, cwd=root)
    python = root / "venv" / "bin" / "python"
    subprocess.run(
        [python, "-m", "pip", "install", "-q", "--no-compile", wheel.name, "-c", "constraints.txt"],
        check=True,
        cwd=root,
        env=clean_env(root / "venv"),
    )
    print(f"venv with the wheel installed in {time.perf_counter() - start:.1f} s")
    return root / "venv"


def site_packages(venv: Path) -> Path:
    (path,) = venv.glob("lib/python3.*/site-packages")
    return path


@pytest.mark.slow
def test_wheel_holds_the_plugin_its_solver_the_command_the_script_and_the_license(
    wheel: Path,
) -> None:
    tag = re.fullmatch(r"sdstylize-0\.1\.0-py3-none-(manylinux_2_\d+_x86_64)\.whl", wheel.name)
    assert tag, f"{wheel.name}: expected a py3-none manylinux tag from auditwheel"
    readme = (REPO / "README.md").read_text()
    assert tag.group(1) in readme, f"the README does not say the wheel's tag {tag.group(1)}"
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        metadata = archive.read("sdstylize-0.1.0.dist-info/METADATA").decode()
        entry_points = archive.read("sdstylize-0.1.0.dist-info/entry_points.txt").decode()
    for name in (PLUGIN, "sdstylize/__init__.py", "sdstylize/filters.mlx"):
        assert name in names
    assert "sdstylize-0.1.0.dist-info/licenses/LICENSE" in names
    assert "sdstylize = sdstylize.cli:main" in entry_points
    assert "Requires-Dist: pymeshlab==2025.7.post1" in metadata
    assert (
        readme.split("\n")[0] in metadata and "Description-Content-Type: text/markdown" in metadata
    )
    grafted = [Path(n).name for n in names if n.startswith("sdstylize.libs/")]
    assert any(n.startswith("libcholmod") for n in grafted), grafted
    # pymeshlab's own libraries are the ones the plugin uses: none of them is copied.
    pymeshlab_libs = {
        p.name.split(".so")[0] for p in (Path(pymeshlab.__file__).parent / "lib").iterdir()
    }
    assert not [n for n in grafted if n.split("-")[0] in pymeshlab_libs], grafted
    assert not any(n.startswith("build/") or "/build/" in n for n in names)


@pytest.mark.slow
def test_installed_plugin_resolves_every_library_in_the_wheel_pymeshlab_or_the_base_system(
    venv: Path,
) -> None:
    packages = site_packages(venv)
    plugin = packages / PLUGIN
    rpath = subprocess.run(
        [REPO / ".venv" / "bin" / "patchelf", "--print-rpath", plugin],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert rpath and all(entry.startswith("$ORIGIN/") for entry in rpath.split(":")), rpath

    def resolved(library: Path) -> dict[str, str]:
        out = subprocess.run(
            ["ldd", "-r", library],
            capture_output=True,
            text=True,
            check=True,
            env=clean_env(venv),
        )
        assert "not found" not in out.stdout + out.stderr, out.stdout + out.stderr
        assert "undefined symbol" not in out.stdout + out.stderr, out.stdout + out.stderr
        found = {}
        for line in out.stdout.splitlines():
            match = re.match(r"\s*(\S+)(?: => (\S+))? \(0x", line)
            if match:
                found[match.group(1)] = match.group(2) or match.group(1)
        return found

    # What pymeshlab's runtime itself takes from the system (Qt's X11, GL, fonts...).
    pymeshlab_system = {
        name
        for name, path in resolved(packages / "pymeshlab" / "lib" / "libmeshlab-common.so").items()
        if not Path(path).resolve().is_relative_to(packages)
    }
    libraries = resolved(plugin)
    wheel_libs = packages / "sdstylize.libs"
    strays = {}
    for name, path in libraries.items():
        real = Path(path).resolve()
        if real.is_relative_to(wheel_libs) or real.is_relative_to(packages / "pymeshlab"):
            continue
        if BASE_SYSTEM.match(Path(name).name) or name in pymeshlab_system:
            assert not SOLVER.search(name), f"{name} comes from the system: {path}"
            continue
        strays[name] = path
    assert not strays, f"libraries from outside the wheel, pymeshlab and the base system: {strays}"
    solver = {n: p for n, p in libraries.items() if SOLVER.search(n)}
    assert any(n.startswith("libcholmod") for n in solver), libraries
    assert all(Path(p).resolve().is_relative_to(wheel_libs) for p in solver.values()), solver
    for name in ("libmeshlab-common.so", "libQt5Core.so.5", "libgomp.so.1"):
        assert Path(libraries[name]).resolve().is_relative_to(packages / "pymeshlab"), libraries


@pytest.mark.slow
def test_installed_wheel_runs_the_filter_its_script_and_its_command(
    venv: Path, tmp_path: Path
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    shutil.copy(REPO / "tests" / "wheel_smoke.py", tmp_path / "wheel_smoke.py")
    smoke = [str(venv / "bin" / "python"), "wheel_smoke.py", str(work)]
    cache = Path.home() / ".cache" / "sdstylize"
    run = subprocess.run(
        hidden([REPO, cache], smoke),
        cwd=tmp_path,
        env=clean_env(venv),
        capture_output=True,
        text=True,
    )
    assert run.returncode == 0, run.stderr
    seen = json.loads(run.stdout.splitlines()[-1])
    packages = site_packages(venv)
    assert Path(seen["plugin"]) == packages / PLUGIN
    assert Path(seen["package"]).is_relative_to(packages)
    assert seen["log"] == [
        f"loaded the SD Stylization plugin from the installed package: {packages / PLUGIN}"
    ]
    assert "plugin from the installed package" in seen["version"]
    assert Path(seen["mlx"]) == packages / "sdstylize" / "filters.mlx"
    # Nothing of this tree or of the set-up's cache is loaded: the wheel is self-sufficient.
    assert not [
        f
        for f in seen["mapped_files"]
        if Path(f).is_relative_to(REPO) or Path(f).is_relative_to(cache)
    ]
    assert any("sdstylize.libs/libcholmod" in f for f in seen["mapped_files"])

    # The filter: the same result as the build tree's plugin on the same character.
    report = seen["report"]
    assert report["head_proportion"] == pytest.approx(2.0)
    assert report["inverted_faces"] == 0
    ms = pymeshlab.MeshSet()
    sdstylize.load()
    ms.load_new_mesh(str(work / "humanoid.ply"))
    ms.apply_filter(
        sdstylize.FILTER, skeleton_file=str(work / "humanoid.skeleton.json"), head_proportion=2.0
    )
    expected = ms.current_mesh().vertex_matrix()
    diagonal = np.linalg.norm(np.ptp(expected, axis=0))
    np.testing.assert_allclose(np.load(work / "filtered.npy"), expected, atol=1e-9 * diagonal)

    # filters.mlx (the automatic skeleton) moves the character and keeps its vertices.
    before, after = seen["mlx_vertices"]
    assert before == after > 1000
    assert seen["mlx_displacement"] > 0.01 * diagonal

    assert seen["cli_status"] == 0, seen["cli_stderr"]
    assert {"humanoid.ply", "humanoid.report.json", "humanoid.png"} <= set(seen["cli_outputs"])


@pytest.fixture(scope="module")
def sdist(tmp_path_factory: pytest.TempPathFactory) -> Path:
    dist = tmp_path_factory.mktemp("sdist")
    subprocess.run([sys.executable, "scripts/wheel/meshlab_headers.py"], cwd=REPO, check=True)
    subprocess.run(
        [sys.executable, "-m", "build", "--sdist", "--outdir", str(dist)],
        cwd=REPO,
        check=True,
        capture_output=True,
    )
    (built,) = dist.glob("sdstylize-*.tar.gz")
    return built


@pytest.mark.slow
def test_sdist_builds_the_plugin_with_no_meshlab_tree_around(sdist: Path, tmp_path: Path) -> None:
    with tarfile.open(sdist) as archive:
        names = archive.getnames()
        archive.extractall(tmp_path, filter="data")
    root = tmp_path / "sdstylize-0.1.0"
    for name in ("plugin/meshlab-sdk/LICENSE.txt", "filters.mlx", "LICENSE", "pyproject.toml"):
        assert (root / name).is_file(), name
    assert not [n for n in names if re.search(r"/(build|\.venv|docs/images)/", n)]
    env = {k: v for k, v in os.environ.items() if k != "MESHLAB_SOURCE_DIR"}
    env["SDSTYLIZE_CACHE"] = str(tmp_path / "empty-cache")  # no Debian MeshLab source there
    build = tmp_path / "build"
    configure = subprocess.run(
        [
            "cmake",
            "-S",
            root / "plugin",
            "-B",
            build,
            "-G",
            "Unix Makefiles",
            "-DSDSTYLIZE_TESTS=OFF",
            f"-DPYMESHLAB_LIB_DIR={Path(pymeshlab.__file__).parent / 'lib'}",
        ],
        check=True,
        capture_output=True,
        text=True,
        env=env,
    )
    assert f"MeshLab 2025.07 headers: {root / 'plugin' / 'meshlab-sdk'}\n" in configure.stdout
    # Preprocessing each of the plugin's sources with its real flags reads every header it needs.
    sources = sorted(p.name for p in (root / "plugin" / "meshlab").glob("*.cpp"))
    assert sources
    run = subprocess.run(
        ["make", "-C", build / "meshlab", *(f"{Path(s).stem}.cpp.i" for s in sources)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]


def test_load_prefers_the_installed_plugin_then_the_build_tree(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    package, repo = tmp_path / "site-packages" / "sdstylize", tmp_path / "repo"
    installed = package / "plugins" / "libfilter_sd_stylization.so"
    built = repo / "build" / "plugin" / "plugins" / "libfilter_sd_stylization.so"
    monkeypatch.setattr(sdstylize, "_PACKAGE", package)
    monkeypatch.setattr(sdstylize, "_REPO", repo)
    monkeypatch.delenv("SDSTYLIZE_PLUGIN", raising=False)
    with pytest.raises(FileNotFoundError, match="install the sdstylize wheel"):
        sdstylize.plugin_origin()
    for path in (built, installed):
        path.parent.mkdir(parents=True)
        path.touch()
    assert sdstylize.plugin_origin() == ("the installed package", installed)
    installed.unlink()
    assert sdstylize.plugin_origin() == ("the build tree", built)
    monkeypatch.setenv("SDSTYLIZE_PLUGIN", str(tmp_path / "mine.so"))
    (tmp_path / "mine.so").touch()
    assert sdstylize.plugin_origin() == ("SDSTYLIZE_PLUGIN", tmp_path / "mine.so")


@pytest.mark.slow
def test_a_build_with_no_meshlab_headers_says_where_to_get_them(
    sdist: Path, tmp_path: Path
) -> None:
    with tarfile.open(sdist) as archive:
        archive.extractall(tmp_path, filter="data")
    plugin = tmp_path / "sdstylize-0.1.0" / "plugin"
    shutil.rmtree(plugin / "meshlab-sdk")
    env = {k: v for k, v in os.environ.items() if k != "MESHLAB_SOURCE_DIR"}
    env["SDSTYLIZE_CACHE"] = str(tmp_path / "empty-cache")
    run = subprocess.run(
        ["cmake", "-S", plugin, "-B", tmp_path / "build", "-DSDSTYLIZE_TESTS=OFF"],
        capture_output=True,
        text=True,
        env=env,
    )
    assert run.returncode != 0
    message = " ".join(run.stderr.split())
    for fix in ("scripts/setup/meshlab_source.sh", "without root", "MESHLAB_SOURCE_DIR", "sdist"):
        assert fix in message, message
