"""The SD Stylization filter in the real MeshLab 2025.07 GUI, driven through the X server.

Screenshots go to build/test-artifacts/gui/ (each checked not blank when taken, and all of them
again by the last test), with MeshLab's output and preview_timing.json.
"""

from __future__ import annotations

import ast
import json
import re
import shutil
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pymeshlab
import pytest
import sdstylize
from meshlab_gui import (
    ROOT,
    GuiError,
    MeshLab,
    ParameterRow,
    StartMeshLab,
    Widget,
    Window,
    assert_not_blank,
    tree_texts,
    wait_for,
)
from PIL import Image

MENU = ("Filters", "Smoothing, Fairing and Deformation", "SD Stylization")
HUMANOID = ROOT / "build" / "samples" / "procedural" / "humanoid_A.ply"
HUMANOID_SKELETON = HUMANOID.with_name("humanoid_A.skeleton.json")
ARMADILLO = ROOT / "build" / "samples" / "cgal" / "armadillo.off"
ARMADILLO_SKELETON = ROOT / "data" / "skeletons" / "armadillo.skeleton.json"
# The humanoid's neck (between its neck and head joints): the selection to emphasize.
NECK = "(y0 > 1.46) && (y1 > 1.46) && (y2 > 1.46) && (y0 < 1.58) && (y1 < 1.58) && (y2 < 1.58)"
SCREENSHOTS = [
    "start",
    "menu",
    "dialog",
    "tooltip",
    "file_picker",
    "result",
    "selection",
    "error",
    "preview",
    "layers",
]
PREVIEW_STEPS = 7


@dataclass(frozen=True)
class Parameter:
    """One parameter as pymeshlab lists it (print_filter_parameter_list): name, type and
    default (as Python writes it: '', False, 0, 2.5, 'auto')."""

    name: str
    kind: str
    default: str


@pytest.fixture(scope="module")
def parameters() -> list[Parameter]:
    """The filter's parameters in definition order, from pymeshlab (a subprocess: the listing
    is printed by C++ on the process's stdout)."""
    script = (
        "import pymeshlab, sdstylize; sdstylize.load(); "
        f"pymeshlab.print_filter_parameter_list({sdstylize.FILTER!r})"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    ).stdout
    listed = re.finditer(r"^\t(\w+) : (\w+) = (.*)$", out, re.M)
    found = [Parameter(m[1], m[2], m[3].strip()) for m in listed]
    assert found, out
    return found


@pytest.fixture(scope="module")
def neck_selected(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """humanoid_A with its neck faces selected, as a PLY that stores face flags (MeshLab reads
    the selection back from them)."""
    path = tmp_path_factory.mktemp("meshes") / "humanoid_neck_selected.ply"
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(HUMANOID))
    meshes.compute_selection_by_condition_per_face(condselect=NECK)
    assert meshes.current_mesh().selected_face_number() > 100
    meshes.save_current_mesh(str(path), save_face_flag=True)
    return path


def vertices(path: Path) -> np.ndarray:
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(path))
    return meshes.current_mesh().vertex_matrix()


def pymeshlab_result(mesh: Path, **parameters: Any) -> tuple[np.ndarray, dict[str, Any]]:
    sdstylize.load()
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(mesh))
    result = meshes.apply_filter(sdstylize.FILTER, **parameters)
    return meshes.current_mesh().vertex_matrix(), result


def open_dialog(meshlab: MeshLab) -> Window:
    meshlab.trigger_menu(*MENU)
    return dialog(meshlab)


def dialog(meshlab: MeshLab) -> Window:
    return wait_for("the SD Stylization dialog", lambda: meshlab.window("SD Stylization"))


def rows_by_name(meshlab: MeshLab, parameters: list[Parameter]) -> dict[str, ParameterRow]:
    """The dialog's rows by python name: MeshLab lays the parameters out in definition order."""
    rows = meshlab.parameter_rows(dialog(meshlab))
    assert len(rows) == len(parameters), [r.label.text for r in rows]
    return {p.name: row for p, row in zip(parameters, rows, strict=True)}


def editor(meshlab: MeshLab, parameters: list[Parameter], name: str, cls: str) -> Widget:
    return rows_by_name(meshlab, parameters)[name].editor(cls)


def focus_slider(meshlab: MeshLab, parameters: list[Parameter], name: str) -> None:
    """Keyboard focus on a proportion's slider: its text box, then Tab (a click on the slider's
    groove would move it)."""
    meshlab.click(editor(meshlab, parameters, name, "QLineEdit"))
    meshlab.key("Tab")
    wait_for(
        f"{name}'s slider to take the focus",
        lambda: editor(meshlab, parameters, name, "QSlider").raw["focus"],
    )


def pick_file(meshlab: MeshLab, parameters: list[Parameter], name: str, path: Path) -> None:
    """Sets a file parameter with its "..." file picker."""
    row = rows_by_name(meshlab, parameters)[name]
    meshlab.click(next(w for w in row.editors if w.text == "..."))
    meshlab.choose_file(path)
    wait_for(
        f"{name} = {path}",
        lambda: editor(meshlab, parameters, name, "QLineEdit").text == str(path),
    )


def applied(meshlab: MeshLab) -> int:
    """How many times the log says the filter ran."""
    return meshlab.log_text().count("Applied filter: SD Stylization")


def apply(meshlab: MeshLab) -> None:
    before = applied(meshlab)
    meshlab.click(meshlab.dialog_buttons(dialog(meshlab))["Apply"])
    wait_for("the filter to run", lambda: applied(meshlab) > before, timeout=120)


def viewport(meshlab: MeshLab) -> Window:
    """The 3D view (GLArea) as a pseudo-window, for screenshots of the mesh alone."""
    glarea = meshlab.main_window().one("GLArea")
    return Window({**glarea.raw, "title": "GLArea"}, [glarea])


def pixels(path: Path) -> np.ndarray:
    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"), dtype=np.int16)


def changed_fraction(a: Path, b: Path) -> float:
    return float((np.abs(pixels(a) - pixels(b)).max(axis=2) > 24).mean())


def test_meshlab_starts_with_the_plugin_and_the_character(start_meshlab: StartMeshLab) -> None:
    meshlab = start_meshlab(HUMANOID)
    assert meshlab.answered_statistics_prompt, "scratch settings: expected a first start"
    main = meshlab.main_window()
    assert main.title.startswith("MeshLab 2025.07d"), main.title
    wait_for("the character's layer", lambda: meshlab.layer_names() == ["humanoid_A"])
    assert "Opened mesh" in meshlab.log_text()
    assert MENU in set(tree_texts(meshlab.menus()))
    meshlab.screenshot("start")


def test_the_filter_is_listed_in_the_filters_menu(start_meshlab: StartMeshLab) -> None:
    meshlab = start_meshlab(HUMANOID)
    submenu = meshlab.open_menu(*MENU[:-1])
    items = {a["text"]: a for a in submenu.raw["actions"]}
    assert items[MENU[-1]]["enabled"]
    meshlab.screenshot("menu")
    meshlab.screenshot("menu-crop", submenu)
    meshlab.key("Escape", "Escape")


def documented(value: float, tooltip: str, bounds: tuple[float, float]) -> bool:
    """A slider end is documented when it is the tooltip's range bound, or when the tooltip
    explains it as a special value ("0 keeps the input's own ratio")."""
    return value in bounds or re.search(rf"\b{value:g} (keeps|means|=)", tooltip) is not None


TOOLTIP_RANGE = re.compile(r"\[(-?[\d.]+), (-?[\d.]+)\]|[<>]=? ?-?\d")
# Proportions and factors (not the term weights w_*): a slider and its text box.
SLIDERS = re.compile(r"(?!w_)\w+_(proportion|factor)")
# The file parameters: a text box and a "..." file picker.
FILES = {"skeleton_file", "skeleton_hints", "save_skeleton_file"}


def slider_reach(meshlab: MeshLab, parameters: list[Parameter], name: str) -> list[float]:
    """The values a proportion's slider reaches at its two ends (keys Home and End)."""
    focus_slider(meshlab, parameters, name)
    ends = []
    for key in ("Home", "End"):
        meshlab.press(key)
        ends.append(float(editor(meshlab, parameters, name, "QLineEdit").text))
    return ends


# A claim that the filter cannot run without something: "It needs the skeleton file".
NEEDS = re.compile(r"\b(?:needs?|requires?|must be given)\b([^.;:]*)", re.IGNORECASE)
UNSET = ("''", "False", "0")  # the defaults that leave a parameter empty or off
# "The skeleton is embedded automatically", in one sentence (the paper cited below the help
# text is about "automatic rigging", which says nothing of this filter).
AUTOMATIC_SKELETON = re.compile(r"skeleton[^.]*automatic|automatic[^.]*skeleton")


def help_text_drift(help_html: str, parameters: list[Parameter], labels: dict[str, str]) -> list:
    """The claims of the dialog's help text that the parameters' defaults contradict: that the
    filter needs a parameter (named by its label) that is empty or off by default, so that the
    filter runs without it; and, the skeleton file being empty by default, any help that does
    not say the skeleton is automatic."""
    text = " ".join(re.sub(r"<[^>]+>", " ", help_html).split()).lower()
    drift = []
    for p in parameters:
        label = labels[p.name].lower()
        if p.default in UNSET:
            drift += [
                f'the help says the filter needs "{labels[p.name]}" ("{clause.strip()}"), '
                f"which is {p.default} by default"
                for clause in NEEDS.findall(text)
                if label in clause
            ]
    skeleton = next(p for p in parameters if p.name == "skeleton_file")
    if skeleton.default == "''" and not AUTOMATIC_SKELETON.search(text):
        drift.append(
            "the skeleton file is empty by default, and the help does not say the "
            "skeleton is automatic"
        )
    return drift


def test_the_help_text_check_sees_the_old_text(parameters: list[Parameter]) -> None:
    """The check above, on the help text of before the automatic skeleton (so it can fail)."""
    labels = {p.name: p.name.replace("_", " ").capitalize() for p in parameters}
    old = (
        "Turns a character mesh into its <b>SD version</b>. It needs the character's "
        "<i>skeleton file</i>; the <b>selected faces</b> mark signature features."
        "<br><br>Baran, Popovi&#263;, <i>Automatic rigging and animation of 3D "
        "characters</i>, SIGGRAPH 2007."
    )
    assert help_text_drift(old, parameters, labels) == [
        'the help says the filter needs "Skeleton file" ("the character\'s skeleton file"), '
        "which is '' by default",
        "the skeleton file is empty by default, and the help does not say the skeleton is "
        "automatic",
    ]


def test_dialog_labels_tooltips_and_editors(
    start_meshlab: StartMeshLab, parameters: list[Parameter]
) -> None:
    meshlab = start_meshlab(HUMANOID)
    window = open_dialog(meshlab)
    assert window.find("QLabel", sdstylize.FILTER), "the PyMeshLab name box"
    assert window.find("QCheckBox", "Preview"), "the filter must be previewable"
    meshlab.screenshot("dialog")
    meshlab.screenshot("dialog-crop", window)

    rows = rows_by_name(meshlab, parameters)
    # The help text above the parameters says nothing their defaults contradict.
    help_html = window.one_named("filterInfoLabel").text
    assert "SD (super-deformed" in help_html
    labels = {name: row.label.text for name, row in rows.items()}
    assert help_text_drift(help_html, parameters, labels) == []
    assert any(SLIDERS.fullmatch(p.name) for p in parameters), "no proportion to check"
    missing_range = set()
    for p in parameters:
        row = rows[p.name]
        label, tooltip = row.label.text, row.label.tooltip
        assert label and "_" not in label, f"{p.name}: label {label!r}"
        assert tooltip, f"{p.name}: no tooltip"
        if p.kind == "float" and not TOOLTIP_RANGE.search(tooltip):
            missing_range.add(p.name)
        if SLIDERS.fullmatch(p.name):
            assert {w.cls for w in row.editors} == {"QLineEdit", "QSlider"}, p.name
            stated = TOOLTIP_RANGE.search(tooltip)
            assert stated and stated[1], f"{p.name}: tooltip states no [min, max]: {tooltip}"
            bounds = (float(stated[1]), float(stated[2]))
            for end in slider_reach(meshlab, parameters, p.name):
                assert documented(end, tooltip, bounds), (
                    f"{p.name}: the slider reaches {end:g}, the tooltip says {tooltip}"
                )
        elif p.name in FILES:
            assert [w.text for w in row.editors if w.cls == "QPushButton"] == ["..."], p.name
            assert row.editor("QLineEdit")
        elif p.kind == "bool":
            assert row.editor("QCheckBox")
        elif p.kind == "float":
            assert row.editor("QLineEdit")
        else:
            assert len(row.editor("QComboBox").raw["items"]) >= 2, p.name
    assert not missing_range, "tooltips without a range"

    # A tooltip shows when the pointer rests on a label.
    first = rows[parameters[0].name].label
    meshlab.display.xdotool("mousemove", "--sync", *map(str, first.center))
    tip = wait_for("the tooltip", lambda: meshlab.window(cls="QTipLabel"))
    assert tip.widgets[0].text == first.tooltip
    meshlab.screenshot("tooltip")

    # The skeleton file and the hints have file pickers for their kinds of file.
    for name, kind in (("skeleton_hints", "*.pp"), ("skeleton_file", "*.json")):
        meshlab.click(next(w for w in rows[name].editors if w.text == "..."))
        files = meshlab.file_dialog()
        kinds = [w.text for w in files.widgets if w.cls == "QComboBox"]
        assert any(kind in k for k in kinds), (name, kinds)
        if name == "skeleton_hints":
            meshlab.key("Escape")
            wait_for(
                "the hints' file dialog to close", lambda: meshlab.window(cls="QFileDialog") is None
            )
    meshlab.screenshot("file_picker")
    meshlab.choose_file(HUMANOID_SKELETON)
    wait_for(
        "the picked skeleton file",
        lambda: (
            editor(meshlab, parameters, "skeleton_file", "QLineEdit").text == str(HUMANOID_SKELETON)
        ),
    )


def python_call(call: str) -> dict[str, Any]:
    """The keyword arguments of the dialog's "Copy PyMeshLab call" text."""
    tree = ast.parse("f" + call[call.index("(") :], mode="eval")
    assert isinstance(tree.body, ast.Call)
    return {k.arg: ast.literal_eval(k.value) for k in tree.body.keywords if k.arg}


def test_apply_with_a_selection_matches_pymeshlab(
    start_meshlab: StartMeshLab,
    parameters: list[Parameter],
    neck_selected: Path,
    tmp_path: Path,
) -> None:
    meshlab = start_meshlab(neck_selected)
    before = meshlab.screenshot("before-crop", viewport(meshlab))
    open_dialog(meshlab)
    meshlab.replace_text(editor(meshlab, parameters, "head_proportion", "QLineEdit"), "3")
    meshlab.replace_text(editor(meshlab, parameters, "stretch_factor", "QLineEdit"), "1")
    # Picked with the file picker: a path typed into the box reaches the filter, but not the
    # "Copy PyMeshLab call" text (MeshLab counts only picked files as changed).
    pick_file(meshlab, parameters, "skeleton_file", HUMANOID_SKELETON)
    # What a user would paste into Python: the GUI's own account of the parameters it uses.
    meshlab.click(dialog(meshlab).one("QPushButton", "Copy PyMeshLab call to clipboard"))
    call = python_call(wait_for("the PyMeshLab call", meshlab.clipboard))
    assert call == {
        "head_proportion": 3.0,
        "stretch_factor": 1.0,
        "skeleton_file": str(HUMANOID_SKELETON),
    }
    apply(meshlab)
    expected, result = pymeshlab_result(neck_selected, **call)
    assert f"; {result['marked_vertices']} marked vertices;" in meshlab.log_text()

    meshlab.click(meshlab.dialog_buttons(dialog(meshlab))["Close"])
    wait_for("the dialog to close", lambda: meshlab.window("SD Stylization") is None)
    meshlab.screenshot("result")
    after = meshlab.screenshot("result-crop", viewport(meshlab))
    assert changed_fraction(before, after) > 0.005, "the view did not change"

    exported = vertices(meshlab.export_mesh(tmp_path / "gui_result.ply"))
    original = vertices(neck_selected)
    diagonal = float(np.linalg.norm(original.max(axis=0) - original.min(axis=0)))
    assert np.abs(exported - original).max() > 0.05 * diagonal, "the mesh did not change"
    # The same code on the same numbers (both paths hand the filter float32 parameters): equal
    # up to the summation order of a multithreaded solve (bit-identical when measured).
    np.testing.assert_allclose(exported, expected, rtol=0, atol=1e-7 * diagonal)


def test_inspection_layers_show_in_the_layer_dialog(
    start_meshlab: StartMeshLab, parameters: list[Parameter], tmp_path: Path
) -> None:
    """With no skeleton file and Inspection layers ticked, Apply embeds the skeleton and adds
    the input and target skeletons and the bone weights as layers named for what they are; the
    character's own layer is the one that changes."""
    meshlab = start_meshlab(HUMANOID)
    wait_for("the character's layer", lambda: meshlab.layer_names() == ["humanoid_A"])
    open_dialog(meshlab)
    box = editor(meshlab, parameters, "inspection_layers", "QCheckBox").rect
    meshlab.click((box[0] + 8, box[1] + box[3] // 2))  # on the tick box (the widget is wide)
    wait_for(
        "Inspection layers ticked",
        lambda: editor(meshlab, parameters, "inspection_layers", "QCheckBox").raw["checked"],
    )
    apply(meshlab)
    assert "biped fit: cost" in meshlab.log_text()  # the skeleton was embedded
    wait_for("the inspection layers", lambda: len(meshlab.layer_names()) == 4)
    assert sorted(meshlab.layer_names()) == sorted(
        ["humanoid_A", "SD skeleton (input)", "SD skeleton (target)", "SD bone weights"]
    )
    meshlab.click(meshlab.dialog_buttons(dialog(meshlab))["Close"])
    wait_for("the dialog to close", lambda: meshlab.window("SD Stylization") is None)
    meshlab.screenshot("layers")


def test_faces_selected_with_the_selection_tool_are_the_signature(
    start_meshlab: StartMeshLab, parameters: list[Parameter]
) -> None:
    """The user's way to mark a signature feature: Edit > Select Faces in a rectangular
    region, a rectangle dragged over the head, then the filter."""
    meshlab = start_meshlab(HUMANOID)
    meshlab.trigger_menu("Edit", "Select Faces in a rectangular region")
    wait_for("the selection mode", lambda: "Started Mode Select Faces" in meshlab.log_text())
    # The view frames the whole character: its head is in the top middle.
    x, y, w, h = viewport(meshlab).rect
    meshlab.drag((x + w * 42 // 100, y + h * 12 // 100), (x + w * 58 // 100, y + h * 30 // 100))
    meshlab.screenshot("selection")
    open_dialog(meshlab)
    pick_file(meshlab, parameters, "skeleton_file", HUMANOID_SKELETON)
    apply(meshlab)
    marked = int(last_number(meshlab.log_text(), r"; (\d+) marked vertices;"))
    assert 0 < marked < len(vertices(HUMANOID)) // 4, marked


def test_invalid_parameters_show_the_error_and_keep_the_mesh(
    start_meshlab: StartMeshLab, parameters: list[Parameter], tmp_path: Path
) -> None:
    meshlab = start_meshlab(HUMANOID)
    open_dialog(meshlab)

    def fails_with(message: str) -> Window:
        meshlab.click(meshlab.dialog_buttons(dialog(meshlab))["Apply"])
        box = meshlab.message_box()
        assert box.title == "Filter Failure"
        text = " ".join(w.text for w in box.widgets if w.cls == "QLabel")
        assert message in text, text
        return box

    # A skeleton file that is not there.
    missing = tmp_path / "missing.skeleton.json"
    meshlab.replace_text(editor(meshlab, parameters, "skeleton_file", "QLineEdit"), str(missing))
    box = fails_with(f'cannot read the skeleton file "{missing}"')
    meshlab.click(box.one("QPushButton", "OK"))
    # The slider reaches values the filter refuses: 0.2 of [0, 5] in 1 % steps.
    meshlab.replace_text(
        editor(meshlab, parameters, "skeleton_file", "QLineEdit"), str(HUMANOID_SKELETON)
    )
    focus_slider(meshlab, parameters, "body_to_feet_proportion")
    meshlab.key("Home", "Right", "Right", "Right", "Right")
    wait_for(
        "body_to_feet_proportion at 0.2",
        lambda: editor(meshlab, parameters, "body_to_feet_proportion", "QLineEdit").text == "0.2",
    )
    box = fails_with("body_to_feet_proportion = 0.2 is outside its range [0.3, 5]")
    meshlab.screenshot("error")
    meshlab.click(box.one("QPushButton", "OK"))
    wait_for("the error box to close", lambda: meshlab.window(cls="QMessageBox") is None)

    meshlab.click(meshlab.dialog_buttons(dialog(meshlab))["Close"])
    exported = vertices(meshlab.export_mesh(tmp_path / "after_errors.ply"))
    np.testing.assert_array_equal(exported, vertices(HUMANOID))
    assert "Applied filter" not in meshlab.log_text()


def last_number(text: str, pattern: str) -> float:
    return float(re.findall(pattern, text)[-1])


def test_live_preview_re_solves_from_the_saved_mesh(
    start_meshlab: StartMeshLab,
    parameters: list[Parameter],
    artifacts: Path,
    tmp_path: Path,
) -> None:
    """The Armadillo (26,002 vertices): Preview on, then the head proportion's slider moved a
    step at a time. Each step must re-solve with the cached factorization; the times are
    written to preview_timing.json: the filter's solve, MeshLab's "Applied filter" time and
    the whole round trip from the key press until MeshLab is idle (mesh restored, filter run,
    mesh stored, view redrawn), as the probe measured it."""
    meshlab = start_meshlab(ARMADILLO)
    window = open_dialog(meshlab)
    # Out of the way of the mesh, as a user would put it: over the layer panel.
    x, y, w, _ = window.rect
    screen_width = meshlab.main_window().rect[2]
    meshlab.drag((x + 60, y + 8), (screen_width - w + 60, y + 8))
    wait_for("the dialog to move", lambda: dialog(meshlab).rect[0] > x + 200)
    meshlab.replace_text(
        editor(meshlab, parameters, "skeleton_file", "QLineEdit"), str(ARMADILLO_SKELETON)
    )
    # From the classic 2.5: the slider's steps right of the default 0 (the SD head) are below
    # the range's 1.5, which the filter refuses.
    meshlab.replace_text(editor(meshlab, parameters, "head_proportion", "QLineEdit"), "2.5")
    meshlab.toggle(dialog(meshlab).one("QCheckBox", "Preview"))
    wait_for("the first preview", lambda: applied(meshlab) == 1, timeout=120)
    first = meshlab.log_text()
    assert " solved in " in first, first

    focus_slider(meshlab, parameters, "head_proportion")
    meshlab.latencies()
    steps: list[dict[str, float]] = []
    for _ in range(3 * PREVIEW_STEPS):
        if len(steps) == PREVIEW_STEPS:
            break
        text = editor(meshlab, parameters, "head_proportion", "QLineEdit").text
        runs = applied(meshlab)
        meshlab.key("Right")
        # MeshLab's slider drops some steps (its float round trip maps the new position back
        # to the old text): those change nothing and run nothing.
        inputs = wait_for("the key's latency", meshlab.latencies, timeout=60)
        if editor(meshlab, parameters, "head_proportion", "QLineEdit").text == text:
            continue
        log = wait_for("the re-run", lambda r=runs: applied(meshlab) > r and meshlab.log_text())
        summary = [line for line in log.splitlines() if "on the skeleton" in line][-1]
        assert "re-solved in" in summary, summary
        steps.append(
            {
                "head_proportion": float(
                    editor(meshlab, parameters, "head_proportion", "QLineEdit").text
                ),
                "solve_ms": 1000 * last_number(log, r"re-solved in ([\d.]+) s"),
                "applied_ms": last_number(log, r"Applied filter: SD Stylization in (\d+) msec"),
                "redraw_starts_ms": inputs[0]["paint_ms"],
                "round_trip_ms": inputs[0]["latency_ms"],
            }
        )
    assert len(steps) == PREVIEW_STEPS, steps
    assert meshlab.log_text().count("re-solved in") == PREVIEW_STEPS
    meshlab.screenshot("preview")

    timing = {
        "mesh": str(ARMADILLO.relative_to(ROOT)),
        "vertices": int(vertices(ARMADILLO).shape[0]),
        "first_preview_s": last_number(first, r" solved in ([\d.]+) s"),
        "median": {
            key: statistics.median(s[key] for s in steps)
            for key in ("solve_ms", "applied_ms", "redraw_starts_ms", "round_trip_ms")
        },
        "goal_ms": 100,
        "steps": steps,
    }
    (artifacts / "preview_timing.json").write_text(json.dumps(timing, indent=2) + "\n")
    # A guard, not the goal: a re-run that factors again takes seconds.
    assert timing["median"]["applied_ms"] < 0.5 * 1000 * timing["first_preview_s"], timing

    # Each preview starts from the saved mesh, not from the previous preview: the last one is
    # the filter's result on the original Armadillo (the dialog reads its text as a float32);
    # with Preview off the original is back.
    last = np.float32(editor(meshlab, parameters, "head_proportion", "QLineEdit").text)
    expected, _ = pymeshlab_result(
        ARMADILLO, skeleton_file=str(ARMADILLO_SKELETON), head_proportion=float(last)
    )
    diagonal = float(np.linalg.norm(expected.max(axis=0) - expected.min(axis=0)))
    previewed = vertices(meshlab.export_mesh(tmp_path / "preview.ply"))
    np.testing.assert_allclose(previewed, expected, rtol=0, atol=1e-7 * diagonal)
    meshlab.toggle(dialog(meshlab).one("QCheckBox", "Preview"))
    restored = vertices(meshlab.export_mesh(tmp_path / "restored.ply"))
    np.testing.assert_array_equal(restored, vertices(ARMADILLO))


def settled_log(meshlab: MeshLab) -> str:
    """The log once the filter has stopped running (no new run for half a second)."""
    seen: list[int] = []

    def quiet() -> str | None:
        log = meshlab.log_text()
        seen.append(log.count("Applied filter"))
        time.sleep(0.5)
        return log if len(seen) > 1 and seen[-1] == seen[-2] else None

    return wait_for("the previews to settle", quiet, timeout=120)


def test_preview_ends_on_the_typed_value(
    start_meshlab: StartMeshLab, parameters: list[Parameter]
) -> None:
    """Typing a proportion re-runs the preview at every keystroke ("3", "3.", "3.2", "3.25");
    the preview must end on the value in the box."""
    meshlab = start_meshlab(ARMADILLO)
    open_dialog(meshlab)
    meshlab.replace_text(
        editor(meshlab, parameters, "skeleton_file", "QLineEdit"), str(ARMADILLO_SKELETON)
    )
    # From the classic 2.5: the slider's steps right of the default 0 (the SD head) are below
    # the range's 1.5, which the filter refuses.
    meshlab.replace_text(editor(meshlab, parameters, "head_proportion", "QLineEdit"), "2.5")
    meshlab.toggle(dialog(meshlab).one("QCheckBox", "Preview"))
    wait_for("the first preview", lambda: applied(meshlab) == 1, timeout=120)
    for value in ("3.25", "2.5", "3.25", "2.5"):
        meshlab.replace_text(editor(meshlab, parameters, "head_proportion", "QLineEdit"), value)
        previewed = last_number(settled_log(meshlab), r"head proportion ([\d.]+) on the skeleton")
        assert previewed == float(value), f"box {value}, preview at {previewed}"


def test_the_plugin_loads_from_the_per_user_plugin_folder(
    start_meshlab: StartMeshLab, gui_run_dir: Path, tmp_path: Path
) -> None:
    """The README's install path for an official MeshLab 2025.07d: the plugin copied into
    <data>/VCG/MeshLab_64bit_dp/MeshLabExtraPlugins/2025.07d, none in MeshLab's own folder."""
    bare = tmp_path / "meshlab-without-sd"
    shutil.copytree(gui_run_dir, bare, symlinks=True)
    (bare / "plugins" / sdstylize.plugin_path().name).unlink()
    meshlab = start_meshlab(HUMANOID, run_dir=bare)
    assert MENU not in set(tree_texts(meshlab.menus()))
    meshlab.stop()

    extra = meshlab.scratch / "data" / "VCG" / "MeshLab_64bit_dp" / "MeshLabExtraPlugins"
    (extra / "2025.07d").mkdir(parents=True, exist_ok=True)
    shutil.copy(sdstylize.plugin_path(), extra / "2025.07d")
    meshlab.start(HUMANOID)
    assert MENU in set(tree_texts(meshlab.menus()))


def test_known_meshlab_bug_a_script_naming_a_missing_filter_crashes(
    start_meshlab: StartMeshLab, tmp_path: Path
) -> None:
    """MeshLab 2025.07's MainWindow::runFilterScript dereferences PM.filterAction(name)
    without a check: a .mlx naming a filter that is not loaded segfaults the GUI. This test
    pins the bug (test_filter_scripts.py guards the repo's scripts against it); if a MeshLab
    fix lands, it fails and the note can go."""
    script = tmp_path / "missing.mlx"
    script.write_text(
        '<!DOCTYPE FilterScript>\n<FilterScript>\n <filter name="No Such Filter"/>\n'
        "</FilterScript>\n"
    )
    meshlab = start_meshlab(HUMANOID, expect_crash=True)
    meshlab.trigger_menu("Filters", "Show current filter script")
    scripts = wait_for("the filter script dialog", lambda: meshlab.window(cls="FilterScriptDialog"))
    meshlab.click(meshlab.dialog_buttons(scripts)["Open Script"])
    meshlab.choose_file(script)
    meshlab.click(meshlab.dialog_buttons(scripts)["Apply Script"])
    assert meshlab.process is not None
    assert meshlab.process.wait(timeout=30) == -11, "expected SIGSEGV"


def test_screenshots_are_not_blank(artifacts: Path) -> None:
    """Every screenshot this run took shows something (the tests check each one as they take
    it; this checks the artifacts a reviewer will look at)."""
    missing = [name for name in SCREENSHOTS if not (artifacts / f"{name}.png").is_file()]
    assert not missing, f"screenshots not taken: {missing}"
    for path in sorted(artifacts.glob("*.png")):
        assert_not_blank(path)


def test_the_blank_check_catches_a_blank_picture(tmp_path: Path) -> None:
    blank = tmp_path / "blank.png"
    Image.new("RGB", (64, 64), (40, 40, 40)).save(blank)
    with pytest.raises(GuiError, match="looks blank"):
        assert_not_blank(blank)


def seam_split_obj(path: Path) -> Path:
    """The humanoid as a game export writes it: cut into UV charts, every chart with its own copy
    of the vertices on its border (distinct `v` lines at one position) and its own `vt`s."""
    original = vertices(HUMANOID)
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(HUMANOID))
    faces = meshes.current_mesh().face_matrix()
    # Charts: the faces on either side of the body's plane of symmetry, and above or below
    # the waist; each copies the vertices it shares with another.
    centroid = original[faces].mean(axis=1)
    chart = (centroid[:, 0] > 0).astype(int) + 2 * (centroid[:, 1] > 0.9)
    points, uvs, rows = [], [], []
    copy: dict[tuple[int, int], int] = {}
    for f, face in enumerate(faces):
        row = []
        for v in face:
            key = (int(v), int(chart[f]))
            if key not in copy:
                copy[key] = len(points)
                points.append(original[v])
                uvs.append((0.25 * chart[f] + 0.2 * original[v][0] % 0.2, original[v][1] / 2))
            row.append(copy[key] + 1)
        rows.append(row)
    lines = [f"v {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}" for p in points]
    lines += [f"vt {u:.6f} {w:.6f}" for u, w in uvs]
    lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in rows]
    path.write_text("\n".join(lines) + "\n")
    assert len(points) > len(original)
    return path


def test_a_seam_split_obj_comes_out_without_cracks(
    start_meshlab: StartMeshLab, tmp_path: Path
) -> None:
    """A user opens an OBJ with UV seams in MeshLab and applies the filter at its defaults:
    every copy of a seam vertex lands at one position (no crack), the count and order kept."""
    mesh = seam_split_obj(tmp_path / "seams.obj")
    before = vertices(mesh)
    meshlab = start_meshlab(mesh)
    open_dialog(meshlab)
    apply(meshlab)
    meshlab.click(meshlab.dialog_buttons(dialog(meshlab))["Close"])
    wait_for("the dialog to close", lambda: meshlab.window("SD Stylization") is None)
    meshlab.screenshot("seams")
    after = vertices(meshlab.export_mesh(tmp_path / "seams_result.ply"))
    assert after.shape == before.shape
    height = np.ptp(after[:, 1])
    assert height < 0.8 * np.ptp(before[:, 1]), "the character did not become SD"
    _, first, copies = np.unique(before, axis=0, return_index=True, return_inverse=True)
    assert len(first) < len(before), "the file has no seams"
    crack = np.abs(after - after[first][copies.ravel()]).max()
    assert crack <= 1e-6 * height, crack
