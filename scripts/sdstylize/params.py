"""The SD Stylization filter's parameters, typed, documented and converted to filter keywords.

The names are the filter's keywords, so a `Parameters` maps one to one onto
``apply_filter("apply_coord_sd_stylization", ...)``; the defaults are the filter's (a test
checks them against it). The filter alone checks the values: outside the MeshLab GUI its
proportions and factors are plain floats, and it refuses a value out of its range with a
message naming the parameter and the range (raised as sdstylize.FilterError). Python only
checks what the filter cannot see: that a value is a number of the right kind. The enums
(`template`, `up_axis`) go by name: pymeshlab refuses a name the filter does not have.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

TEMPLATES = ("auto", "biped", "quadruped")
"""The filter's `template` enum in its order: the filter reports skeleton_template as an index."""
UP_AXES = ("auto", "+X", "-X", "+Y", "-Y", "+Z", "-Z")
"""The filter's `up_axis` enum in its order: the filter reports the detected axis as an index."""


class ParameterError(ValueError):
    """A parameter is unknown or of the wrong kind; the message names it."""


def _help(default: Any, text: str) -> Any:
    """A field with its one-line help (the CLI's --help and `Parameters.help`)."""
    return field(default=default, metadata={"help": text})


@dataclass(frozen=True)
class Parameters:
    """The filter's parameters (defaults: the filter's, which are the paper's).

    `Parameters.help(name)` describes each one. The ranges quoted there are the filter's, which
    checks them when it runs. The skeleton file and the skeleton hints are not parameters
    here: they belong to the mesh (see `sdstylize.api.prepare`); nor are the filter's outputs
    to files and layers (`save_skeleton_file`, `inspection_layers`), which the layer manages.
    """

    head_proportion: float = _help(
        0.0,
        "rho_H: height / head length, in [1.5, 5]; lower gives a bigger head (2-3 is SD); 0: an "
        "SD head on any character (2.5, or its own proportion / 2 when already near 2.5)",
    )
    body_to_feet_proportion: float = _help(
        0.0, "rho_BF: body / leg length, in [0.3, 5], or 0 to keep the input's own ratio"
    )
    body_width_proportion: float = _help(
        0.8, "delta_WB: body (torso) width / head length, in [0.2, 1]; lower gives a narrower body"
    )
    stretch_factor: float = _help(
        0.0, "S: the marked part of each bone becomes (1 + S) times as long, in [0, 10]"
    )
    enlarge_factor: float = _help(
        0.0, "S_E: the marked faces move away from their bone up to (1 + S_E) times, in [0, 10]"
    )
    head_radius: float = _help(0.0, "head sphere radius in mesh units; 0 fits it")
    w_proportion: float = _help(1.0, "weight of the body proportion term (Eq. 5), > 0")
    w_head_sphere: float = _help(0.3, "weight of the round-head term (Eq. 7), >= 0")
    w_limb_capsule: float = _help(0.2, "weight of the capsule-limbs term (Eq. 9), >= 0")
    w_smooth: float = _help(
        10.0, "weight of detail smoothing (Eq. 10), >= 0, calibrated to 25,000-vertex meshes"
    )
    w_signature: float = _help(1.0, "weight of the signature emphasis (Eq. 13), >= 0")
    template: str = _help(
        "auto",
        "the skeleton template, auto, biped or quadruped: auto embeds the better fitting one, "
        "or takes a skeleton file's",
    )
    up_axis: str = _help(
        "auto",
        "the axis the character stands along, for the automatic skeleton: auto detects it, or "
        "+X, -X, +Y, -Y, +Z, -Z",
    )
    use_quality_as_importance: bool = _help(
        False, "per-vertex quality weights the smoothing: 0 keeps a detail, 1 smooths it"
    )

    def __post_init__(self) -> None:
        for name in self.float_names():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ParameterError(f"{name} must be a number, not {value!r}")
            object.__setattr__(self, name, float(value))
        for name, names in (("template", TEMPLATES), ("up_axis", UP_AXES)):
            value = getattr(self, name)
            if not isinstance(value, str):
                raise ParameterError(f"{name} must be one of {', '.join(names)}, not {value!r}")
        if not isinstance(self.use_quality_as_importance, bool):
            raise ParameterError(
                "use_quality_as_importance must be True or False, "
                f"not {self.use_quality_as_importance!r}"
            )

    @classmethod
    def float_names(cls) -> tuple[str, ...]:
        """The float parameters, in declaration order: the ones a sweep may vary."""
        return tuple(f.name for f in fields(cls) if f.type == "float")

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def help(cls, name: str) -> str:
        """One line about a parameter, with its default."""
        (f,) = (f for f in fields(cls) if f.name == name)
        default = f"{f.default:g}" if isinstance(f.default, float) else repr(f.default)
        return f"{f.metadata['help']} (default {default})"

    def with_values(self, **changes: Any) -> Parameters:
        """A copy with some parameters changed (checked like a new one)."""
        unknown = sorted(set(changes) - set(self.names()))
        if unknown:
            raise ParameterError(
                f"unknown parameter(s) {', '.join(unknown)}; the parameters are "
                f"{', '.join(self.names())}"
            )
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def filter_kwargs(
        self, *, skeleton_file: str, skeleton_hints: str, save_skeleton_file: str
    ) -> dict[str, Any]:
        """The keyword arguments of the filter call: every parameter (pymeshlab takes the enums
        by name) and the files; an empty skeleton_file embeds the skeleton."""
        values: dict[str, Any] = {name: getattr(self, name) for name in self.names()}
        values["skeleton_file"] = skeleton_file
        values["skeleton_hints"] = skeleton_hints
        values["save_skeleton_file"] = save_skeleton_file
        return values

    def as_received(self) -> dict[str, float]:
        """The float parameters as the filter receives them: MeshLab stores them as float32."""
        return {name: float(np.float32(getattr(self, name))) for name in self.float_names()}
