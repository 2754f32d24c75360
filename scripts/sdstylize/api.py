"""The Python API: `stylize` one mesh, or `prepare` it once and `run` it with many parameters.

    import sdstylize
    result = sdstylize.stylize("hero.ply", "out/hero.ply", head_proportion=2.0)
    result.report.measured["output"]["head_proportion"]

Preparing does everything that does not depend on the proportions and factors: reading the
mesh, finding its skeleton file (or choosing the automatic skeleton), mapping the marks to
faces, decimating (--target-faces) or building the proxy (big meshes). Each `run` then copies
the prepared mesh, selects the marks and applies the filter, which embeds the skeleton if there
is no file and saves the skeleton it used for the layer to read back (`Result.skeleton`). The
filter keeps its embedding and factorization between runs on the same mesh, so a sweep over
proportions or factors re-solves in milliseconds.
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pymeshlab
from numpy.typing import NDArray

from . import FILTER, decimate, geometry, load, meshio, pictures
from . import marks as _marks
from . import proxy as _proxy
from .params import TEMPLATES, UP_AXES, ParameterError, Parameters
from .report import Measured, Mode, Report
from .skeleton import Skeleton, SkeletonSource, find_skeleton

MeshSource = str | os.PathLike[str] | pymeshlab.Mesh
Marks = Sequence[_marks.MarkSource] | NDArray[np.bool_] | NDArray[np.int64]
ProxyChoice = Literal["auto", "on", "off"]


class FilterError(RuntimeError):
    """The SD filter refused the input (a parameter out of its range, a bad skeleton or hints
    file, a skeleton that does not fit the mesh, a mesh no template fits plausibly...); the
    message is the filter's (it names the fix)."""


@dataclass
class Result:
    """The output mesh (the current mesh of `meshes`) and the conversion's report.

    Keep the Result while you use `mesh`: the MeshSet owns it, and a pymeshlab Mesh whose
    set is gone is a dangling view (pymeshlab raises "Lack of Compactness" on it).
    """

    meshes: pymeshlab.MeshSet
    report: Report
    skeleton: Skeleton
    """The skeleton the filter used, embedded or from its file, as the filter saved it."""
    input_mesh: tuple[NDArray[np.float64], NDArray[np.int64]]
    attributes: dict[str, bool]
    """The optional attributes the input had: the ones written with the output."""
    input_colors: NDArray[np.float64] | None = None
    source: pymeshlab.MeshSet | None = field(default=None, repr=False)
    """The input's MeshSet: it owns the texture images that go with the output."""

    @property
    def mesh(self) -> pymeshlab.Mesh:
        return self.meshes.current_mesh()

    def save(self, path: str | os.PathLike[str]) -> list[Path]:
        """Write the output mesh atomically (colours, texture coordinates and textures with
        it, as far as the format holds them); the report records the path."""
        start = time.perf_counter()
        if self.report.input is not None and meshio.same_file(self.report.input, path):
            raise meshio.MeshIOError(
                f"refusing to overwrite the input {path}: choose another output path"
            )
        textures = None if self.source is None else self.source.current_mesh().textures()
        written = meshio.save_mesh(
            self.meshes, path, self.attributes, textures, self.report.warnings
        )
        self.report.output = str(Path(path))
        self.report.files = [str(p) for p in written]
        self.report.timings["save"] = time.perf_counter() - start
        return written

    def save_skeleton(self, path: str | os.PathLike[str]) -> Path:
        """Write the skeleton the filter used as a skeleton file, atomically: fixed by hand if
        need be, it is the input's skeleton for the next runs (``skeleton=``, or
        ``<stem>.skeleton.json`` beside the input). The report records the path."""
        written = meshio.write_bytes_atomic(Path(path), self.skeleton.text.encode())
        self.report.skeleton["saved"] = str(written)
        return written

    def picture(self, path: str | os.PathLike[str]) -> Path:
        """Write the before/after picture (front, side, three-quarter views), the skeleton
        used drawn over the input, where it can be checked."""
        start = time.perf_counter()
        after = (self.mesh.vertex_matrix(), self.mesh.face_matrix())
        colors = (self.input_colors, pictures.vertex_colors(self.mesh, self.attributes))
        written = pictures.before_after(self.input_mesh, after, self.skeleton, path, colors)
        self.report.pictures.append(str(written))
        self.report.timings["pictures"] = time.perf_counter() - start
        return written


@dataclass
class Prepared:
    """A mesh ready to be stylized with any parameters (see `prepare`)."""

    path: Path | None
    source: pymeshlab.MeshSet
    skeleton: SkeletonSource
    mode: Mode
    solve_set: pymeshlab.MeshSet
    """Owns the mesh the filter runs on: the input's set, or the decimated mesh or proxy."""
    marked: NDArray[np.bool_]
    solve_marked: NDArray[np.bool_]
    mark_sources: list[str]
    proxy: _proxy.Proxy | None
    attributes: dict[str, bool]
    timings: dict[str, float] = field(default_factory=dict)
    _quality_proxy: pymeshlab.MeshSet | None = field(default=None, repr=False)

    @property
    def input_mesh(self) -> pymeshlab.Mesh:
        return self.source.current_mesh()

    @property
    def solve_mesh(self) -> pymeshlab.Mesh:
        return self.solve_set.current_mesh()

    def run(self, parameters: Parameters | None = None, **changes: Any) -> Result:
        """Stylize with `parameters` (default: the filter's defaults) changed by `changes`."""
        load()
        start = time.perf_counter()
        parameters = (parameters or Parameters()).with_values(**changes)
        # The filter checks this too, but cannot see it: copying the mesh into a MeshSet
        # (below) gives it a vertex quality of zeros.
        if parameters.use_quality_as_importance and not self.attributes["vertex_quality"]:
            raise ParameterError(
                "use_quality_as_importance needs per-vertex quality, and the mesh has none: "
                "paint or compute a vertex quality (0 keeps a detail) and save it with the mesh"
            )
        meshes = pymeshlab.MeshSet()
        meshes.add_mesh(self._solve_mesh(parameters.use_quality_as_importance))
        _marks.select(meshes, self.solve_marked)
        solve_start = time.perf_counter()
        # The filter is the only source of the skeleton (embedded, or read and checked from
        # its file): it saves the one it used, which is read back here.
        with tempfile.TemporaryDirectory(prefix="sdstylize-") as scratch:
            saved = Path(scratch) / "skeleton.json"
            kwargs = parameters.filter_kwargs(
                skeleton_file=_path_or_empty(self.skeleton.file),
                skeleton_hints=_path_or_empty(self.skeleton.hints),
                save_skeleton_file=str(saved),
            )
            with meshio.refusals_as(lambda e: _filter_error(e, parameters)):
                values = meshes.apply_filter(FILTER, **kwargs)
            skeleton = Skeleton.parse(saved.read_text())
        timings = {
            "filter": time.perf_counter() - solve_start,
            # The filter's own measure, within "filter"; 0 when it reused its embedding.
            "embedding": float(values["time_embedding"]),
        }
        if self.proxy is not None:
            transfer_start = time.perf_counter()
            full = self.input_mesh
            moved = self.proxy.carry(full.vertex_matrix(), meshes.current_mesh().vertex_matrix())
            meshes = pymeshlab.MeshSet()
            meshes.add_mesh(full)
            _proxy.set_positions(meshes, moved)
            timings["transfer"] = time.perf_counter() - transfer_start
        report = self._report(parameters, values, meshes.current_mesh())
        report.timings = {**self.timings, **timings, "run": time.perf_counter() - start}
        input_mesh = (self.input_mesh.vertex_matrix(), self.input_mesh.face_matrix())
        colors = pictures.vertex_colors(self.input_mesh, self.attributes)
        return Result(meshes, report, skeleton, input_mesh, self.attributes, colors, self.source)

    def _solve_mesh(self, with_quality: bool) -> pymeshlab.Mesh:
        """The mesh the filter runs on; a proxy gets the input's vertex quality on demand."""
        if not (with_quality and self.proxy is not None and self.attributes["vertex_quality"]):
            return self.solve_mesh
        if self._quality_proxy is None:
            self._quality_proxy = decimate.carry_attributes(
                self.input_mesh, self.proxy.vertices, self.proxy.faces, face_attributes=False
            )
        return self._quality_proxy.current_mesh()

    def _report(
        self, parameters: Parameters, values: dict[str, Any], output: pymeshlab.Mesh
    ) -> Report:
        source = self.input_mesh
        # The filter measures the mesh it solves: the proxy's input and output in proxy mode.
        measured_on = {"direct": "output", "decimated": "output", "proxy": "proxy"}[self.mode]
        return Report(
            input=None if self.path is None else str(self.path),
            mode=self.mode,
            skeleton=_skeleton_report(self.skeleton, values),
            parameters=parameters.as_dict(),
            received=parameters.as_received(),
            mesh={
                "vertices": source.vertex_number(),
                "faces": source.face_number(),
                "output_vertices": output.vertex_number(),
                "output_faces": output.face_number(),
                "solved_vertices": self.solve_mesh.vertex_number(),
                "solved_faces": self.solve_mesh.face_number(),
                "attributes": self.attributes,
                "textures": sorted(output.textures()),
            },
            marks={
                "sources": self.mark_sources,
                "faces": int(self.marked.sum()),
                "solved_faces": int(self.solve_marked.sum()),
                "marked_vertices": int(values["marked_vertices"]),
            },
            achieved={
                name: float(values[name])
                for name in ("head_proportion", "body_to_feet_proportion", "body_width_proportion")
            },
            measured={
                "ratios_measured_on": measured_on,
                "input": asdict(Measured.from_filter(values, "input_measured_")),
                "output": asdict(Measured.from_filter(values, "measured_")),
                "input_skeleton": {
                    name: float(values[f"input_{name}"])
                    for name in (
                        "head_proportion",
                        "body_to_feet_proportion",
                        "body_width_proportion",
                    )
                },
            },
            quality={
                "inverted_faces": int(values["inverted_faces"]),
                "relative_residual": float(values["relative_residual"]),
                "reused_factorization": bool(values["reused_factorization"]),
            },
            # The target skeleton's joints and bone maps (arrays) are the rig path's; the
            # numbers stay.
            filter={
                k: (v if isinstance(v, (bool, int, str)) else float(v))
                for k, v in values.items()
                if not isinstance(v, np.ndarray)
            },
        )


def prepare(
    source: MeshSource,
    *,
    skeleton: str | os.PathLike[str] | None = None,
    skeleton_hints: str | os.PathLike[str] | None = None,
    marks: Marks | None = None,
    target_faces: int | None = None,
    proxy: ProxyChoice = "auto",
    proxy_faces: int = _proxy.DEFAULT_FACES,
    skeleton_dirs: Sequence[str | os.PathLike[str]] = (),
) -> Prepared:
    """Read and prepare a mesh for stylization.

    `source` is a mesh file (any format pymeshlab reads) or a pymeshlab.Mesh. `skeleton` is
    its skeleton file; None looks for ``<stem>.skeleton.json`` beside the mesh and in
    `skeleton_dirs`, and when there is none the filter embeds the skeleton automatically
    (the parameters `template` and `up_axis` guide it). `skeleton_hints` is a MeshLab
    picked-points file (.pp) whose points are named after template joints: the automatic
    skeleton keeps those joints there (SkeletonError if a skeleton file is given or found).
    `marks` are the signature marks: mark sources (sdstylize.marks), or an array of booleans
    per face or of face indices; they are added to the mesh's own face selection.
    `target_faces` decimates the mesh first: the output is the low-poly mesh. `proxy` "auto"
    stylizes meshes of at least 500,000 vertices through a proxy of `proxy_faces` faces and
    carries the deformation back to every vertex; "on" always does, "off" never.
    """
    timings: dict[str, float] = {}
    start = time.perf_counter()
    if proxy not in ("auto", "on", "off"):
        raise ValueError(f'proxy must be "auto", "on" or "off", not {proxy!r}')
    if target_faces is not None and proxy == "on":
        raise ValueError(
            "target_faces and proxy='on' exclude each other: target_faces outputs the "
            "decimated mesh, the proxy mode the full one; choose one"
        )
    path = None if isinstance(source, pymeshlab.Mesh) else Path(source)
    # Before reading the mesh: contradictory skeleton sources fail at once.
    skeleton_source = find_skeleton(
        path, skeleton, tuple(Path(d) for d in skeleton_dirs), skeleton_hints
    )
    if isinstance(source, pymeshlab.Mesh):
        attributes = meshio.attributes_of(source)  # before the copy enables every attribute
        meshset = pymeshlab.MeshSet()
        meshset.add_mesh(source)
    else:
        meshset = meshio.load_mesh(source)
        attributes = meshio.attributes_of(meshset.current_mesh())
    timings["load"] = time.perf_counter() - start

    mark_start = time.perf_counter()
    mesh = meshset.current_mesh()
    marked = mesh.face_selection_array().astype(bool)
    descriptions = ["the mesh's own face selection"] if marked.any() else []
    if marks is not None:
        marked |= _marks.marked_faces(mesh, marks)
        if isinstance(marks, np.ndarray):
            descriptions.append(f"{len(marks)} given marks")
        else:
            descriptions += [m.describe() for m in marks]
    timings["marks"] = time.perf_counter() - mark_start

    prepare_start = time.perf_counter()
    vertices = mesh.vertex_matrix()
    faces = mesh.face_matrix().astype(np.int64)
    the_proxy = None
    if target_faces is not None:
        mode: Mode = "decimated"
        low_vertices, low_faces = decimate.simplify(vertices, faces, target_faces)
        solve_set = decimate.carry_attributes(mesh, low_vertices, low_faces)
        solve_marked = _carry_marks(marked, vertices, faces, low_vertices, low_faces)
    elif proxy == "on" or (proxy == "auto" and len(vertices) >= _proxy.AUTO_VERTICES):
        mode = "proxy"
        the_proxy = _proxy.Proxy.build(vertices, faces, proxy_faces)
        # Quality is carried only when a run asks for it (see Prepared.run): at a million
        # vertices the nearest-vertex search costs a second.
        solve_set = pymeshlab.MeshSet()
        solve_set.add_mesh(pymeshlab.Mesh(the_proxy.vertices, the_proxy.faces.astype(np.int32)))
        solve_marked = _carry_marks(marked, vertices, faces, the_proxy.vertices, the_proxy.faces)
    else:
        mode = "direct"
        solve_set = meshset
        solve_marked = marked
    timings["prepare"] = time.perf_counter() - prepare_start
    return Prepared(
        path=path,
        source=meshset,
        skeleton=skeleton_source,
        mode=mode,
        solve_set=solve_set,
        marked=marked,
        solve_marked=solve_marked,
        mark_sources=descriptions,
        proxy=the_proxy,
        attributes=attributes,
        timings=timings,
    )


def stylize(
    source: MeshSource,
    out: str | os.PathLike[str] | None = None,
    *,
    skeleton: str | os.PathLike[str] | None = None,
    skeleton_hints: str | os.PathLike[str] | None = None,
    marks: Marks | None = None,
    parameters: Parameters | None = None,
    target_faces: int | None = None,
    proxy: ProxyChoice = "auto",
    proxy_faces: int = _proxy.DEFAULT_FACES,
    picture: str | os.PathLike[str] | None = None,
    **params: Any,
) -> Result:
    """Stylize one mesh; write it to `out` (atomically) and its before/after to `picture` if
    given. `params` are the filter's parameters by keyword (see sdstylize.Parameters), on top
    of `parameters`; `skeleton` and `skeleton_hints` are `prepare`'s. Returns the output mesh,
    the skeleton used (`Result.save_skeleton` writes it) and the report.

    Raises ParameterError, SkeletonError (hints next to a skeleton file), MarksError,
    MeshIOError or FilterError (the filter's refusal: a parameter out of range, a bad
    skeleton, no plausible automatic skeleton...), each with a message that names the problem
    and the fix.
    """
    start = time.perf_counter()
    chosen = (parameters or Parameters()).with_values(**params)
    if not isinstance(source, pymeshlab.Mesh):
        from . import rig  # glTF reading only when asked for

        if rig.is_rigged(source):
            raise meshio.MeshIOError(
                f"{source} is a rigged character: sdstylize.rig.convert({str(source)!r}, OUT) "
                "converts it with its rig and animations (OUT .glb, .gltf or .vrm)"
            )
    if out is not None:
        meshio.check_writable_suffix(out)
        if not isinstance(source, pymeshlab.Mesh) and meshio.same_file(source, out):
            raise meshio.MeshIOError(
                f"refusing to overwrite the input {out}: choose another output path"
            )
    prepared = prepare(
        source,
        skeleton=skeleton,
        skeleton_hints=skeleton_hints,
        marks=marks,
        target_faces=target_faces,
        proxy=proxy,
        proxy_faces=proxy_faces,
    )
    result = prepared.run(chosen)
    if out is not None:
        result.save(out)
    if picture is not None:
        result.picture(picture)
    result.report.timings["total"] = time.perf_counter() - start
    return result


def _carry_marks(
    marked: NDArray[np.bool_],
    vertices: NDArray[np.float64],
    faces: NDArray[np.int64],
    new_vertices: NDArray[np.float64],
    new_faces: NDArray[np.int64],
) -> NDArray[np.bool_]:
    """Marks on a decimated mesh: each new face takes the mark of the nearest old face."""
    if not marked.any():
        return np.zeros(len(new_faces), dtype=bool)
    nearest = geometry.nearest_faces_by_centroid(vertices, faces, new_vertices, new_faces)
    return marked[nearest]


def _path_or_empty(path: Path | None) -> str:
    """A file parameter of the filter: the path, or "" for none."""
    return "" if path is None else str(path)


def _skeleton_report(source: SkeletonSource, values: dict[str, Any]) -> dict[str, Any]:
    """The report's skeleton: where it came from, its template and, embedded, how well it fit
    (the filter's cost: 0 to about 0.3 on characters; it refuses above 0.6) and the up axis."""
    embedded = bool(values["skeleton_embedded"])
    return {
        "embedded": embedded,
        "file": None if source.file is None else str(source.file),
        "hints": None if source.hints is None else str(source.hints),
        "template": TEMPLATES[int(values["skeleton_template"])],
        "embedding_cost": float(values["embedding_cost"]) if embedded else None,
        "up_axis": UP_AXES[int(values["up_axis"])] if embedded else None,
        "saved": None,
    }


def _filter_error(refusal: BaseException, parameters: Parameters) -> FilterError:
    """The filter's own message, without pymeshlab's "Failed to apply filter" preamble; an
    enum value the filter does not have (pymeshlab refuses it before the filter runs, without
    naming the parameter) is said to be the template's or the up axis's."""
    message = meshio.one_line(refusal)
    if isinstance(refusal, pymeshlab.InvalidEnumException):
        for name in ("template", "up_axis"):
            value = getattr(parameters, name)
            if f"Enum '{value}' not found" in message:
                return FilterError(f"{name} {value!r} is not one of the filter's ({message})")
        return FilterError(message)
    marker = "Details: "
    return FilterError(message.split(marker, 1)[1] if marker in message else message)
