"""Shared fixtures of the automation layer's tests: small procedural characters on disk.

The characters are generated once per session (about a second) at 3,000-4,000 vertices, so
that every filter run takes a few tens of milliseconds.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from sdstylize.procedural import humanoid, quadruped


@pytest.fixture(scope="session")
def characters(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with hero.ply (a biped) and dog.ply (a quadruped), each with its skeleton."""
    folder = tmp_path_factory.mktemp("characters")
    humanoid(target_vertices=3000).save(folder, "hero")
    quadruped(target_vertices=4000).save(folder, "dog")
    return folder


@pytest.fixture
def hero(characters: Path, tmp_path: Path) -> Path:
    """A private copy of the biped and its skeleton (tests may put files beside it)."""
    for name in ("hero.ply", "hero.skeleton.json"):
        shutil.copy(characters / name, tmp_path / name)
    return tmp_path / "hero.ply"
