"""The repo's MeshLab filter scripts (.mlx) name only filters that the build loads.

A script names each filter by its menu text (filterName), e.g. "SD Stylization". MeshLab 2025.07
segfaults when it runs a script naming a filter that is not loaded (MainWindow::runFilterScript
does not check PM.filterAction(name); test_gui.py pins that bug) and pymeshlab fails with
"Something really bad happened". The loaded filters are read from the GUI's Filters menu; the
GUI loads the very plugins pymeshlab does (pymeshlab's stock plugins and the SD plugin).
"""

from __future__ import annotations

import subprocess
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterator
from pathlib import Path

import pymeshlab
import pytest
import sdstylize
from meshlab_gui import ROOT, Display, MeshLab, tree_texts

SD_FILTER = "SD Stylization"


def repo_scripts() -> list[Path]:
    """Every .mlx in the repository, committed or not (ignored files, e.g. build/, left out)."""
    listed = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "--", "*.mlx"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return sorted(ROOT / line for line in listed.splitlines() if (ROOT / line).is_file())


def script_filters(path: Path) -> list[str]:
    root = ElementTree.parse(path).getroot()
    assert root.tag == "FilterScript", f"{path}: root element {root.tag!r}"
    return [str(f.get("name")) for f in root.iter("filter")]


def missing_filters(path: Path, loaded: set[str]) -> list[str]:
    return [name for name in script_filters(path) if name not in loaded]


@pytest.fixture(scope="module")
def loaded_filters(
    display: Display,
    gui_run_dir: Path,
    artifacts: Path,
    tmp_path_factory: pytest.TempPathFactory,
) -> Iterator[set[str]]:
    """The filters of the GUI's Filters menu (Filters > category > filter)."""
    meshlab = MeshLab(display, gui_run_dir, tmp_path_factory.mktemp("filters"), artifacts)
    try:
        meshlab.start()
        yield {
            path[2]
            for path in tree_texts(meshlab.menus())
            if path[0] == "Filters" and len(path) == 3
        }
    finally:
        meshlab.stop()


def test_the_gui_loads_the_filters_pymeshlab_loads(loaded_filters: set[str]) -> None:
    sdstylize.load()
    assert SD_FILTER in loaded_filters
    assert len(loaded_filters) == len(pymeshlab.filter_list())


def test_the_check_catches_a_missing_filter(loaded_filters: set[str], tmp_path: Path) -> None:
    script = tmp_path / "missing.mlx"
    script.write_text(
        f'<!DOCTYPE FilterScript>\n<FilterScript>\n <filter name="{SD_FILTER}"/>\n'
        ' <filter name="No Such Filter"/>\n</FilterScript>\n'
    )
    assert missing_filters(script, loaded_filters) == ["No Such Filter"]


def test_the_repo_has_a_script_with_the_sd_filter() -> None:
    scripts = repo_scripts()
    assert any(SD_FILTER in script_filters(s) for s in scripts), (
        f"no .mlx in the repo names {SD_FILTER!r} (filters.mlx expected); found {scripts}"
    )


def test_repo_scripts_name_only_loaded_filters(loaded_filters: set[str]) -> None:
    problems = {
        str(path.relative_to(ROOT)): missing
        for path in repo_scripts()
        if (missing := missing_filters(path, loaded_filters))
    }
    assert not problems, f"scripts naming filters MeshLab does not load: {problems}"
