"""Batch conversion: many meshes, one task each, on local worker processes or a Dask cluster.

Every mesh is one `Job`, converted by `convert` wherever it runs: it writes the output mesh
(and, in a sweep, every variant), a JSON report and a before/after picture for each output
into the output folder, and returns the reports. A mesh without a skeleton file gets the
filter's automatic skeleton, written as STEM.skeleton.json beside its output: fixed by hand if
need be and put beside the input, it is that mesh's skeleton next time. A mesh that fails
(one the filter finds no plausible skeleton for, say) gets a report with status "failed" and
the reason; the others go on. Outputs are written atomically (see sdstylize.meshio), so an
interrupted batch leaves no half-written mesh, and `--resume` skips the meshes whose reports
say they are done with the same input, skeleton and settings (the report's `key`).

Local workers are spawned processes (a fresh pymeshlab each, no state forked from the
parent), which isolate the batch from real crashes: a worker that dies (a crash, or killed)
costs the mesh it was converting one retry on a fresh worker, and a mesh that kills two
workers is reported as failed and costs the batch nothing else. A mesh the filter refuses
is only a failed report: the worker goes on with the next mesh (pymeshlab stays safe after a
refusal, see sdstylize.failsafe).

On a Dask cluster (`--scheduler ADDRESS`), the workers must see the input and output
folders at the same paths (a shared file system); the batch checks that first.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import multiprocessing.connection
import os
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from . import meshio, pictures, rig, sweep
from .api import FilterError, prepare
from .marks import MarksError, MarkSource
from .meshio import MeshIOError
from .params import ParameterError, Parameters
from .report import Report, summary_csv
from .skeleton import SUFFIX, SkeletonError, find_skeleton

SUMMARY = "summary.csv"
SHEET = "contact_sheet.png"


@dataclass(frozen=True)
class Job:
    """One mesh to convert, with everything a worker needs (picklable, no open files)."""

    input: Path
    out_dir: Path
    stem: str
    suffix: str
    parameters: Parameters = field(default_factory=Parameters)
    grid: dict[str, list[float]] = field(default_factory=dict)
    skeleton: Path | None = None
    skeleton_dirs: tuple[Path, ...] = ()
    skeleton_hints: Path | None = None
    marks: tuple[MarkSource, ...] = ()
    target_faces: int | None = None
    proxy: str = "auto"
    proxy_faces: int = 50_000
    pictures: bool = True
    weights: str = "auto"  # a rigged input's bone weights (sdstylize.rig)
    rig_map: Path | None = None

    def variants(self) -> list[sweep.Variant]:
        return sweep.expand(self.grid)

    def output(self, variant: sweep.Variant) -> Path:
        return self.out_dir / variant.file_name(self.stem, self.suffix)

    def report_path(self, variant: sweep.Variant) -> Path:
        return self.out_dir / variant.file_name(self.stem, ".report.json")

    def picture_path(self, variant: sweep.Variant) -> Path:
        return self.out_dir / variant.file_name(self.stem, ".png")

    def sheet_path(self) -> Path:
        return self.out_dir / f"{self.stem}.sweep.png"

    def skeleton_path(self) -> Path:
        """Where an automatic skeleton is written (the variants of a sweep share it)."""
        return self.out_dir / f"{self.stem}{SUFFIX}"

    def key(self) -> str:
        """What the outputs depend on: the input's bytes, the skeleton's (its file's, or the
        automatic one's hints) and the settings (template and up_axis among the parameters)."""
        settings = {
            "parameters": self.parameters.as_dict(),
            "grid": self.grid,
            "marks": [m.describe() for m in self.marks],
            "target_faces": self.target_faces,
            "proxy": self.proxy,
            "proxy_faces": self.proxy_faces,
            "suffix": self.suffix,
            "pictures": self.pictures,
            "weights": self.weights,
            "rig_map": None if self.rig_map is None else meshio.file_digest(self.rig_map),
        }
        digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
        digest.update(meshio.file_digest(self.input).encode())
        try:
            source = find_skeleton(
                self.input, self.skeleton, self.skeleton_dirs, self.skeleton_hints
            )
            if source.file is not None:
                digest.update(meshio.file_digest(source.file).encode())
            else:
                digest.update(b"embedded")
                if source.hints is not None:
                    digest.update(meshio.file_digest(source.hints).encode())
        except (SkeletonError, OSError):  # contradictory or unreadable: the conversion says so
            digest.update(b"no skeleton")
        return digest.hexdigest()


def convert(job: Job, key: str | None = None) -> list[dict[str, Any]]:
    """Convert one mesh (every variant of its sweep); return the reports as dicts.

    Never raises for a bad mesh: the failure is the report. The reports are also written
    next to the outputs.
    """
    key = key or job.key()
    if rig.is_rigged(job.input):
        return _convert_rigged(job, key)
    start = time.perf_counter()
    variants = job.variants()
    try:
        prepared = prepare(
            job.input,
            skeleton=job.skeleton,
            skeleton_hints=job.skeleton_hints,
            marks=list(job.marks),
            target_faces=job.target_faces,
            proxy=job.proxy,  # type: ignore[arg-type]
            proxy_faces=job.proxy_faces,
            skeleton_dirs=job.skeleton_dirs,
        )
    except Exception as error:
        return _job_failed(job, key, _reason(error))
    reports, results = [], []
    for variant in variants:
        try:
            result = prepared.run(job.parameters, **variant.values)
            result.report.variant = variant.label or None
            result.report.key = key
            result.save(job.output(variant))
            if result.report.skeleton["embedded"]:
                result.save_skeleton(job.skeleton_path())
            if job.pictures:
                result.picture(job.picture_path(variant))
            results.append(result)
            report = result.report
        except Exception as error:
            report = _failed(job, variant, _reason(error), key)
        report.timings["total"] = time.perf_counter() - start  # since the mesh's job began
        report.write(job.report_path(variant))
        reports.append(report.as_dict())
    if job.pictures and len(variants) > 1 and results:
        sweep.write_sheet(prepared, results, job.grid, job.sheet_path())
    return reports


def _convert_rigged(job: Job, key: str) -> list[dict[str, Any]]:
    """A rigged .gltf/.glb/.vrm: the rig path, one output file per variant."""
    start = time.perf_counter()
    reports = []
    for variant in job.variants():
        try:
            result = rig.convert(
                job.input,
                job.output(variant),
                weights=job.weights,  # type: ignore[arg-type]
                mapping_file=job.rig_map,
                parameters=job.parameters,
                **variant.values,
            )
            report = rig.standard_report(result)
            report.variant = variant.label or None
            report.key = key
            if job.pictures:
                clock = time.perf_counter()
                report.pictures.append(
                    str(rig.picture(job.input, job.output(variant), job.picture_path(variant)))
                )
                report.timings["pictures"] = time.perf_counter() - clock
        except Exception as error:
            report = _failed(job, variant, _reason(error), key)
        report.timings["total"] = time.perf_counter() - start
        report.write(job.report_path(variant))
        reports.append(report.as_dict())
    return reports


def _failed(job: Job, variant: sweep.Variant | None, reason: str, key: str) -> Report:
    return Report(
        input=str(job.input),
        status="failed",
        error=reason,
        variant=(variant.label or None) if variant else None,
        key=key,
    )


def _job_failed(job: Job, key: str, reason: str) -> list[dict[str, Any]]:
    """The reports of a job that failed as a whole: one, written where the mesh's goes."""
    report = _failed(job, None, reason, key)
    report.write(job.report_path(sweep.Variant()))
    return [report.as_dict()]


def _reason(error: BaseException) -> str:
    """The message a user acts on; unexpected errors keep their type and innermost frame."""
    expected = (FilterError, MarksError, MeshIOError, ParameterError, SkeletonError, ValueError)
    if isinstance(error, expected):
        return str(error)
    where = traceback.extract_tb(error.__traceback__)[-1:] if error.__traceback__ else []
    place = f" (at {where[0].filename}:{where[0].lineno})" if where else ""
    return f"internal error: {type(error).__name__}: {error}{place}"


def find_inputs(directory: Path) -> list[Path]:
    """The mesh files of `directory` (not recursive; hidden files skipped), by name."""
    if not directory.is_dir():
        raise meshio.MeshIOError(f"{directory} is not a directory")
    return sorted(
        p
        for p in directory.iterdir()
        if p.is_file() and not p.name.startswith(".") and p.suffix.lower() in meshio.READ_SUFFIXES
    )


def plan(
    inputs: Sequence[Path],
    out_dir: Path,
    make_job: Callable[[Path], Job],
) -> list[Job]:
    """The jobs for `inputs`, refusing outputs that would overwrite an input or each other."""
    jobs = [make_job(p) for p in inputs]
    seen: dict[str, Path] = {}
    for job in jobs:
        if job.stem in seen:
            raise meshio.MeshIOError(
                f"{seen[job.stem]} and {job.input} would both be written as {job.stem}.*: "
                "rename one of them"
            )
        seen[job.stem] = job.input
        for variant in job.variants():
            if meshio.same_file(job.output(variant), job.input) or any(
                meshio.same_file(job.output(variant), other) for other in inputs
            ):
                raise meshio.MeshIOError(
                    f"the output {job.output(variant)} would overwrite an input: choose an "
                    "output folder other than the input folder (or another --format)"
                )
    return jobs


@dataclass
class Outcome:
    """What a batch did: every report (resumed ones too) and the summary files."""

    reports: list[Report]
    resumed: int
    summary: Path
    sheet: Path | None
    seconds: float

    @property
    def failed(self) -> list[Report]:
        return [r for r in self.reports if r.status == "failed"]


def run_batch(
    jobs: Sequence[Job],
    out_dir: Path,
    *,
    workers: int = 2,
    resume: bool = False,
    scheduler: str | None = None,
    progress: bool = True,
) -> Outcome:
    """Convert every job (locally with `workers` processes, or on the Dask scheduler at
    `scheduler`), then write summary.csv and the batch contact sheet."""
    start = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    meshio.remove_stale_temporaries(out_dir)
    keys = {job.input: job.key() for job in jobs}
    done: dict[Path, list[Report]] = {}
    if resume:
        for job in jobs:
            previous = _finished(job, keys[job.input])
            if previous is not None:
                done[job.input] = previous
    todo = [job for job in jobs if job.input not in done]
    bar = tqdm(
        total=len(jobs),
        initial=len(done),
        unit="mesh",
        desc="sdstylize",
        disable=not progress,
        dynamic_ncols=True,
    )
    collected: dict[Path, list[Report]] = dict(done)
    failures = 0

    def finished(job: Job, reports: list[dict[str, Any]]) -> None:
        nonlocal failures
        collected[job.input] = [report_from(d) for d in reports]
        failures += sum(d["status"] == "failed" for d in reports)
        bar.set_postfix(failed=failures)
        bar.update(1)

    try:
        if scheduler is not None:
            _run_dask(todo, keys, scheduler, finished)
        else:
            _run_local(todo, keys, workers, finished)
    finally:
        bar.close()
    reports = [r for job in jobs for r in collected.get(job.input, [])]
    summary = meshio.write_bytes_atomic(out_dir / SUMMARY, summary_csv(reports).encode())
    sheet = _batch_sheet(reports, out_dir)
    return Outcome(reports, len(done), summary, sheet, time.perf_counter() - start)


def _finished(job: Job, key: str) -> list[Report] | None:
    """The reports of a finished job with this key (all variants ok, outputs present)."""
    reports = []
    for variant in job.variants():
        path = job.report_path(variant)
        try:
            report = Report.read(path)
        except (OSError, ValueError, TypeError):
            return None
        saved = [report.skeleton["saved"]] if report.skeleton.get("saved") else []
        outputs_there = all(Path(f).is_file() for f in report.files + saved) and report.files
        if report.status != "ok" or report.key != key or not outputs_there:
            return None
        report.resumed = True
        reports.append(report)
    return reports


def report_from(document: dict[str, Any]) -> Report:
    """A Report from its JSON document (as `convert` returns them)."""
    data = dict(document)
    data.pop("format", None)
    data.pop("version", None)
    return Report(**data)


def _run_local(
    jobs: Sequence[Job],
    keys: dict[Path, str],
    workers: int,
    finished: Callable[[Job, list[dict[str, Any]]], None],
) -> None:
    """Run the jobs on `workers` spawned processes, one job at a time each.

    A worker that dies mid-job (a crash, or killed) costs that job one retry on a fresh
    worker; a job that kills two workers is reported as failed.
    """
    context = multiprocessing.get_context("spawn")
    queue = list(jobs)
    deaths: dict[Path, int] = {}
    running: dict[Any, tuple[Any, Any, Job | None]] = {}  # sentinel -> (process, pipe, job)

    def start() -> None:
        parent_end, child_end = context.Pipe()
        process = context.Process(target=_worker, args=(child_end,), daemon=True)
        process.start()
        child_end.close()
        running[process.sentinel] = (process, parent_end, None)

    def assign(sentinel: Any) -> None:
        process, pipe, _ = running[sentinel]
        if queue:
            job = queue.pop(0)
            pipe.send((job, keys[job.input]))
            running[sentinel] = (process, pipe, job)
        else:
            pipe.send(None)
            process.join()
            del running[sentinel]

    try:
        for _ in range(min(workers, len(queue))):
            start()
        for sentinel in list(running):
            assign(sentinel)
        while running:
            pipes = {running[s][1]: s for s in running}
            ready = multiprocessing.connection.wait([*pipes, *running])
            for item in ready:
                sentinel = pipes.get(item, item)
                if sentinel not in running:
                    continue
                process, pipe, job = running[sentinel]
                try:
                    reports = pipe.recv()
                except (EOFError, ConnectionError):  # the worker died mid-job
                    del running[sentinel]
                    process.join()
                    if job is not None:
                        deaths[job.input] = deaths.get(job.input, 0) + 1
                        if deaths[job.input] < 2:
                            queue.insert(0, job)
                        else:
                            finished(job, _died(job, keys[job.input], process.exitcode))
                    if queue:
                        start()
                        assign(next(reversed(running)))
                    continue
                finished(job, reports)  # type: ignore[arg-type]
                assign(sentinel)
    finally:
        for process, _, _ in running.values():
            process.kill()
            process.join()


def _worker(pipe: Any) -> None:
    """A local worker: convert the jobs it is sent until told to stop."""
    while (message := pipe.recv()) is not None:
        job, key = message
        pipe.send(convert(job, key))


def _died(job: Job, key: str, exitcode: int | None) -> list[dict[str, Any]]:
    how = f"signal {-exitcode}" if exitcode is not None and exitcode < 0 else f"exit {exitcode}"
    return _job_failed(
        job,
        key,
        f"the worker process died ({how}) twice while converting this mesh: a crash in the "
        "filter, or it was killed; try it alone with `sdstylize IN -o OUT`",
    )


def _run_dask(
    jobs: Sequence[Job],
    keys: dict[Path, str],
    scheduler: str,
    finished: Callable[[Job, list[dict[str, Any]]], None],
) -> None:
    from distributed import Client, as_completed

    with Client(scheduler, timeout=30) as client:
        _check_shared_folders(client, jobs)
        futures = {client.submit(convert, job, keys[job.input], pure=False): job for job in jobs}
        for future in as_completed(futures):
            job = futures[future]
            try:
                reports = future.result()
            except Exception as error:  # the task died on its worker
                reports = _job_failed(
                    job, keys[job.input], f"the Dask task failed: {_reason(error)}"
                )
            finished(job, reports)


def _check_shared_folders(client: Any, jobs: Iterable[Job]) -> None:
    folders = sorted({str(j.input.parent) for j in jobs} | {str(j.out_dir) for j in jobs})
    if not folders:
        return
    seen = client.run(_folders_visible, folders)
    blind = {worker: missing for worker, missing in seen.items() if missing}
    if blind:
        worker, missing = next(iter(blind.items()))
        raise meshio.MeshIOError(
            f"Dask worker {worker} cannot see {', '.join(missing)}: the workers need the input "
            "and output folders at the same paths (a shared file system)"
        )


def _folders_visible(folders: list[str]) -> list[str]:
    return [f for f in folders if not os.path.isdir(f)]


def _batch_sheet(reports: Sequence[Report], out_dir: Path) -> Path | None:
    drawn = [(r, p) for r in reports if r.status == "ok" for p in r.pictures if Path(p).is_file()]
    if not drawn:
        return None
    labels = [Path(r.input or "").stem + (f" ({r.variant})" if r.variant else "") for r, _ in drawn]
    return pictures.batch_sheet([p for _, p in drawn], labels, out_dir / SHEET)
