"""The `sdstylize` command, run as a user runs it (a subprocess): one mesh, sweeps, errors,
pictures and the .mlx runner."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import sdfilter
import sdstylize
from meshfiles import arrays, cgal_samples
from PIL import Image
from sdstylize import render
from test_api import picked_points

SCRIPTS = Path(sdstylize.__file__).resolve().parents[1]


def sdstylize_cli(*args: object, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    environment = {**os.environ, "PYTHONPATH": str(SCRIPTS)}
    return subprocess.run(
        [sys.executable, "-c", "import sys, sdstylize.cli; sys.exit(sdstylize.cli.main())"]
        + [str(a) for a in args],
        capture_output=True,
        text=True,
        env=environment,
        cwd=cwd,
        timeout=300,
    )


def cells_not_blank(path: Path, cell: tuple[int, int], grid: tuple[int, int]) -> None:
    """Every cell of a contact sheet (picture size `cell`, `grid` = columns, rows) has a drawing."""
    image = np.asarray(Image.open(path).convert("RGB"))
    width, height = cell[0] + 12, cell[1] + 26
    assert image.shape == (grid[1] * height, grid[0] * width, 3)
    for row in range(grid[1]):
        for column in range(grid[0]):
            picture = image[
                row * height + 20 : (row + 1) * height - 6,
                column * width + 6 : (column + 1) * width - 6,
            ]
            assert not render.is_blank(picture), (path, row, column)


def test_one_mesh(hero: Path, tmp_path: Path) -> None:
    out = tmp_path / "out" / "chibi.obj"
    run = sdstylize_cli(hero, "-o", out, "--head-proportion", "2", "--body-width-proportion", "0.4")
    assert run.returncode == 0, run.stderr
    assert "wrote" in run.stdout and "head proportion" in run.stdout
    vertices, faces = arrays(hero)
    out_vertices, out_faces = arrays(out)
    assert out_vertices.shape == vertices.shape and np.array_equal(out_faces, faces)
    report = json.loads((tmp_path / "out" / "chibi.report.json").read_text())
    assert report["status"] == "ok"
    assert report["parameters"]["head_proportion"] == 2.0
    assert report["parameters"]["body_width_proportion"] == 0.4
    assert report["measured"]["output"]["head_proportion"] == pytest.approx(2.0, abs=0.3)
    cells_not_blank(tmp_path / "out" / "chibi.png", (320, 320), (3, 2))


def test_a_sweep_writes_every_variant_and_a_contact_sheet(hero: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep" / "hero.ply"
    run = sdstylize_cli(hero, "-o", out, "--head-proportion", "1.5,2,3", "--no-pictures")
    assert run.returncode == 0, run.stderr
    folder = out.parent
    measured = []
    for value in ("1.5", "2", "3"):
        assert (folder / f"hero.head_proportion-{value}.ply").is_file()
        report = json.loads((folder / f"hero.head_proportion-{value}.report.json").read_text())
        assert report["variant"] == f"head_proportion={value}"
        measured.append(report["measured"]["output"]["head_proportion"])
    assert measured == sorted(measured)
    assert len((folder / "hero.summary.csv").read_text().splitlines()) == 4
    assert not (folder / "hero.sweep.png").exists()  # --no-pictures


def test_a_grid_sweep_and_its_sheet(hero: Path, tmp_path: Path) -> None:
    out = tmp_path / "grid" / "hero.ply"
    box = "--marks-box=-1,1.45,-1,1,2,1"  # with "=": the value starts with a minus
    run = sdstylize_cli(
        hero, "-o", out, "--stretch-factor", "0,1", "--enlarge-factor", "0,0.5", box
    )
    assert run.returncode == 0, run.stderr
    names = sorted(p.name for p in out.parent.glob("hero.*.ply"))
    assert names == [
        "hero.stretch_factor-0_enlarge_factor-0.5.ply",
        "hero.stretch_factor-0_enlarge_factor-0.ply",
        "hero.stretch_factor-1_enlarge_factor-0.5.ply",
        "hero.stretch_factor-1_enlarge_factor-0.ply",
    ]
    # Two rows of two: stretch_factor down, enlarge_factor across.
    cells_not_blank(out.parent / "hero.sweep.png", (256, 256), (2, 2))


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--head-proportion", "2,x"], "'x' is not a number"),
        (["--head-proportion", "2,2"], "a value repeats"),
        (["--marks-radius", "0.1"], "--marks-radius applies to --marks-pp"),
        (["--marks-box", "1,2,3"], "expected 6 comma-separated numbers"),
        (["--marks-color", "reddish"], "not #rrggbb or R,G,B"),
        (["--target-faces", "100", "--proxy", "on"], "exclude each other"),
        (["--marks-tolerance", "3"], "--marks-tolerance applies to --marks-color"),
        (["--skeleton"], "--skeleton: expected one argument"),
        (["--template", "snake"], "--template: invalid choice: 'snake'"),
        (["--up-axis", "-Z"], "--up-axis: expected one argument"),  # --up-axis=-Z
        (["--up-axis", "Y"], "--up-axis: invalid choice: 'Y'"),
    ],
)
def test_usage_errors_exit_2_and_say_why(
    hero: Path, tmp_path: Path, args: list[str], words: str
) -> None:
    run = sdstylize_cli(hero, "-o", tmp_path / "x.ply", *args)
    assert run.returncode == 2
    assert words in run.stderr
    assert not (tmp_path / "x.ply").exists()


def test_a_value_the_filter_refuses_fails_that_conversion_with_its_message(
    hero: Path, tmp_path: Path
) -> None:
    run = sdstylize_cli(hero, "-o", tmp_path / "x.ply", "--head-proportion", "7")
    assert run.returncode == 1
    assert "head_proportion = 7 is outside its range [1.5, 5]" in run.stdout
    report = json.loads((tmp_path / "x.report.json").read_text())
    assert report["status"] == "failed" and "outside its range" in report["error"]
    assert not (tmp_path / "x.ply").exists()
    # In a sweep only the refused variant fails; the others are written.
    sweep = sdstylize_cli(
        hero, "-o", tmp_path / "s.ply", "--stretch-factor", "0,11", "--no-pictures"
    )
    assert sweep.returncode == 1
    assert "stretch_factor = 11 is outside its range [0, 10]" in sweep.stdout
    assert (tmp_path / "s.stretch_factor-0.ply").is_file()
    assert not (tmp_path / "s.stretch_factor-11.ply").exists()
    summary = (tmp_path / "s.summary.csv").read_text().splitlines()
    assert len(summary) == 3 and ",failed," in summary[2]


def test_the_input_is_never_overwritten(hero: Path) -> None:
    before = hero.read_bytes()
    run = sdstylize_cli(hero, "-o", hero)
    assert run.returncode == 2 and "overwrite an input" in run.stderr
    assert hero.read_bytes() == before


def test_a_failure_exits_1_with_the_reason(hero: Path, tmp_path: Path) -> None:
    # Hints are for the automatic skeleton: next to a skeleton file, one of them must go.
    run = sdstylize_cli(hero, "-o", tmp_path / "x.ply", "--skeleton-hints", tmp_path / "h.pp")
    assert run.returncode == 1
    assert "hero.skeleton.json: move or rename that file" in run.stdout
    report = json.loads((tmp_path / "x.report.json").read_text())
    assert report["status"] == "failed" and "are for the automatic skeleton" in report["error"]
    assert not (tmp_path / "x.ply").exists()


def test_an_explicit_skeleton_file(hero: Path, characters: Path, tmp_path: Path) -> None:
    hero.with_name("hero.skeleton.json").unlink()
    run = sdstylize_cli(
        hero, "-o", tmp_path / "x.ply", "--skeleton", characters / "hero.skeleton.json"
    )
    assert run.returncode == 0, run.stderr
    assert f"biped skeleton from {characters / 'hero.skeleton.json'}" in run.stdout
    assert not (tmp_path / "x.skeleton.json").exists()  # only an automatic one is written


def test_the_automatic_skeleton_is_written_beside_the_output(tmp_path: Path) -> None:
    mesh = cgal_samples(tmp_path / "in", "armadillo") / "armadillo.off"
    out = tmp_path / "out" / "arma.ply"
    run = sdstylize_cli(mesh, "-o", out)
    assert run.returncode == 0, run.stderr
    written = out.with_name("arma.skeleton.json")
    assert "embedded biped skeleton (cost 0." in run.stdout and str(written) in run.stdout
    report = json.loads(out.with_name("arma.report.json").read_text())
    assert report["skeleton"]["embedded"] and report["skeleton"]["template"] == "biped"
    assert report["skeleton"]["up_axis"] == "+Y" and report["skeleton"]["saved"] == str(written)
    assert 0 < report["skeleton"]["embedding_cost"] < 0.6 and report["timings"]["embedding"] > 0
    skeleton = json.loads(written.read_text())
    assert skeleton["format"] == "sdstylize-skeleton" and skeleton["template"] == "biped"
    cells_not_blank(out.with_name("arma.png"), (320, 320), (3, 2))
    # Given back as the skeleton, it makes the same SD mesh, bit for bit.
    again = sdstylize_cli(mesh, "-o", tmp_path / "again.ply", "--skeleton", written)
    assert again.returncode == 0, again.stderr
    assert (tmp_path / "again.ply").read_bytes() == out.read_bytes()
    assert not json.loads((tmp_path / "again.report.json").read_text())["skeleton"]["embedded"]


def test_template_up_axis_and_hints_guide_the_automatic_skeleton(tmp_path: Path) -> None:
    mesh = cgal_samples(tmp_path / "in", "camel") / "camel.off"
    shipped = json.loads((sdfilter.SKELETONS / "camel.skeleton.json").read_text())
    snout = np.array(shipped["joints"]["snout"])  # placed by hand
    hints = picked_points(tmp_path / "snout.pp", {"snout": snout})
    out = tmp_path / "out" / "camel.ply"
    args = ("--template", "quadruped", "--up-axis", "+Y", "--skeleton-hints", hints)
    run = sdstylize_cli(mesh, "-o", out, *args, "--no-pictures")
    assert run.returncode == 0, run.stderr
    report = json.loads(out.with_name("camel.report.json").read_text())
    assert report["parameters"]["template"] == "quadruped"
    assert report["parameters"]["up_axis"] == "+Y"
    assert report["skeleton"]["hints"] == str(hints) and report["skeleton"]["up_axis"] == "+Y"
    skeleton = json.loads(out.with_name("camel.skeleton.json").read_text())
    assert skeleton["template"] == "quadruped" and skeleton["joints"]["snout"] == snout.tolist()


def test_help_lists_every_command() -> None:
    run = sdstylize_cli("--help")
    assert run.returncode == 0
    for words in ("sdstylize batch", "run-mlx", "--head-proportion", "--marks-pp", "--proxy"):
        assert words in run.stdout
    for words in ("--template {auto,biped,quadruped}", "--skeleton-hints FILE.pp"):
        assert words in run.stdout
    assert "--up-axis {auto,+X,-X,+Y,-Y,+Z,-Z}" in run.stdout
    assert "OUT-STEM.skeleton.json" in run.stdout
    batch_help = sdstylize_cli("batch", "--help")
    assert batch_help.returncode == 0
    assert "--scheduler" in batch_help.stdout and "--up-axis" in batch_help.stdout
    assert "--skeleton-hints FILE.pp" not in batch_help.stdout  # hints are one mesh's


def _script(hero: Path, path: Path, **params: object) -> Path:
    """A filter script saved by pymeshlab after applying the SD filter (and a smoothing)."""
    sdstylize.load()
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(hero))
    skeleton = str(hero.with_name("hero.skeleton.json").resolve())
    meshes.apply_filter(sdstylize.FILTER, skeleton_file=skeleton, template=0, **params)
    meshes.save_filter_script(str(path))
    return path


def test_run_mlx_applies_a_saved_script_with_the_sd_filter(hero: Path, tmp_path: Path) -> None:
    script = _script(hero, tmp_path / "sd.mlx", head_proportion=2.0, body_width_proportion=0.4)
    assert "SD Stylization" in script.read_text()
    out = tmp_path / "scripted.ply"
    run = sdstylize_cli("run-mlx", script, hero, "-o", out)
    assert run.returncode == 0, run.stderr
    expected = sdstylize.stylize(hero, head_proportion=2.0, body_width_proportion=0.4)
    vertices, faces = arrays(out)
    assert np.array_equal(faces, expected.mesh.face_matrix())
    assert np.allclose(vertices, expected.mesh.vertex_matrix(), atol=1e-9)


def test_run_mlx_errors(hero: Path, tmp_path: Path) -> None:
    missing = sdstylize_cli("run-mlx", tmp_path / "none.mlx", hero, "-o", tmp_path / "o.ply")
    assert missing.returncode == 1 and "does not exist" in missing.stderr
    bad = tmp_path / "bad.mlx"
    bad.write_text("<FilterScript><filter name='No Such Filter'/></FilterScript>")
    run = sdstylize_cli("run-mlx", bad, hero, "-o", tmp_path / "o.ply")
    assert run.returncode == 1 and "bad.mlx" in run.stderr
    assert not (tmp_path / "o.ply").exists()
