"""The report of one conversion (JSON), and the summary of a batch (CSV).

A report says what was asked (the parameters, and the float32 values the filter received),
which skeleton was used (a file's, or embedded automatically: its template, how well it fit
and the up axis the filter detected), what the filter reached (the proportions of the target
skeleton), what came out (what the filter measured on its input and output meshes: height,
head height, body width and their ratios), and how long each step took. Batch mode writes one
per mesh and a CSV row per mesh from the same data.
"""

from __future__ import annotations

import csv
import io
import json
import os
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .meshio import write_bytes_atomic
from .params import Parameters

FORMAT = "sdstylize-report"
VERSION = 2
"""2: `skeleton` became a section (embedded or from a file) and took in `template`."""
Mode = Literal["direct", "decimated", "proxy"]


@dataclass(frozen=True)
class Measured:
    """What the filter measured on a mesh along the body's axes (its definitions).

    `height` is the mesh's extent along the up axis, `head_height` that of the head (the
    vertices bound to the head bone), `body_width` the torso's extent from right to left;
    the proportions are height / head height and body width / head height.
    """

    height: float
    head_height: float
    body_width: float
    head_proportion: float
    body_width_proportion: float

    @classmethod
    def from_filter(cls, values: dict[str, Any], prefix: str) -> Measured:
        """From the filter's report: `prefix` "measured_" for its output, "input_measured_"
        for its input."""
        return cls(**{f.name: float(values[prefix + f.name]) for f in fields(cls)})


@dataclass
class Report:
    """Everything about one conversion; `as_dict` is the JSON document."""

    input: str | None
    status: Literal["ok", "failed", "skipped"] = "ok"
    error: str | None = None
    output: str | None = None
    variant: str | None = None
    mode: Mode | None = None
    skeleton: dict[str, Any] = field(default_factory=dict)
    """embedded, file, hints, template, embedding_cost and up_axis (embedded only), saved."""
    parameters: dict[str, Any] = field(default_factory=dict)
    received: dict[str, float] = field(default_factory=dict)
    mesh: dict[str, Any] = field(default_factory=dict)
    marks: dict[str, Any] = field(default_factory=dict)
    achieved: dict[str, float] = field(default_factory=dict)
    measured: dict[str, Any] = field(default_factory=dict)
    quality: dict[str, Any] = field(default_factory=dict)
    filter: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    pictures: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    """What could not be written as asked (the writers' limits), one sentence each."""
    rig: dict[str, Any] = field(default_factory=dict)
    """A rigged input's conversion (sdstylize.rig.RigReport): mapping, weights, joints."""
    key: str | None = None
    """What the outputs depend on (input, skeleton, settings): --resume compares it."""
    resumed: bool = False
    """Set in memory when a --resume found this report done; never written as True."""

    def as_dict(self) -> dict[str, Any]:
        document = _plain(asdict(self))
        document.pop("resumed")
        return {"format": FORMAT, "version": VERSION, **document}

    def to_json(self) -> str:
        return json.dumps(self.as_dict(), indent=2, allow_nan=False) + "\n"

    def write(self, path: str | os.PathLike[str]) -> Path:
        """Write the JSON report atomically."""
        return write_bytes_atomic(Path(path), self.to_json().encode())

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> Report:
        document = json.loads(Path(path).read_text())
        if document.get("format") != FORMAT:
            raise ValueError(f"{path} is not an sdstylize report")
        if document.get("version") != VERSION:
            raise ValueError(f"{path} is a version {document.get('version')} report")
        document.pop("format")
        document.pop("version")
        return cls(**document)

    def row(self) -> dict[str, Any]:
        """The CSV summary's columns for this report."""
        output = self.measured.get("output", {})
        row: dict[str, Any] = {
            "input": self.input,
            "variant": self.variant or "",
            "status": self.status,
            "error": self.error or "",
            "output": self.output or "",
            "mode": self.mode or "",
            "vertices": self.mesh.get("vertices", ""),
            "faces": self.mesh.get("faces", ""),
        }
        row |= {f"param_{k}": self.parameters.get(k, "") for k in Parameters.names()}
        embedded = self.skeleton.get("embedded")
        row |= {
            "skeleton": "" if embedded is None else "embedded" if embedded else "file",
            "skeleton_template": self.skeleton.get("template", ""),
            "embedding_cost": self.skeleton.get("embedding_cost", ""),
            "up_axis": self.skeleton.get("up_axis", ""),
            "achieved_head_proportion": self.achieved.get("head_proportion", ""),
            "measured_head_proportion": output.get("head_proportion", ""),
            "measured_height": output.get("height", ""),
            "measured_head_height": output.get("head_height", ""),
            "measured_body_width": output.get("body_width", ""),
            "inverted_faces": self.quality.get("inverted_faces", ""),
            "marked_faces": self.marks.get("faces", ""),
            "time_embedding": self.timings.get("embedding", ""),
            "time_total": self.timings.get("total", ""),
            "resumed": self.resumed,
        }
        return row


def summary_csv(reports: list[Report]) -> str:
    """One CSV row per report; the columns are the union over the reports, in first-seen
    order (parameters may differ between sweep variants)."""
    rows = [r.row() for r in reports]
    columns: dict[str, None] = {}
    for row in rows:
        columns |= dict.fromkeys(row)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(columns), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _cell(v) for k, v in row.items()})
    return buffer.getvalue()


def _cell(value: Any) -> Any:
    if value is None:
        return ""
    return f"{value:.6g}" if isinstance(value, float) else value


def _plain(value: Any) -> Any:
    """JSON-ready: numpy scalars to Python, NaN/inf to None (JSON has neither)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value
