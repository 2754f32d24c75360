"""Parameter sweeps: every combination of a few values of some parameters (the paper's Fig. 8
varies the head and body width proportions, Fig. 9 the stretch and enlarge factors).

A sweep is a list of `Variant`s, each a set of parameter values on top of the base
parameters. The mesh is prepared once and re-solved per variant: the proportions and factors
reuse the filter's factorization, so a sweep over them costs little more than one solve.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from . import pictures
from .api import Prepared, Result
from .params import ParameterError, Parameters


@dataclass(frozen=True)
class Variant:
    """Parameter values of one sweep point (empty: the base parameters alone)."""

    values: Mapping[str, float] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """For pictures and reports: "head_proportion=2, body_width_proportion=0.3"."""
        return ", ".join(f"{k}={v:g}" for k, v in self.values.items())

    @property
    def tag(self) -> str:
        """For file names: "head_proportion-2_body_width_proportion-0.3" ("" for no sweep)."""
        return "_".join(f"{k}-{v:g}" for k, v in self.values.items())

    def file_name(self, stem: str, suffix: str) -> str:
        return f"{stem}.{self.tag}{suffix}" if self.tag else f"{stem}{suffix}"


def parse_values(name: str, text: str) -> list[float]:
    """ "1.5,2,2.5" -> [1.5, 2.0, 2.5]; the error names the parameter."""
    values = []
    for item in text.split(","):
        try:
            value = float(item)
        except ValueError:
            raise ParameterError(
                f"--{name.replace('_', '-')}: {item.strip()!r} is not a number (give one value "
                "or a comma-separated list)"
            ) from None
        if not math.isfinite(value):
            raise ParameterError(f"--{name.replace('_', '-')}: {item.strip()!r} is not finite")
        values.append(value)
    if len(set(values)) != len(values):
        raise ParameterError(f"--{name.replace('_', '-')}: a value repeats in {text!r}")
    return values


def expand(grid: Mapping[str, Sequence[float]]) -> list[Variant]:
    """Every combination of the listed values, the last parameter varying fastest. (The
    filter checks each value's range when it runs: a refused variant fails alone.)"""
    unknown = sorted(set(grid) - set(Parameters.float_names()))
    if unknown:
        raise ParameterError(
            f"cannot sweep {', '.join(unknown)}: only the float parameters can be swept "
            f"({', '.join(Parameters.float_names())})"
        )
    names = [n for n in grid if len(grid[n]) > 0]
    return [
        Variant(dict(zip(names, combination, strict=True)))
        for combination in itertools.product(*(grid[n] for n in names))
    ]


def sweep_columns(grid: Mapping[str, Sequence[float]]) -> int:
    """Sheet columns: the values of the fastest-varying parameter, so rows read as a grid."""
    sizes = [len(v) for v in grid.values() if len(v) > 1]
    return sizes[-1] if sizes else 1


def run(
    prepared: Prepared,
    grid: Mapping[str, Sequence[float]],
    out_dir: str | os.PathLike[str],
    *,
    parameters: Parameters | None = None,
    suffix: str = ".ply",
    stem: str | None = None,
    sheet: bool = True,
) -> tuple[list[Result], Path | None]:
    """Write every variant of `grid` as `<stem>.<tag><suffix>` in `out_dir`, and the contact
    sheet `<stem>.sweep.png` (input first, then the variants) unless `sheet` is False."""
    out = Path(out_dir)
    base = parameters or Parameters()
    name = stem or (prepared.path.stem if prepared.path else "mesh")
    results = []
    for variant in expand(grid):
        result = prepared.run(base, **variant.values)
        result.report.variant = variant.label
        result.save(out / variant.file_name(name, suffix))
        results.append(result)
    if not sheet:
        return results, None
    return results, write_sheet(prepared, results, grid, out / f"{name}.sweep.png")


def write_sheet(
    prepared: Prepared,
    results: Sequence[Result],
    grid: Mapping[str, Sequence[float]],
    path: Path,
) -> Path:
    """The sweep's contact sheet, oriented by the skeleton the filter used (the variants
    share it: the sweepable parameters do not change the skeleton). A one-parameter sweep
    starts with the input; a grid is laid out as rows of the fastest-varying parameter."""
    meshes = [(r.mesh.vertex_matrix(), r.mesh.face_matrix()) for r in results]
    labels = [r.report.variant or "output" for r in results]
    columns = sweep_columns(grid)
    reference = None
    if sum(len(v) > 1 for v in grid.values()) <= 1:
        source = prepared.input_mesh
        reference = (source.vertex_matrix(), source.face_matrix())
        columns += 1
    return pictures.sweep_sheet(meshes, labels, results[0].skeleton, path, columns, reference)
