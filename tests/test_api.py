"""The Python API: stylize/prepare, parameters, reports, attributes, formats, atomic writes."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import sdstylize
from meshfiles import arrays, cgal_samples, load
from numpy.typing import NDArray
from PIL import Image
from sdstylize import meshio, render
from sdstylize.params import TEMPLATES, UP_AXES, Parameters
from sdstylize.skeleton import BONES


def test_output_keeps_connectivity_and_reports_proportions(hero: Path, tmp_path: Path) -> None:
    out = tmp_path / "out" / "hero_sd.ply"
    result = sdstylize.stylize(hero, out, head_proportion=2.0)
    vertices, faces = arrays(hero)
    out_vertices, out_faces = arrays(out)
    assert out_vertices.shape == vertices.shape
    assert np.array_equal(out_faces, faces)
    assert not np.allclose(out_vertices, vertices)
    report = result.report
    assert report.status == "ok" and report.mode == "direct"
    assert report.output == str(out) and report.files == [str(out)]
    assert report.parameters["head_proportion"] == 2.0
    assert report.achieved["head_proportion"] == pytest.approx(2.0, abs=1e-9)
    # The character stands along +Y: the height is the output's extent in y, measured here.
    measured = report.measured["output"]
    assert measured["height"] == pytest.approx(np.ptp(out_vertices[:, 1]), rel=1e-12)
    assert measured["head_height"] == pytest.approx(measured["height"] / 2.0, rel=0.1)
    assert measured["body_width"] == pytest.approx(
        measured["head_height"] * measured["body_width_proportion"]
    )
    assert report.measured["input"]["height"] == pytest.approx(np.ptp(vertices[:, 1]))
    assert report.timings["filter"] > 0 and report.timings["total"] >= report.timings["filter"]


def test_measured_head_proportion_follows_the_parameter(hero: Path) -> None:
    prepared = sdstylize.prepare(hero)
    measured = [
        prepared.run(head_proportion=h).report.measured["output"]["head_proportion"]
        for h in (1.5, 2.0, 3.0, 4.0)
    ]
    assert measured == sorted(measured) and len(set(measured)) == 4
    assert measured[0] == pytest.approx(1.5, abs=0.3)
    assert measured[-1] == pytest.approx(4.0, abs=0.5)


def test_reruns_reuse_the_factorization_and_do_not_touch_the_input(hero: Path) -> None:
    prepared = sdstylize.prepare(hero)
    before = prepared.input_mesh.vertex_matrix().copy()
    first = prepared.run(head_proportion=2.0)
    second = prepared.run(head_proportion=3.0)
    assert second.report.quality["reused_factorization"]
    assert np.array_equal(prepared.input_mesh.vertex_matrix(), before)
    assert np.ptp(first.mesh.vertex_matrix()[:, 1]) < np.ptp(second.mesh.vertex_matrix()[:, 1])


def test_the_report_records_the_float32_values_the_filter_received(hero: Path) -> None:
    report = sdstylize.stylize(hero, body_width_proportion=0.3, w_head_sphere=0.3).report
    assert report.parameters["body_width_proportion"] == 0.3
    assert report.received["body_width_proportion"] == float(np.float32(0.3))
    assert report.received["w_head_sphere"] != 0.3
    document = json.loads(report.to_json())
    assert document["format"] == "sdstylize-report" and document["version"] == 2


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"head_proportion": 7.0}, "head_proportion = 7 is outside its range [1.5, 5]"),
        ({"head_proportion": 1.2}, "head_proportion = 1.2 is outside its range [1.5, 5]"),
        ({"body_to_feet_proportion": 0.1}, "[0.3, 5] (or 0 to keep the input's own ratio)"),
        ({"stretch_factor": 11.0}, "stretch_factor = 11 is outside its range [0, 10]"),
        ({"w_proportion": 0.0}, "w_proportion must be positive"),
        ({"w_smooth": -1.0}, "w_smooth = -1 is outside its range"),
        ({"head_radius": float("nan")}, "head_radius must be 0 (fit it) or a positive length"),
        ({"template": "snake"}, "template 'snake' is not one of the filter's"),
        ({"template": "quadruped"}, "biped skeleton but template is quadruped"),
        ({"up_axis": "Y"}, "up_axis 'Y' is not one of the filter's"),
    ],
)
def test_the_filter_refuses_bad_parameters_with_its_message(
    hero: Path, tmp_path: Path, changes: dict[str, object], words: str
) -> None:
    # Python does not check the ranges: the filter does (it no longer clamps outside the GUI).
    with pytest.raises(sdstylize.FilterError) as error:
        sdstylize.stylize(hero, tmp_path / "never.ply", **changes)
    assert words in str(error.value)
    assert not str(error.value).startswith("Failed to apply filter")  # pymeshlab's preamble
    assert not (tmp_path / "never.ply").exists()


def test_parameters_are_typed_and_converted_to_the_filters_keywords() -> None:
    p = Parameters(head_proportion=1.5, body_width_proportion=1.0, body_to_feet_proportion=0.0)
    assert p.with_values(head_proportion=7).head_proportion == 7.0  # the filter judges it
    with pytest.raises(sdstylize.ParameterError, match="unknown parameter"):
        p.with_values(head_propotion=2.0)
    with pytest.raises(sdstylize.ParameterError, match="head_proportion must be a number"):
        Parameters(head_proportion="2")  # type: ignore[arg-type]
    with pytest.raises(sdstylize.ParameterError, match="True or False"):
        Parameters(use_quality_as_importance=1)  # type: ignore[arg-type]
    with pytest.raises(sdstylize.ParameterError, match="up_axis must be one of auto, "):
        Parameters(up_axis=1)  # type: ignore[arg-type]
    kwargs = p.with_values(template="quadruped").filter_kwargs(
        skeleton_file="/x.json", skeleton_hints="", save_skeleton_file="/s.json"
    )
    assert kwargs["template"] == "quadruped" and kwargs["up_axis"] == "auto"
    assert kwargs["skeleton_file"] == "/x.json" and kwargs["save_skeleton_file"] == "/s.json"
    assert set(p.float_names()) <= set(kwargs) and "stretch_factor" in p.float_names()
    assert "template" not in p.float_names()  # an enum: not swept
    assert "in [1.5, 5]" in Parameters.help("head_proportion")
    assert Parameters.help("head_proportion").endswith("(default 0)")


def test_no_skeleton_file_means_the_automatic_skeleton(hero: Path) -> None:
    hero.with_name("hero.skeleton.json").unlink()
    report = sdstylize.stylize(hero).report
    assert report.skeleton["embedded"] and report.skeleton["file"] is None
    assert report.skeleton["template"] == "biped" and report.skeleton["up_axis"] == "+Y"
    in_memory = sdstylize.stylize(pymeshlab.Mesh(*arrays(hero))).report
    assert in_memory.skeleton["embedded"] and in_memory.input is None


def test_hints_and_a_skeleton_file_exclude_each_other(hero: Path, tmp_path: Path) -> None:
    hints = tmp_path / "hints.pp"
    with pytest.raises(sdstylize.SkeletonError) as found:
        sdstylize.prepare(hero, skeleton_hints=hints)
    assert "hero.skeleton.json" in str(found.value) and "move or rename" in str(found.value)
    with pytest.raises(sdstylize.SkeletonError, match="give only one of them"):
        sdstylize.prepare(hero, skeleton=hero.with_name("hero.skeleton.json"), skeleton_hints=hints)


def test_an_explicit_skeleton_and_in_memory_mesh(hero: Path, characters: Path) -> None:
    mesh = pymeshlab.Mesh(*arrays(hero))
    result = sdstylize.stylize(mesh, skeleton=characters / "hero.skeleton.json")
    assert result.report.input is None
    assert result.mesh.vertex_number() == mesh.vertex_number()
    assert not result.report.skeleton["embedded"]
    assert result.report.skeleton["file"] == str(characters / "hero.skeleton.json")


def test_a_skeleton_of_another_mesh_is_refused_by_the_filter(hero: Path, tmp_path: Path) -> None:
    skeleton = json.loads(hero.with_name("hero.skeleton.json").read_text())
    skeleton["joints"] = {k: [10 * c for c in v] for k, v in skeleton["joints"].items()}
    wrong = tmp_path / "wrong.skeleton.json"
    wrong.write_text(json.dumps(skeleton))
    before = hero.read_bytes()
    with pytest.raises(sdstylize.FilterError, match=r'skeleton joint "\w+" at .* lies far outside'):
        sdstylize.stylize(hero, tmp_path / "never.ply", skeleton=wrong)
    assert hero.read_bytes() == before
    assert not (tmp_path / "never.ply").exists()


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d["joints"].pop("l_knee"), 'joint "l_knee" of the biped template is missing'),
        (lambda d: d["joints"].update(tail=[0, 0, 0]), 'unknown joint "tail"'),
        (lambda d: d.update(extra=1), 'unknown key "extra"'),
        (lambda d: d.update(version=2), '"version" must be 1'),
        (lambda d: d.update(template="snake"), 'unknown template "snake"'),
        (lambda d: d.update(template=7), '"template" must be "biped" or "quadruped"'),
        (lambda d: d.pop("template"), '"template" must be "biped" or "quadruped"'),
        (lambda d: d["joints"].update(neck=[0, 1]), 'joint "neck" must be an array of three'),
        (
            lambda d: d["joints"].update(spine=d["joints"]["pelvis"]),
            'joints "pelvis" and "spine" coincide',
        ),
        (lambda d: d.clear(), '"format" must be "sdstylize-skeleton"'),
    ],
)
def test_bad_skeleton_files_are_explained_by_the_filter(
    hero: Path, tmp_path: Path, edit: object, words: str
) -> None:
    document = json.loads(hero.with_name("hero.skeleton.json").read_text())
    edit(document)  # type: ignore[operator]
    path = tmp_path / "bad.skeleton.json"
    path.write_text(json.dumps(document))
    with pytest.raises(sdstylize.FilterError) as error:
        sdstylize.stylize(hero, skeleton=path)
    assert words in str(error.value)


def test_unreadable_skeleton_files_are_explained_by_the_filter(hero: Path, tmp_path: Path) -> None:
    broken = tmp_path / "broken.skeleton.json"
    broken.write_text("{not json")
    with pytest.raises(sdstylize.FilterError, match="is not valid JSON"):
        sdstylize.stylize(hero, skeleton=broken)
    with pytest.raises(sdstylize.FilterError, match="cannot read the skeleton file"):
        sdstylize.stylize(hero, skeleton=tmp_path / "missing.skeleton.json")


def test_quality_as_importance_needs_quality(hero: Path) -> None:
    with pytest.raises(sdstylize.ParameterError, match="needs per-vertex quality"):
        sdstylize.stylize(hero, use_quality_as_importance=True)


def test_a_filter_refusal_becomes_a_filter_error(
    hero: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    apply_filter = pymeshlab.MeshSet.apply_filter

    def refuse(self: pymeshlab.MeshSet, name: str, **kwargs: object) -> object:
        if name != sdstylize.FILTER:
            return apply_filter(self, name, **kwargs)
        raise pymeshlab.PyMeshLabException(
            f"Failed to apply filter: {name}\nDetails: SD Stylization: no good"
        )

    monkeypatch.setattr(pymeshlab.MeshSet, "apply_filter", refuse)
    with pytest.raises(sdstylize.FilterError) as error:
        sdstylize.stylize(hero)
    assert str(error.value) == "SD Stylization: no good"


def test_refusals_become_the_layers_errors_and_other_errors_go_on() -> None:
    with (
        pytest.raises(meshio.MeshIOError, match="no good"),
        meshio.refusals_as(lambda e: meshio.MeshIOError(meshio.one_line(e))),
    ):
        raise pymeshlab.PyMeshLabException("no\ngood")
    with pytest.raises(KeyError), meshio.refusals_as(meshio.MeshIOError):
        raise KeyError("not pymeshlab's")


def test_a_process_goes_on_after_many_refusals(hero: Path, tmp_path: Path) -> None:
    """pymeshlab 2025.7 crashes when a MeshSet whose last filter raised is destroyed (PyMeshLab
    issue #399): after twenty refusals of every kind, one process still converts normally."""
    script = f"""
import sdstylize
from pathlib import Path
hero, folder = Path({str(hero)!r}), Path({str(tmp_path)!r})
(folder / "bad.skeleton.json").write_text("{{}}")
for attempt in range(20):
    kind = attempt % 4
    try:
        if kind == 0:
            sdstylize.stylize(hero, head_proportion=7.0)
        elif kind == 1:
            sdstylize.stylize(hero, skeleton=folder / "bad.skeleton.json")
        elif kind == 2:
            sdstylize.stylize(folder / "missing.ply")
        else:
            sdstylize.stylize(hero, template="snake")
    except (sdstylize.FilterError, sdstylize.MeshIOError):
        pass
    else:
        raise SystemExit("not refused")
for _ in range(3):
    result = sdstylize.stylize(hero, folder / "after.ply", head_proportion=2.0)
print(result.report.measured["output"]["head_proportion"])
"""
    scripts = Path(sdstylize.__file__).resolve().parents[1]
    run = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env={**os.environ, "PYTHONPATH": str(scripts)},
    )
    assert run.returncode == 0, run.stderr
    assert float(run.stdout) == pytest.approx(2.0, abs=0.3)


def test_the_input_is_never_overwritten(hero: Path) -> None:
    before = hero.read_bytes()
    with pytest.raises(sdstylize.MeshIOError, match="overwrite the input"):
        sdstylize.stylize(hero, hero)
    assert hero.read_bytes() == before


def _painted_textured(hero: Path, folder: Path) -> Path:
    """hero as an OBJ with vertex colours, wedge texture coordinates and a texture image."""
    vertices, faces = arrays(hero)
    rgb = (vertices - vertices.min(axis=0)) / np.ptp(vertices, axis=0)
    colors = np.column_stack([rgb, np.ones(len(vertices))])
    uv = vertices[faces.ravel()][:, [0, 1]] * 0.5 + 0.25
    Image.new("RGB", (32, 32), (200, 40, 40)).save(folder / "skin.png")
    meshes = pymeshlab.MeshSet()
    meshes.add_mesh(pymeshlab.Mesh(vertices, faces, v_color_matrix=colors, w_tex_coords_matrix=uv))
    meshes.set_texture_per_mesh(textname=str(folder / "skin.png"))
    meshes.save_current_mesh(str(folder / "painted.ply"))
    shutil.copy(hero.with_name("hero.skeleton.json"), folder / "painted.skeleton.json")
    return folder / "painted.ply"


@pytest.mark.parametrize("suffix", [".ply", ".obj"])
def test_colours_texture_coordinates_and_textures_are_kept(
    hero: Path, tmp_path: Path, suffix: str
) -> None:
    source = _painted_textured(hero, tmp_path)
    out = tmp_path / "out" / f"painted_sd{suffix}"
    sdstylize.stylize(source, out, head_proportion=2.0)
    before, after = load(source), load(out)
    assert after.vertex_number() == before.vertex_number()
    assert after.face_number() == before.face_number()
    assert np.abs(after.vertex_color_matrix() - before.vertex_color_matrix()).max() < 1.5 / 255
    assert np.allclose(after.wedge_tex_coord_matrix(), before.wedge_tex_coord_matrix(), atol=1e-6)
    assert (tmp_path / "out" / "skin.png").is_file()


def test_a_plain_input_gains_no_attributes(hero: Path, tmp_path: Path) -> None:
    out = tmp_path / "plain.ply"
    sdstylize.stylize(hero, out)
    header = out.read_bytes().split(b"end_header")[0].decode()
    assert "red" not in header and "quality" not in header
    assert header.count("property") == header_of(hero).count("property")


def header_of(path: Path) -> str:
    return path.read_bytes().split(b"end_header")[0].decode()


@pytest.mark.parametrize("suffix", [".ply", ".obj", ".off", ".stl", ".wrl", ".x3d", ".ctm"])
def test_every_written_format_round_trips(hero: Path, tmp_path: Path, suffix: str) -> None:
    result = sdstylize.stylize(hero, tmp_path / f"out{suffix}", head_proportion=2.5)
    back = load(tmp_path / f"out{suffix}")
    assert back.face_number() == result.mesh.face_number()
    # STL has no shared vertices, STL and X3D single precision, CTM lossy compression:
    # compare the geometry's extent, not the indices.
    assert np.allclose(
        np.sort(back.vertex_matrix(), axis=0)[[0, -1]],
        np.sort(result.mesh.vertex_matrix(), axis=0)[[0, -1]],
        atol=1e-3 if suffix == ".ctm" else 1e-5,
    )


def test_an_unwritable_format_is_refused_up_front(hero: Path, tmp_path: Path) -> None:
    with pytest.raises(sdstylize.MeshIOError, match="writes no mesh format"):
        sdstylize.stylize(hero, tmp_path / "out.glb")


class _FailingMeshSet:
    """Writes half a file, then fails like a texture that cannot be saved."""

    def __init__(self) -> None:
        self._meshes = pymeshlab.MeshSet()
        self._meshes.create_cube()

    def current_mesh(self) -> pymeshlab.Mesh:
        return self._meshes.current_mesh()

    def save_current_mesh(self, path: str, **_: object) -> None:
        Path(path).write_bytes(b"ply\nformat binary_little_endian 1.0\nelement vertex 9")
        raise pymeshlab.PyMeshLabException("Image x cannot be saved")


def test_an_interrupted_write_leaves_no_output(tmp_path: Path) -> None:
    target = tmp_path / "out" / "mesh.ply"
    with pytest.raises(sdstylize.MeshIOError, match="cannot write"):
        meshio.save_mesh(_FailingMeshSet(), target)  # type: ignore[arg-type]
    assert not target.exists()
    assert list(target.parent.iterdir()) == []


def test_stale_temporaries_of_dead_processes_are_removed(tmp_path: Path) -> None:
    stale = tmp_path / ".sdstylize-tmp-999999999-abc"
    stale.mkdir()
    (stale / "half.ply").write_bytes(b"ply")
    with meshio.staging(tmp_path) as live:
        assert meshio.remove_stale_temporaries(tmp_path) == [stale]
        assert live.exists() and not stale.exists()


def test_temporaries_of_a_killed_unreaped_worker_are_removed(tmp_path: Path) -> None:
    # A worker killed with its batch is never reaped when PID 1 does not reap orphans: a
    # zombie that still answers kill(pid, 0) but will write nothing more.
    worker = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        worker.kill()
        deadline = time.monotonic() + 10
        while _process_state(worker.pid) != "Z" and time.monotonic() < deadline:
            time.sleep(0.01)
        assert _process_state(worker.pid) == "Z"
        stale = tmp_path / f".sdstylize-tmp-{worker.pid}-abc"
        stale.mkdir()
        assert meshio.remove_stale_temporaries(tmp_path) == [stale]
    finally:
        worker.wait()


def _process_state(pid: int) -> str:
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]


def test_target_faces_gives_a_low_poly_output_with_its_colours(hero: Path, tmp_path: Path) -> None:
    source = _painted_textured(hero, tmp_path)
    out = tmp_path / "low.ply"
    report = sdstylize.stylize(source, out, target_faces=1000).report
    low = load(out)
    assert report.mode == "decimated"
    assert abs(low.face_number() - 1000) <= 10
    assert report.mesh["output_faces"] == low.face_number()
    # Colours follow the geometry: the source's red channel is its normalized x, so each
    # decimated vertex (before stylizing) has about the red of where it lies.
    assert low.has_vertex_color() and low.has_wedge_tex_coord()
    prepared = sdstylize.prepare(source, target_faces=1000)
    solved = prepared.solve_mesh
    original = load(source).vertex_matrix()
    red = (solved.vertex_matrix()[:, 0] - original[:, 0].min()) / np.ptp(original[:, 0])
    assert np.abs(solved.vertex_color_matrix()[:, 0] - red).max() < 0.05
    # SD, if coarse: the head is a third of the height or more (the input's is an eighth).
    assert report.measured["output"]["head_proportion"] < 3.5
    assert report.measured["input"]["head_proportion"] > 7.0


def test_the_before_after_picture(hero: Path, tmp_path: Path) -> None:
    picture = tmp_path / "hero.png"
    result = sdstylize.stylize(hero, picture=picture, head_proportion=2.0)
    assert result.report.pictures == [str(picture)]
    image = np.asarray(Image.open(picture).convert("RGB"))
    # Three views of 320 px, each in a cell with a 6 px pad and a 20 px label: two rows.
    assert image.shape == (2 * (320 + 26), 3 * (320 + 12), 3)
    for row in range(2):
        for column in range(3):
            cell = image[
                row * 346 + 20 : (row + 1) * 346 - 6, column * 332 + 6 : (column + 1) * 332 - 6
            ]
            assert not render.is_blank(cell)


def test_parameter_defaults_are_the_filters():
    """sdstylize.Parameters mirrors the filter's parameters: same names, same defaults (the
    enums by name; the filter gives their index). The files are not parameters: the skeleton
    file and hints belong to the mesh (`prepare`), the layer has the filter save the skeleton
    it used, and it writes no MeshLab layers. Weights from vertex attributes are the rig path's
    (sdstylize.rig), which gives them with the mesh."""
    from sdfilter import mesh_set, procedural

    defaults = mesh_set(procedural("humanoid_A")).filter_parameter_values(sdstylize.FILTER)
    not_parameters = {
        "skeleton_file",
        "skeleton_hints",
        "save_skeleton_file",
        "inspection_layers",
        "use_weight_attributes",
    }
    enums = {"template": TEMPLATES, "up_axis": UP_AXES}
    assert set(defaults) - not_parameters == set(Parameters.names())
    mirrored = sdstylize.Parameters()
    for name, value in defaults.items():
        if name in not_parameters:
            continue
        if name in enums:
            assert enums[name][value] == getattr(mirrored, name), name
        else:
            assert getattr(mirrored, name) == pytest.approx(value, rel=1e-6), name


def test_the_enum_names_are_the_filters(hero: Path, tmp_path: Path) -> None:
    """The report turns the filter's skeleton_template and up_axis indices into these names."""
    sdstylize.load()
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(hero))
    meshes.apply_filter(sdstylize.FILTER, skeleton_file=str(hero.with_name("hero.skeleton.json")))
    meshes.save_filter_script(str(tmp_path / "sd.mlx"))
    enums = {
        param.get("name"): tuple(
            param.get(f"enum_val{i}") for i in range(int(param.get("enum_cardinality", 0)))
        )
        for param in ET.parse(tmp_path / "sd.mlx").iter("Param")
        if param.get("type") == "RichEnum"
    }
    assert enums == {"template": TEMPLATES, "up_axis": UP_AXES}


@pytest.mark.parametrize(("name", "template"), [("armadillo", "biped"), ("camel", "quadruped")])
def test_a_mesh_without_a_skeleton_file_gets_the_automatic_skeleton(
    tmp_path: Path, name: str, template: str
) -> None:
    mesh = cgal_samples(tmp_path / "in", name) / f"{name}.off"
    out = tmp_path / "out"
    result = sdstylize.stylize(mesh, out / f"{name}.ply")
    skeleton = result.report.skeleton
    assert skeleton["embedded"] and skeleton["file"] is None and skeleton["hints"] is None
    assert skeleton["template"] == template and skeleton["up_axis"] == "+Y"
    assert 0 < skeleton["embedding_cost"] < 0.6
    assert 0 < result.report.timings["embedding"] < result.report.timings["filter"]
    assert result.skeleton.template == template
    # The saved skeleton is a skeleton file of the template, and using it gives the same SD
    # mesh, bit for bit.
    saved = result.save_skeleton(out / f"{name}.skeleton.json")
    assert result.report.skeleton["saved"] == str(saved)
    document = json.loads(saved.read_text())
    assert list(document) == ["format", "version", "template", "joints"]
    assert document["format"] == "sdstylize-skeleton" and document["version"] == 1
    assert document["template"] == template
    assert set(document["joints"]) == {j for bone in BONES[template].values() for j in bone}
    again = sdstylize.stylize(mesh, out / f"{name}.again.ply", skeleton=saved)
    assert not again.report.skeleton["embedded"]
    assert again.report.skeleton["embedding_cost"] is None
    assert again.report.skeleton["template"] == template
    assert (out / f"{name}.again.ply").read_bytes() == (out / f"{name}.ply").read_bytes()


def picked_points(path: Path, points: dict[str, NDArray[np.float64]]) -> Path:
    """A MeshLab picked-points file (.pp) with these named points."""
    rows = "".join(
        '<point x="{!r}" y="{!r}" z="{!r}" name="{}" active="1"/>'.format(*map(float, p), n)
        for n, p in points.items()
    )
    path.write_text(f"<!DOCTYPE PickedPoints><PickedPoints>{rows}</PickedPoints>")
    return path


def test_hints_pin_their_joints_where_they_say(tmp_path: Path) -> None:
    mesh = cgal_samples(tmp_path, "armadillo") / "armadillo.off"
    free = sdstylize.stylize(mesh).skeleton.joints["head_top"]
    wanted = free + [2.0, -3.0, 1.0]  # not where the embedding would put it
    hints = picked_points(tmp_path / "head.pp", {"head_top": wanted})
    result = sdstylize.stylize(mesh, skeleton_hints=hints)
    assert result.skeleton.joints["head_top"].tolist() == wanted.tolist()
    assert result.report.skeleton["hints"] == str(hints) and result.report.skeleton["embedded"]
    assert result.report.skeleton["template"] == "biped"


def test_a_mesh_no_template_fits_is_refused_with_the_fix(tmp_path: Path) -> None:
    torus = pymeshlab.MeshSet()
    torus.create_torus()
    mesh = tmp_path / "torus.ply"
    torus.save_current_mesh(str(mesh))
    with pytest.raises(sdstylize.FilterError) as error:
        sdstylize.stylize(mesh, tmp_path / "never.ply")
    assert "no plausible" in str(error.value) and "skeleton_hints" in str(error.value)
    assert not (tmp_path / "never.ply").exists()
