"""Fixtures of the GUI tests: the MeshLab GUI build, an Xvfb display, MeshLab processes.

Every test under tests/gui is marked `gui`. They run with `make test-gui` (`pytest -m gui`) or
when tests/gui is named on the command line; a plain `pytest tests` (make test-python) lists
them as deselected, so `make test` runs them once. They skip only when scripts/setup/build_gui.sh
says the GUI cannot be built on this machine (exit status 3); any other failure fails them.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from meshlab_gui import ROOT, Display, MeshLab, StartMeshLab

HERE = Path(__file__).resolve().parent
ARTIFACTS = ROOT / "build" / "test-artifacts" / "gui"
CANNOT_BUILD = 3


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "gui: drives the real MeshLab GUI under Xvfb")


def _asked_for(config: pytest.Config) -> bool:
    if "gui" in (config.option.markexpr or ""):
        return True
    return any(Path(str(arg).split("::")[0]).resolve().is_relative_to(HERE) for arg in config.args)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    gui = [item for item in items if item.path.is_relative_to(HERE)]
    for item in gui:
        item.add_marker(pytest.mark.gui)
    if gui and not _asked_for(config):
        config.hook.pytest_deselected(items=gui)
        items[:] = [item for item in items if item not in gui]


@pytest.fixture(scope="session")
def gui_run_dir() -> Path:
    """build/gui, built (or found in the cache) by scripts/setup/build_gui.sh."""
    result = subprocess.run(
        ["bash", str(ROOT / "scripts" / "setup" / "build_gui.sh")],
        capture_output=True,
        text=True,
        check=False,
    )
    if result.returncode == CANNOT_BUILD:
        pytest.skip(f"the MeshLab GUI cannot be built here: {result.stderr.strip()}")
    if result.returncode != 0:
        pytest.fail(f"scripts/setup/build_gui.sh failed:\n{result.stderr}", pytrace=False)
    return Path(result.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="session")
def artifacts() -> Path:
    """build/test-artifacts/gui, emptied once per session: screenshots, logs, timings."""
    shutil.rmtree(ARTIFACTS, ignore_errors=True)
    ARTIFACTS.mkdir(parents=True)
    return ARTIFACTS


@pytest.fixture(scope="session")
def display(tmp_path_factory: pytest.TempPathFactory, gui_run_dir: Path) -> Iterator[Display]:
    screen = Display(tmp_path_factory.mktemp("display")).start()
    yield screen
    screen.stop()


@pytest.fixture
def start_meshlab(
    display: Display,
    gui_run_dir: Path,
    artifacts: Path,
    tmp_path: Path,
    request: pytest.FixtureRequest,
) -> Iterator[StartMeshLab]:
    """start_meshlab(*files, run_dir=None, expect_crash=False): a MeshLab with fresh settings
    (so every start is a first start). At the end of the test MeshLab must still be running:
    a crash fails the test even if its assertions passed, unless it was expected."""
    started: list[tuple[MeshLab, bool]] = []

    def start(*files: Path, run_dir: Path | None = None, expect_crash: bool = False) -> MeshLab:
        scratch = tmp_path / f"{request.node.name}-{len(started)}"
        meshlab = MeshLab(display, run_dir or gui_run_dir, scratch, artifacts)
        started.append((meshlab, expect_crash))
        return meshlab.start(*files)

    yield start
    crashed = [m for m, expected in started if not expected and not m.running()]
    for meshlab, _ in started:
        meshlab.stop()
    if crashed:
        pytest.fail(f"MeshLab exited during the test; see {crashed[0].log_path}", pytrace=False)
