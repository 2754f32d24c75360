"""SD Stylize: super-deformed (chibi) stylization of 3D characters with MeshLab.

The algorithm lives in the C++ MeshLab filter plugin ("SD Stylization", pymeshlab name
``apply_coord_sd_stylization``); this package only drives pymeshlab.
"""

from __future__ import annotations

import os
from pathlib import Path

import pymeshlab

from . import failsafe

__all__ = ["FILTER", "load", "plugin_path"]

# A refused filter must leave pymeshlab safe for any later call (see sdstylize.failsafe).
failsafe.install()

FILTER = "apply_coord_sd_stylization"
_PLUGIN_NAME = "libfilter_sd_stylization.so"
_loaded: Path | None = None


def plugin_path() -> Path:
    """The built plugin: $SDSTYLIZE_PLUGIN, else the repository's build/plugin/plugins/."""
    configured = os.environ.get("SDSTYLIZE_PLUGIN")
    candidates = [Path(configured)] if configured else []
    repo = Path(__file__).resolve().parents[2]
    candidates.append(repo / "build" / "plugin" / "plugins" / _PLUGIN_NAME)
    for path in candidates:
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"the SD Stylization plugin is not built (looked for {', '.join(map(str, candidates))}); "
        "run `make setup`, or set SDSTYLIZE_PLUGIN to the plugin's .so"
    )


def load() -> Path:
    """Loads the plugin into pymeshlab once per process and returns its path."""
    global _loaded
    if _loaded is None:
        path = plugin_path()
        pymeshlab.load_plugin(str(path))
        _loaded = path
    return _loaded


# The automation layer's public API (imported last: it uses FILTER and load above).
from .api import FilterError, Prepared, Result, prepare, stylize  # noqa: E402
from .marks import (  # noqa: E402
    BoxMarks,
    ColorMarks,
    FaceIndexMarks,
    MarksError,
    PickedPointsMarks,
    SphereMarks,
)
from .meshio import MeshIOError  # noqa: E402
from .params import ParameterError, Parameters  # noqa: E402
from .report import Measured, Report  # noqa: E402
from .skeleton import SkeletonError  # noqa: E402

__all__ += [
    "BoxMarks",
    "ColorMarks",
    "FaceIndexMarks",
    "FilterError",
    "MarksError",
    "Measured",
    "MeshIOError",
    "ParameterError",
    "Parameters",
    "PickedPointsMarks",
    "Prepared",
    "Report",
    "Result",
    "SkeletonError",
    "SphereMarks",
    "prepare",
    "stylize",
]
