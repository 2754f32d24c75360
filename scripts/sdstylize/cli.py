"""The `sdstylize` command: one mesh, a batch, or a saved MeshLab filter script.

    sdstylize IN -o OUT [--head-proportion 2 ...]        one mesh (a list of values: a sweep)
    sdstylize batch DIR -o OUTDIR [--workers N] [...]     every mesh of a folder
    sdstylize run-mlx SCRIPT IN -o OUT                    a MeshLab .mlx filter script
    sdstylize skeleton-from-rig IN -o OUT.skeleton.json   a rigged character's skeleton file

A rigged .gltf/.glb/.vrm input (one with a skinned mesh) goes through the rig path
(sdstylize.rig): the output is the same kind of file, rigged and animatable.

Exit status: 0 when everything converted, 1 when a mesh (or variant) failed, 2 for a usage
error.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import batch, meshio, mlx, plugin_origin, rig, sweep
from .marks import (
    BoxMarks,
    ColorMarks,
    FaceIndexMarks,
    MarksError,
    MarkSource,
    PickedPointsMarks,
    SphereMarks,
)
from .params import TEMPLATES, UP_AXES, ParameterError, Parameters
from .proxy import AUTO_VERTICES, DEFAULT_FACES
from .report import Report, summary_csv

_COMMANDS = ("batch", "run-mlx", "skeleton-from-rig")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `sdstylize` console script; returns the exit status."""
    args = list(sys.argv[1:] if argv is None else argv)
    command = args[0] if args and args[0] in _COMMANDS else None
    try:
        if command == "batch":
            return _batch(args[1:])
        if command == "run-mlx":
            return _run_mlx(args[1:])
        if command == "skeleton-from-rig":
            return _skeleton_from_rig(args[1:])
        return _single(args)
    except KeyboardInterrupt:
        print(
            "sdstylize: interrupted (finished outputs are complete; --resume goes on)",
            file=sys.stderr,
        )
        return 130


class _VersionAction(argparse.Action):
    """--version: the package's version and the plugin it loads (which one, from where)."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: Any) -> None:
        kwargs.update(nargs=0, default=argparse.SUPPRESS)
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, *_: Any) -> None:
        try:
            version = importlib.metadata.version("sdstylize")
        except importlib.metadata.PackageNotFoundError:
            version = "(not installed)"
        try:
            origin, path = plugin_origin()
            plugin = f"plugin from {origin}: {path}"
        except FileNotFoundError as error:
            plugin = str(error)
        print(f"sdstylize {version}\n{plugin}")
        parser.exit()


def _single_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sdstylize",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Turn a character mesh into its SD (super-deformed, chibi) version.",
        epilog="other commands:\n"
        "  sdstylize batch DIR -o OUTDIR ...   every mesh of a folder (sdstylize batch -h)\n"
        "  sdstylize run-mlx SCRIPT IN -o OUT  a saved MeshLab filter script\n\n"
        "A list of values for a parameter (--head-proportion 1.5,2,2.5,3) is a sweep: every\n"
        "combination is written as OUT-STEM.NAME-VALUE.EXT, with a contact sheet\n"
        "OUT-STEM.sweep.png. Besides OUT come OUT-STEM.report.json and the before/after\n"
        "picture OUT-STEM.png, the skeleton drawn over the input.\n\n"
        "The skeleton: IN-STEM.skeleton.json beside the mesh, or --skeleton FILE; without\n"
        "one the filter embeds its biped or quadruped template automatically, and the\n"
        "skeleton it found is written as OUT-STEM.skeleton.json: check it in the picture,\n"
        "fix it by hand if need be, and reuse it with --skeleton (or put it beside the mesh\n"
        "as IN-STEM.skeleton.json). When no template fits plausibly, the filter says so:\n"
        "pin some joints with --skeleton-hints, or set --template or --up-axis.",
    )
    parser.add_argument(
        "--version",
        action=_VersionAction,
        help="print the version and the plugin that runs (the installed package's, else the "
        "build tree's), then exit",
    )
    parser.add_argument("input", type=Path, help="the mesh (any format pymeshlab reads)")
    parser.add_argument(
        "-o", "--output", type=Path, required=True, help="the output mesh (format by suffix)"
    )
    skeleton = _add_skeleton_group(parser)
    skeleton.add_argument(
        "--skeleton",
        type=Path,
        metavar="FILE",
        help="the skeleton file (default: IN-STEM.skeleton.json beside the mesh if there is "
        "one, else the automatic skeleton)",
    )
    skeleton.add_argument(
        "--skeleton-hints",
        type=Path,
        metavar="FILE.pp",
        help="MeshLab picked points (Edit > PickPoints, saved as .pp) named after template "
        "joints (pelvis, head_top, l_hand, r_toe, ...): the automatic skeleton keeps those "
        "joints there and finds the others; not with a skeleton file",
    )
    _add_common(parser)
    return parser


def _add_skeleton_group(parser: argparse.ArgumentParser) -> argparse._ArgumentGroup:
    """The skeleton options; the template and up axis are filter parameters (not swept)."""
    group = parser.add_argument_group(
        "skeleton (a skeleton file, else the filter's automatic skeleton)"
    )
    group.add_argument(
        "--template",
        choices=TEMPLATES,
        help="the skeleton template: auto tries both for the automatic skeleton (and takes "
        "a skeleton file's); biped or quadruped forces one (default auto)",
    )
    group.add_argument(
        "--up-axis",
        choices=UP_AXES,
        help="the axis the character stands along, for the automatic skeleton (default auto: "
        "detected; write --up-axis=-Z for a negative axis)",
    )
    return group


def _batch_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sdstylize batch",
        description="Convert every mesh of a folder. Each mesh gets OUTDIR/STEM.EXT, "
        "STEM.report.json and STEM.png, and a mesh without a skeleton file (STEM.skeleton.json "
        "beside it or in a --skeleton-dir) its automatic skeleton as OUTDIR/STEM.skeleton.json, "
        "to fix and put beside the mesh; the batch, summary.csv and contact_sheet.png. A mesh "
        "that fails (one no skeleton template fits plausibly, say: run it alone with "
        "--skeleton-hints) is reported and the batch goes on; the exit status is 1 if any "
        "failed.",
    )
    parser.add_argument("directory", type=Path, help="folder of meshes (not recursive)")
    parser.add_argument("-o", "--output", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--workers",
        type=_positive_int,
        default=os.cpu_count() or 1,
        help="worker processes (default: one per core)",
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="skip meshes whose reports say they are done with the same input and settings",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask scheduler (tcp://HOST:PORT) instead of local workers; the "
        "workers must see DIR and OUTDIR at the same paths",
    )
    parser.add_argument(
        "--format",
        metavar="EXT",
        help=f"output format for every mesh, one of {', '.join(sorted(meshio.WRITE_SUFFIXES))} "
        "(default: each input's own)",
    )
    skeleton = _add_skeleton_group(parser)
    skeleton.add_argument(
        "--skeleton-dir",
        type=Path,
        action="append",
        default=[],
        metavar="DIR",
        help="also look for STEM.skeleton.json here (repeatable)",
    )
    _add_common(parser)
    return parser


def _add_common(parser: argparse.ArgumentParser) -> None:
    params = parser.add_argument_group(
        "filter parameters (the filter's keywords; a comma-separated list is a sweep; the "
        "filter refuses a value outside its range and says which)"
    )
    for name in Parameters.float_names():
        params.add_argument(
            f"--{name.replace('_', '-')}",
            dest=name,
            metavar="VALUES",
            help=Parameters.help(name).replace("%", "%%"),
        )
    params.add_argument(
        "--use-quality-as-importance",
        action="store_true",
        help=Parameters.help("use_quality_as_importance"),
    )
    marks = parser.add_argument_group(
        "signature marks (the faces stretch/enlarge act on; several sources are united)"
    )
    marks.add_argument(
        "--marks-color",
        metavar="COLOR",
        help="faces painted this colour (#rrggbb or R,G,B): face colour if the mesh has it, "
        "else faces whose three vertices have it",
    )
    marks.add_argument(
        "--marks-tolerance",
        type=int,
        metavar="N",
        help="per-channel colour tolerance in 0-255 for --marks-color (default 8)",
    )
    marks.add_argument(
        "--marks-faces", type=Path, metavar="FILE", help="file of 0-based face indices"
    )
    marks.add_argument(
        "--marks-box",
        metavar="X0,Y0,Z0,X1,Y1,Z1",
        help="the faces entirely inside this axis-aligned box (write --marks-box=-1,... "
        "when the first number is negative)",
    )
    marks.add_argument(
        "--marks-sphere",
        metavar="X,Y,Z,R",
        help="the faces entirely inside this ball (--marks-sphere=-1,... when X is negative)",
    )
    marks.add_argument(
        "--marks-pp",
        type=Path,
        metavar="FILE",
        help="MeshLab picked points (.pp): the faces within --marks-radius of each point",
    )
    marks.add_argument(
        "--marks-radius",
        type=float,
        metavar="R",
        help="radius for --marks-pp in mesh units (default: 2%% of the bounding-box diagonal)",
    )
    size = parser.add_argument_group("big meshes")
    size.add_argument(
        "--target-faces",
        type=_positive_int,
        metavar="N",
        help="decimate to about N faces first: the output is the low-poly SD mesh",
    )
    size.add_argument(
        "--proxy",
        choices=("auto", "on", "off"),
        default="auto",
        help=f"stylize a decimated proxy and carry the deformation to every vertex: auto = for "
        f"meshes of at least {AUTO_VERTICES:,} vertices (default auto)",
    )
    size.add_argument(
        "--proxy-faces",
        type=_positive_int,
        default=DEFAULT_FACES,
        metavar="N",
        help=f"the proxy's face count (default {DEFAULT_FACES:,})",
    )
    parser.add_argument(
        "--no-pictures", action="store_true", help="skip the before/after pictures and sheets"
    )
    rigged = parser.add_argument_group(
        "rigged characters (.gltf, .glb, .vrm with a skinned mesh: the output is rigged too)"
    )
    rigged.add_argument(
        "--weights",
        choices=("auto", "skin", "heat"),
        default="auto",
        help="the bone weights: the rig's skin weights summed per template bone (skin), or "
        "the filter's heat weights (heat); auto = skin when the rig maps onto the template",
    )
    rigged.add_argument(
        "--rig-map",
        type=Path,
        metavar="FILE",
        help='a mapping file for rigs named otherwise: {"format": "sdstylize-rig-map", '
        '"version": 1, "bones": {"hips": "JOINT", "leftUpperArm": "JOINT", ...}} (VRM '
        "humanoid bone names)",
    )


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, not {value}")
    return value


def _settings(
    args: argparse.Namespace, parser: argparse.ArgumentParser
) -> tuple[Parameters, dict[str, list[float]], tuple[MarkSource, ...]]:
    """The base parameters, the sweep grid and the marks; usage errors exit with status 2."""
    try:
        base: dict[str, object] = {}
        grid: dict[str, list[float]] = {}
        for name in Parameters.float_names():
            text = getattr(args, name)
            if text is None:
                continue
            values = sweep.parse_values(name, text)
            if len(values) == 1:
                base[name] = values[0]
            else:
                grid[name] = values
        for name in ("template", "up_axis"):
            if getattr(args, name) is not None:
                base[name] = getattr(args, name)
        base["use_quality_as_importance"] = args.use_quality_as_importance
        parameters = Parameters(**base)  # type: ignore[arg-type]
        return parameters, grid, _marks(args, parser)
    except (ParameterError, MarksError) as error:
        parser.error(str(error))


def _marks(args: argparse.Namespace, parser: argparse.ArgumentParser) -> tuple[MarkSource, ...]:
    if args.marks_tolerance is not None and args.marks_color is None:
        parser.error("--marks-tolerance applies to --marks-color, which is not given")
    if args.marks_radius is not None and args.marks_pp is None:
        parser.error("--marks-radius applies to --marks-pp, which is not given")
    sources: list[MarkSource] = []
    if args.marks_color is not None:
        tolerance = 8 if args.marks_tolerance is None else args.marks_tolerance
        sources.append(ColorMarks(_color(args.marks_color, parser), tolerance))
    if args.marks_faces is not None:
        sources.append(FaceIndexMarks.from_file(args.marks_faces))
    if args.marks_box is not None:
        box = _floats(args.marks_box, 6, "--marks-box", parser)
        sources.append(BoxMarks(tuple(box[:3]), tuple(box[3:])))  # type: ignore[arg-type]
    if args.marks_sphere is not None:
        ball = _floats(args.marks_sphere, 4, "--marks-sphere", parser)
        sources.append(SphereMarks(tuple(ball[:3]), ball[3]))  # type: ignore[arg-type]
    if args.marks_pp is not None:
        sources.append(PickedPointsMarks.from_file(args.marks_pp, args.marks_radius))
    return tuple(sources)


def _color(text: str, parser: argparse.ArgumentParser) -> tuple[int, int, int]:
    value = text.strip()
    if value.startswith("#") and len(value) == 7:
        try:
            return tuple(int(value[i : i + 2], 16) for i in (1, 3, 5))  # type: ignore[return-value]
        except ValueError:
            pass
    parts = value.split(",")
    if len(parts) == 3 and all(p.strip().isdigit() for p in parts):
        return tuple(int(p) for p in parts)  # type: ignore[return-value]
    parser.error(f"--marks-color: {text!r} is not #rrggbb or R,G,B (integers 0-255)")


def _floats(text: str, count: int, option: str, parser: argparse.ArgumentParser) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count:
        parser.error(f"{option}: expected {count} comma-separated numbers, got {text!r}")
    return values


def _job_for(
    args: argparse.Namespace,
    parameters: Parameters,
    grid: dict[str, list[float]],
    marks: tuple[MarkSource, ...],
    source: Path,
    out_dir: Path,
    stem: str,
    suffix: str,
    skeleton: Path | None,
    skeleton_dirs: tuple[Path, ...],
    skeleton_hints: Path | None,
) -> batch.Job:
    return batch.Job(
        input=source,
        out_dir=out_dir,
        stem=stem,
        suffix=suffix,
        parameters=parameters,
        grid=grid,
        skeleton=skeleton,
        skeleton_dirs=skeleton_dirs,
        skeleton_hints=skeleton_hints,
        marks=marks,
        target_faces=args.target_faces,
        proxy=args.proxy,
        proxy_faces=args.proxy_faces,
        pictures=not args.no_pictures,
        weights=args.weights,
        rig_map=args.rig_map,
    )


def _check_sizes(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    if args.target_faces is not None and args.proxy == "on":
        parser.error(
            "--target-faces and --proxy on exclude each other: --target-faces outputs the "
            "decimated mesh, the proxy mode the full one"
        )


def _single(argv: Sequence[str]) -> int:
    parser = _single_parser()
    args = parser.parse_args(argv)
    _check_sizes(args, parser)
    parameters, grid, marks = _settings(args, parser)
    out: Path = args.output
    try:
        if rig.is_rigged(args.input):
            if out.suffix.lower() not in (".glb", ".gltf", ".vrm"):
                parser.error(f"{args.input} is rigged: write it as .glb, .gltf or .vrm")
        else:
            meshio.check_writable_suffix(out)
        job = _job_for(
            args,
            parameters,
            grid,
            marks,
            args.input,
            out.parent,
            out.stem,
            out.suffix,
            args.skeleton,
            (),
            args.skeleton_hints,
        )
        batch.plan([args.input], out.parent, lambda _: job)
    except meshio.MeshIOError as error:
        parser.error(str(error))
    reports = [batch.report_from(d) for d in batch.convert(job)]
    for report in reports:
        print(_describe(report))
    if len(reports) > 1:
        path = meshio.write_bytes_atomic(
            out.parent / f"{out.stem}.summary.csv", summary_csv(reports).encode()
        )
        print(f"summary: {path}")
        if job.pictures and job.sheet_path().is_file():
            print(f"sweep sheet: {job.sheet_path()}")
    return 1 if any(r.status == "failed" for r in reports) else 0


def _batch(argv: Sequence[str]) -> int:
    parser = _batch_parser()
    args = parser.parse_args(argv)
    _check_sizes(args, parser)
    parameters, grid, marks = _settings(args, parser)
    suffix: str | None = None
    if args.format is not None:
        suffix = "." + args.format.lower().lstrip(".")
        try:
            meshio.check_writable_suffix(f"x{suffix}")
        except meshio.MeshIOError as error:
            parser.error(str(error))
    try:
        inputs = batch.find_inputs(args.directory)
        if not inputs:
            parser.error(
                f"no mesh in {args.directory} (looked for "
                f"{', '.join(sorted(meshio.READ_SUFFIXES))})"
            )

        def make(source: Path) -> batch.Job:
            own = source.suffix.lower()
            rigged = own in (".gltf", ".glb", ".vrm") and rig.is_rigged(source)
            return _job_for(
                args,
                parameters,
                grid,
                marks,
                source,
                args.output,
                source.stem,
                own if rigged and suffix not in (".gltf", ".glb", ".vrm") else suffix or own,
                None,
                tuple(args.skeleton_dir),
                None,
            )

        jobs = batch.plan(inputs, args.output, make)
    except meshio.MeshIOError as error:
        parser.error(str(error))
    outcome = batch.run_batch(
        jobs,
        args.output,
        workers=args.workers,
        resume=args.resume,
        scheduler=args.scheduler,
        progress=True,
    )
    for report in outcome.failed:
        print(f"FAILED {report.input}: {report.error}", file=sys.stderr)
    done = len(outcome.reports) - len(outcome.failed)
    print(
        f"{done} converted ({outcome.resumed} meshes resumed), {len(outcome.failed)} failed, "
        f"in {outcome.seconds:.1f} s; summary: {outcome.summary}"
        + (f"; contact sheet: {outcome.sheet}" if outcome.sheet else "")
    )
    return 1 if outcome.failed else 0


def _run_mlx(argv: Sequence[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="sdstylize run-mlx",
        description="Apply a saved MeshLab filter script (.mlx) to a mesh; the SD Stylization "
        "plugin is loaded first, so scripts may use it.",
    )
    parser.add_argument("script", type=Path, help="the .mlx filter script")
    parser.add_argument("input", type=Path, help="the mesh")
    parser.add_argument("-o", "--output", type=Path, required=True, help="the output mesh")
    args = parser.parse_args(argv)
    try:
        written, timings, warnings = mlx.run_script(args.script, args.input, args.output)
    except (mlx.ScriptError, meshio.MeshIOError) as error:
        print(f"sdstylize run-mlx: error: {error}", file=sys.stderr)
        return 1
    print(f"wrote {written[-1]} in {sum(timings.values()):.2f} s")
    for warning in warnings:
        print(f"  warning: {warning}")
    return 0


def _skeleton_from_rig(argv: Sequence[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="sdstylize skeleton-from-rig",
        description="Write the skeleton file (the filter's skeleton_file, the MeshLab "
        "dialog's Skeleton file) of a rigged .gltf/.glb/.vrm character: its joints mapped onto "
        "the biped template.",
    )
    parser.add_argument("input", type=Path, help="the rigged character")
    parser.add_argument("-o", "--output", type=Path, required=True, help="the .json to write")
    parser.add_argument("--rig-map", type=Path, metavar="FILE", help="a mapping file")
    args = parser.parse_args(argv)
    try:
        path, skeleton = rig.skeleton_from_rig(args.input, args.output, args.rig_map)
    except rig.RigError as error:
        print(f"sdstylize skeleton-from-rig: error: {error}", file=sys.stderr)
        return 1
    print(f"wrote {path}")
    for joint, source in skeleton.sources.items():
        print(f"  {joint:<11} <- {source}")
    return 0


def _describe(report: Report) -> str:
    variant = f" [{report.variant}]" if report.variant else ""
    if report.status == "failed":
        return f"FAILED {report.input}{variant}: {report.error}"
    if report.rig:
        return _describe_rig(report, variant)
    measured = report.measured["output"]
    asked = report.parameters["head_proportion"]
    return (
        f"wrote {report.output}{variant} ({report.mode}, {report.mesh['output_vertices']:,} "
        f"vertices): head proportion {measured['head_proportion']:.3g} measured "
        f"(asked {asked:g}), height {measured['height']:.4g}, "
        f"{report.quality['inverted_faces']} inverted faces, "
        f"{report.timings.get('total', 0.0):.2f} s; {_describe_skeleton(report.skeleton)}"
        + "".join(f"\n  warning: {w}" for w in report.warnings)
    )


def _describe_skeleton(skeleton: dict[str, Any]) -> str:
    if not skeleton["embedded"]:
        return f"{skeleton['template']} skeleton from {skeleton['file']}"
    return (
        f"embedded {skeleton['template']} skeleton (cost {skeleton['embedding_cost']:.2f}, "
        f"up {skeleton['up_axis']}) written to {skeleton['saved']}"
    )


def _describe_rig(report: Report, variant: str) -> str:
    r = report.rig
    measured = report.measured["output"]
    how = (
        f"{r['skeleton']} skeleton, {r['weights']} weights"
        + (f", {r['convention']}" if r["convention"] else "")
        + (f", sides swapped: {', '.join(r['swapped'])}" if r["swapped"] else "")
    )
    return (
        f"wrote {report.output}{variant} (rigged: {r['joints']} joints, "
        f"{len(r['animations'])} animations, {report.mesh['output_vertices']:,} vertices): "
        f"head proportion {measured['head_proportion']:.3g} measured, height ratio "
        f"{r['height_ratio']:.3g}, {report.quality['inverted_faces']} inverted faces, "
        f"{report.timings.get('total', 0.0):.2f} s; {how}"
        + (f"\n  {r['fallback']}" if r["fallback"] else "")
        + "".join(f"\n  warning: {w}" for w in report.warnings)
    )
