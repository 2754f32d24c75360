"""Batch mode: failures in the middle, --resume, interrupted runs, killed workers, Dask."""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from meshfiles import arrays
from sdstylize import batch
from sdstylize.params import Parameters
from test_cli import SCRIPTS, cells_not_blank, sdstylize_cli


@pytest.fixture
def folder(characters: Path, tmp_path: Path) -> Path:
    """a_hero, b_broken (its skeleton file is not JSON: fails), c_dog, d_hero2: a failure in
    the middle."""
    source = tmp_path / "in"
    source.mkdir()
    for name, character in (("a_hero", "hero"), ("c_dog", "dog"), ("d_hero2", "hero")):
        shutil.copy(characters / f"{character}.ply", source / f"{name}.ply")
        shutil.copy(characters / f"{character}.skeleton.json", source / f"{name}.skeleton.json")
    shutil.copy(characters / "hero.ply", source / "b_broken.ply")
    (source / "b_broken.skeleton.json").write_text("{not json")
    (source / "notes.txt").write_text("not a mesh")
    return source


def rows(path: Path) -> list[dict[str, str]]:
    with path.open() as stream:
        return list(csv.DictReader(stream))


def test_a_failing_mesh_is_reported_and_the_batch_goes_on(folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    run = sdstylize_cli("batch", folder, "-o", out, "--workers", "2", "--head-proportion", "2")
    assert run.returncode == 1
    assert "FAILED" in run.stderr and "b_broken" in run.stderr
    assert "3 converted" in run.stdout
    summary = rows(out / "summary.csv")
    assert [Path(r["input"]).name for r in summary] == [
        "a_hero.ply",
        "b_broken.ply",
        "c_dog.ply",
        "d_hero2.ply",
    ]
    assert [r["status"] for r in summary] == ["ok", "failed", "ok", "ok"]
    assert "is not valid JSON" in summary[1]["error"]
    for name in ("a_hero", "c_dog", "d_hero2"):
        vertices, faces = arrays(folder / f"{name}.ply")
        out_vertices, out_faces = arrays(out / f"{name}.ply")
        assert out_vertices.shape == vertices.shape and np.array_equal(out_faces, faces)
        report = json.loads((out / f"{name}.report.json").read_text())
        assert report["status"] == "ok" and report["parameters"]["head_proportion"] == 2.0
        cells_not_blank(out / f"{name}.png", (320, 320), (3, 2))
    failed = json.loads((out / "b_broken.report.json").read_text())
    assert failed["status"] == "failed" and "b_broken.skeleton.json" in failed["error"]
    assert not (out / "b_broken.ply").exists()
    # The batch sheet: the three before/after pictures at half size, three columns.
    cells_not_blank(out / "contact_sheet.png", (498, 346), (3, 1))
    assert "sdstylize" in run.stderr and "mesh" in run.stderr  # the progress bar


def test_resume_skips_what_is_done(folder: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = sdstylize_cli("batch", folder, "-o", out, "--workers", "2", "--no-pictures")
    assert first.returncode == 1
    stamps = {p.name: p.stat().st_mtime_ns for p in out.glob("*.ply")}
    # One skeleton changes: only its mesh (and the failed one) are converted again.
    skeleton = folder / "d_hero2.skeleton.json"
    skeleton.write_text(json.dumps({**json.loads(skeleton.read_text()), "comment": "moved"}))
    again = sdstylize_cli("batch", folder, "-o", out, "--resume", "--no-pictures")
    assert again.returncode == 1
    assert "(2 meshes resumed)" in again.stdout
    assert (out / "a_hero.ply").stat().st_mtime_ns == stamps["a_hero.ply"]
    assert (out / "c_dog.ply").stat().st_mtime_ns == stamps["c_dog.ply"]
    assert (out / "d_hero2.ply").stat().st_mtime_ns != stamps["d_hero2.ply"]
    summary = {Path(r["input"]).stem: r for r in rows(out / "summary.csv")}
    assert summary["a_hero"]["resumed"] == "True" and summary["d_hero2"]["resumed"] == "False"
    # Other parameters are other outputs: nothing is skipped.
    changed = sdstylize_cli(
        "batch", folder, "-o", out, "--resume", "--no-pictures", "--head-proportion", "3"
    )
    assert "(0 meshes resumed)" in changed.stdout


def test_an_interrupted_batch_leaves_only_whole_meshes(characters: Path, tmp_path: Path) -> None:
    source = tmp_path / "in"
    source.mkdir()
    for index in range(8):
        shutil.copy(characters / "dog.ply", source / f"dog{index}.ply")
        shutil.copy(characters / "dog.skeleton.json", source / f"dog{index}.skeleton.json")
    out = tmp_path / "out"
    process = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, sdstylize.cli; sys.exit(sdstylize.cli.main())",
            *("batch", source, "-o", out, "--workers", "1", "--no-pictures"),
        ],
        env={**os.environ, "PYTHONPATH": str(SCRIPTS)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 120
    while not list(out.glob("*.report.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # the batch and its worker, mid-run
    process.wait()
    vertices = len(arrays(characters / "dog.ply")[0])
    finished = sorted(p.name for p in out.glob("*.ply"))
    assert 0 < len(finished) < 8
    for name in finished:  # every mesh there is whole
        assert len(arrays(out / name)[0]) == vertices
    resumed = sdstylize_cli("batch", source, "-o", out, "--resume", "--no-pictures")
    assert resumed.returncode == 0, resumed.stderr
    count = int(re.search(r"\((\d+) meshes resumed\)", resumed.stdout).group(1))  # type: ignore[union-attr]
    assert 0 < count <= len(finished)  # a mesh killed before its report is redone
    assert len(list(out.glob("*.ply"))) == 8
    assert not list(out.glob(".sdstylize-tmp-*"))  # the dead run's temporaries are gone


def _jobs(folder: Path, out: Path) -> list[batch.Job]:
    inputs = batch.find_inputs(folder)
    return batch.plan(
        inputs,
        out,
        lambda p: batch.Job(
            input=p,
            out_dir=out,
            stem=p.stem,
            suffix=".ply",
            parameters=Parameters(head_proportion=2.0),
            pictures=False,
        ),
    )


def test_a_killed_worker_costs_its_mesh_one_retry(folder: Path, tmp_path: Path) -> None:
    import multiprocessing
    import threading

    out = tmp_path / "out"
    killed: list[int] = []

    def kill_a_worker() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            workers = [p for p in multiprocessing.active_children() if p.pid]
            if workers and list(out.glob(".sdstylize-tmp-*")) + list(out.glob("*.report.json")):
                os.kill(workers[0].pid, signal.SIGKILL)
                killed.append(workers[0].pid)
            time.sleep(0.01)

    killer = threading.Thread(target=kill_a_worker)
    killer.start()
    outcome = batch.run_batch(_jobs(folder, out), out, workers=2, progress=False)
    killer.join()
    assert killed
    statuses = {Path(r.input or "").stem: r.status for r in outcome.reports}
    assert statuses == {"a_hero": "ok", "b_broken": "failed", "c_dog": "ok", "d_hero2": "ok"}
    for name in ("a_hero", "c_dog", "d_hero2"):
        assert len(arrays(out / f"{name}.ply")[0]) == len(arrays(folder / f"{name}.ply")[0])


def test_a_worker_goes_on_after_the_filter_refuses_a_mesh(
    characters: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import multiprocessing

    source = tmp_path / "in"
    source.mkdir()
    for name in ("a_bad", "b_hero", "c_hero"):
        shutil.copy(characters / "hero.ply", source / f"{name}.ply")
        shutil.copy(characters / "hero.skeleton.json", source / f"{name}.skeleton.json")
    bad = json.loads((source / "a_bad.skeleton.json").read_text())
    del bad["joints"]["l_knee"]
    (source / "a_bad.skeleton.json").write_text(json.dumps(bad))
    started: list[object] = []
    get_context = multiprocessing.get_context

    class Counting:
        def __init__(self, method: str) -> None:
            self.context = get_context(method)
            self.Pipe = self.context.Pipe

        def Process(self, *args: object, **kwargs: object) -> object:
            process = self.context.Process(*args, **kwargs)  # type: ignore[arg-type]
            started.append(process)
            return process

    monkeypatch.setattr(batch.multiprocessing, "get_context", Counting)
    out = tmp_path / "out"
    outcome = batch.run_batch(_jobs(source, out), out, workers=1, progress=False)
    assert [r.status for r in outcome.reports] == ["failed", "ok", "ok"]
    assert 'joint "l_knee" of the biped template is missing' in (outcome.reports[0].error or "")
    assert len(started) == 1  # the refusal did not retire the worker


def test_the_same_batch_on_a_dask_cluster(folder: Path, tmp_path: Path) -> None:
    from distributed import LocalCluster

    local = batch.run_batch(_jobs(folder, tmp_path / "local"), tmp_path / "local", progress=False)
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster:
        out = tmp_path / "dask"
        remote = batch.run_batch(
            _jobs(folder, out), out, scheduler=cluster.scheduler_address, progress=False
        )
    assert [r.status for r in remote.reports] == [r.status for r in local.reports]
    assert [r.error for r in remote.reports] == [r.error for r in local.reports]
    for a, b in zip(local.reports, remote.reports, strict=True):
        if a.status == "ok":  # the same solve, up to the last bits of CHOLMOD's arithmetic
            here, there = arrays(Path(a.output or ""))[0], arrays(Path(b.output or ""))[0]
            assert np.allclose(here, there, atol=1e-9, rtol=0)
            assert b.measured["output"]["height"] == pytest.approx(a.measured["output"]["height"])
    assert len(rows(tmp_path / "dask" / "summary.csv")) == 4
