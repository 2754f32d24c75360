"""SD Stylize: super-deformed (chibi) stylization of 3D characters with MeshLab.

The algorithm lives in the C++ MeshLab filter plugin ("SD Stylization", pymeshlab name
``apply_coord_sd_stylization``); this package only drives pymeshlab.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import pymeshlab

from . import failsafe

__all__ = ["FILTER", "load", "mlx_path", "plugin_origin", "plugin_path"]

# A refused filter must leave pymeshlab safe for any later call (see sdstylize.failsafe).
failsafe.install()

FILTER = "apply_coord_sd_stylization"
_PLUGIN_NAME = "libfilter_sd_stylization.so"
_PACKAGE = Path(__file__).resolve().parent
_REPO = _PACKAGE.parents[1]  # scripts/sdstylize in a source tree
_log = logging.getLogger(__name__)
_loaded: Path | None = None


def _plugin_candidates() -> list[tuple[str, Path]]:
    """Where the plugin may be, first choice first, each with the name of its origin."""
    configured = os.environ.get("SDSTYLIZE_PLUGIN")
    candidates = [("SDSTYLIZE_PLUGIN", Path(configured))] if configured else []
    candidates.append(("the installed package", _PACKAGE / "plugins" / _PLUGIN_NAME))
    candidates.append(("the build tree", _REPO / "build" / "plugin" / "plugins" / _PLUGIN_NAME))
    return candidates


def plugin_origin() -> tuple[str, Path]:
    """The plugin to load and where it comes from: $SDSTYLIZE_PLUGIN, else the one installed
    with the package (a wheel), else the source tree's build/plugin/plugins/ (`make setup`)."""
    candidates = _plugin_candidates()
    for origin, path in candidates:
        if path.is_file():
            return origin, path
    raise FileNotFoundError(
        "the SD Stylization plugin is not built (looked for "
        f"{', '.join(str(path) for _, path in candidates)}); install the sdstylize wheel, "
        "run `make setup` in the source tree, or set SDSTYLIZE_PLUGIN to the plugin's .so"
    )


def plugin_path() -> Path:
    """The plugin's .so that `load` loads (see `plugin_origin`)."""
    return plugin_origin()[1]


def load() -> Path:
    """Loads the plugin into pymeshlab once per process and returns its path; logs (INFO, the
    "sdstylize" logger) which plugin it loaded."""
    global _loaded
    if _loaded is None:
        origin, path = plugin_origin()
        pymeshlab.load_plugin(str(path))
        _log.info("loaded the SD Stylization plugin from %s: %s", origin, path)
        _loaded = path
    return _loaded


def mlx_path() -> Path:
    """`filters.mlx`, the filter script holding the SD filter at its defaults."""
    for path in (_PACKAGE / "filters.mlx", _REPO / "filters.mlx"):
        if path.is_file():
            return path
    raise FileNotFoundError(f"filters.mlx is neither in {_PACKAGE} nor in {_REPO}")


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
