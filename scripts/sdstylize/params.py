"""The SD Stylization filter's parameters, typed and range-checked in Python.

The names are the filter's keywords, so a `Parameters` maps one to one onto
``apply_filter("apply_coord_sd_stylization", ...)``. The ranges mirror the filter's checks
(plugin/core: check_proportions, check_emphasis, check_term_weights). They are checked here
too because MeshLab silently clamps a dynamic float to its slider range before the filter sees
it: head_proportion=7 would quietly become 5, and stretch_factor=11 would become 10.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any, Literal

import numpy as np

Template = Literal["biped", "quadruped"]
TEMPLATES: tuple[Template, ...] = ("biped", "quadruped")
"""The filter's template enum, in the order of its indices."""


class ParameterError(ValueError):
    """A parameter is outside the range the filter accepts; the message names it and the range."""


@dataclass(frozen=True)
class Range:
    """The closed interval a float parameter must lie in; `zero_ok` also admits exactly 0."""

    low: float
    high: float = math.inf
    low_open: bool = False
    zero_ok: bool = False

    def contains(self, value: float) -> bool:
        if self.zero_ok and value == 0.0:
            return True
        above = value > self.low if self.low_open else value >= self.low
        return math.isfinite(value) and above and value <= self.high

    def describe(self) -> str:
        left = "(" if self.low_open else "["
        right = "]" if math.isfinite(self.high) else ")"
        high = f"{self.high:g}" if math.isfinite(self.high) else "inf"
        text = f"{left}{self.low:g}, {high}{right}"
        return f"{text} or 0" if self.zero_ok else text


RANGES: dict[str, Range] = {
    "head_proportion": Range(1.5, 5.0),
    "body_to_feet_proportion": Range(0.3, 5.0, zero_ok=True),
    "body_width_proportion": Range(0.2, 1.0),
    "stretch_factor": Range(0.0, 10.0),
    "enlarge_factor": Range(0.0, 10.0),
    "head_radius": Range(0.0),
    "w_proportion": Range(0.0, low_open=True),
    "w_head_sphere": Range(0.0),
    "w_limb_capsule": Range(0.0),
    "w_smooth": Range(0.0),
    "w_signature": Range(0.0),
}
"""The accepted range of every float parameter, as the filter checks it."""


@dataclass(frozen=True)
class Parameters:
    """The filter's parameters (defaults: the filter's, which are the paper's).

    Construction checks every range and raises ParameterError naming the parameter, its value
    and its range. The skeleton file is not a parameter here: it belongs to the mesh (see
    `sdstylize.api.stylize`).
    """

    head_proportion: float = 2.5
    """rho_H: height / head length, in [1.5, 5]. Lower gives a bigger head (2-3 is classic SD)."""
    body_to_feet_proportion: float = 0.0
    """rho_BF: body length / leg length, in [0.3, 5]; 0 keeps the input's own ratio."""
    body_width_proportion: float = 0.8
    """delta_WB: body (torso) width / head length, in [0.2, 1]. Lower gives a narrower body."""
    stretch_factor: float = 0.0
    """S: the marked part of each bone becomes (1 + S) times as long, in [0, 10]."""
    enlarge_factor: float = 0.0
    """S_E: the marked faces move away from their bone up to (1 + S_E) times, in [0, 10]."""
    head_radius: float = 0.0
    """Radius of the head sphere in mesh units; 0 fits it by least squares."""
    w_proportion: float = 1.0
    """Weight of the body proportion term (Eq. 5), > 0."""
    w_head_sphere: float = 0.3
    """Weight of the round-head term (Eq. 7), >= 0."""
    w_limb_capsule: float = 0.2
    """Weight of the capsule-limbs term (Eq. 9), >= 0."""
    w_smooth: float = 10.0
    """Weight of detail smoothing (Eq. 10), >= 0, calibrated to 25,000-vertex meshes."""
    w_signature: float = 1.0
    """Weight of the signature emphasis (Eq. 13), >= 0."""
    template: Template | None = None
    """"biped" or "quadruped"; None takes the skeleton file's own template."""
    use_quality_as_importance: bool = False
    """Per-vertex quality is the smoothing weight: 0 keeps a detail, 1 smooths it."""

    def __post_init__(self) -> None:
        for name, allowed in RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ParameterError(f"{name} must be a number, not {value!r}")
            object.__setattr__(self, name, float(value))
            if not allowed.contains(float(value)):
                raise ParameterError(
                    f"{name} = {value:g} is outside its range {allowed.describe()}; "
                    f"choose a value in {allowed.describe()}"
                )
        if self.template is not None and self.template not in TEMPLATES:
            raise ParameterError(
                f"template must be one of {', '.join(TEMPLATES)} (or None to take the "
                f"skeleton file's), not {self.template!r}"
            )
        if not isinstance(self.use_quality_as_importance, bool):
            raise ParameterError(
                "use_quality_as_importance must be True or False, "
                f"not {self.use_quality_as_importance!r}"
            )

    @classmethod
    def float_names(cls) -> tuple[str, ...]:
        """The float parameters, in declaration order: the ones a sweep may vary."""
        return tuple(RANGES)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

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

    def filter_kwargs(self, skeleton_file: str, template: Template) -> dict[str, Any]:
        """The keyword arguments of the filter call, the template as its enum index."""
        values: dict[str, Any] = {name: getattr(self, name) for name in RANGES}
        values["use_quality_as_importance"] = self.use_quality_as_importance
        values["skeleton_file"] = skeleton_file
        values["template"] = TEMPLATES.index(template)
        return values

    def as_received(self) -> dict[str, float]:
        """The float parameters as the filter receives them: MeshLab stores them as float32."""
        return {name: float(np.float32(getattr(self, name))) for name in RANGES}
