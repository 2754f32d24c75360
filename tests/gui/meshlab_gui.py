"""Drives the real MeshLab 2025.07 GUI (build/gui, see scripts/setup/build_gui.sh) under Xvfb.

Every input goes through the X server (xdotool: clicks, keys, typing), as a user's would. The
probe LD_PRELOADed into MeshLab (scripts/gui/probe/gui_probe.cpp) only reports what is on the
screen: windows, widgets with their geometry, texts and tooltips, menus, and how long each input
took until MeshLab was idle again. MeshLab's settings go to a scratch folder (XDG_CONFIG_HOME,
XDG_DATA_HOME, HOME), so a run leaves nothing behind and starts like a first start.
"""

from __future__ import annotations

import datetime
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from PIL import Image

T = TypeVar("T")

ROOT = Path(__file__).resolve().parents[2]

SCREEN = (1600, 1200)
STATISTICS_PROMPT = "Send Anonymous Statistics"
# Qt's English names, whatever the locale.
WEEKDAYS = ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")
MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")
# The programs the harness runs, and their Debian packages.
TOOLS = {
    "Xvfb": "xvfb",
    "openbox": "openbox",
    "xprop": "x11-utils",
    "xdotool": "xdotool",
    "import": "imagemagick",
}


class GuiError(AssertionError):
    """The GUI did not do what a test waited for (the message says what and what was seen)."""


def wait_for(what: str, check: Callable[[], T | None], timeout: float = 30.0) -> T:
    """Polls `check` until it returns something truthy; fails naming `what` after `timeout` s."""
    deadline = time.monotonic() + timeout
    while True:
        result = check()
        if result:
            return result
        if time.monotonic() > deadline:
            raise GuiError(f"timed out after {timeout:.0f} s waiting for {what}")
        time.sleep(0.05)


@dataclass(frozen=True)
class Widget:
    """One visible widget as the probe reported it; `rect` is in screen coordinates."""

    raw: dict[str, Any]

    @property
    def cls(self) -> str:
        return str(self.raw["class"])

    @property
    def text(self) -> str:
        return str(self.raw.get("text", ""))

    @property
    def tooltip(self) -> str:
        return str(self.raw.get("tooltip", ""))

    @property
    def rect(self) -> tuple[int, int, int, int]:
        r = self.raw["rect"]
        return r["x"], r["y"], r["w"], r["h"]

    @property
    def center(self) -> tuple[int, int]:
        x, y, w, h = self.rect
        return x + w // 2, y + h // 2

    @property
    def grid(self) -> tuple[str, int, int] | None:
        g = self.raw.get("grid")
        return (g["layout"], g["row"], g["column"]) if g else None


@dataclass(frozen=True)
class Window:
    """A visible top-level window and its visible widgets, in the probe's (tree) order."""

    raw: dict[str, Any]
    widgets: list[Widget] = field(default_factory=list)

    @property
    def title(self) -> str:
        return str(self.raw["title"])

    @property
    def cls(self) -> str:
        return str(self.raw["class"])

    @property
    def rect(self) -> tuple[int, int, int, int]:
        r = self.raw["rect"]
        return r["x"], r["y"], r["w"], r["h"]

    def find(self, cls: str | None = None, text: str | None = None) -> list[Widget]:
        """Widgets of class `cls` (exact) whose text, mnemonics removed, equals `text`."""
        return [
            w
            for w in self.widgets
            if (cls is None or w.cls == cls) and (text is None or w.text.replace("&", "") == text)
        ]

    def one_named(self, name: str) -> Widget:
        found = [w for w in self.widgets if w.raw.get("name") == name]
        if len(found) != 1:
            raise GuiError(f"{len(found)} widgets named {name!r} in {self.title!r}")
        return found[0]

    def one(self, cls: str | None = None, text: str | None = None) -> Widget:
        found = self.find(cls, text)
        if len(found) != 1:
            seen = sorted({f"{w.cls}:{w.text[:40]!r}" for w in self.widgets})
            raise GuiError(f"{len(found)} widgets {cls} {text!r} in {self.title!r}; seen {seen}")
        return found[0]


@dataclass(frozen=True)
class ParameterRow:
    """One row of a filter dialog: the parameter's label and its editor widgets."""

    label: Widget
    editors: list[Widget]

    def editor(self, cls: str) -> Widget:
        found = [w for w in self.editors if w.cls == cls]
        if len(found) != 1:
            raise GuiError(f"row {self.label.text!r} has {[w.cls for w in self.editors]}")
        return found[0]


class Display:
    """Xvfb with an openbox window manager (so windows get title bars, focus and stacking as
    on a desktop). Xvfb picks a free display number itself (-displayfd)."""

    def __init__(self, scratch: Path) -> None:
        self.scratch = scratch
        self._processes: list[subprocess.Popen[bytes]] = []
        self.name = ""

    def start(self) -> Display:
        missing = [tool for tool in TOOLS if shutil.which(tool) is None]
        if missing:
            packages = sorted({TOOLS[tool] for tool in missing})
            raise GuiError(f"missing {missing}: install the Debian packages {packages}")
        read_end, write_end = os.pipe()
        width, height = SCREEN
        log = (self.scratch / "xvfb.log").open("wb")
        screen = f"{width}x{height}x24"
        xvfb = subprocess.Popen(
            ["Xvfb", "-displayfd", str(write_end), "-screen", "0", screen, "-nolisten", "tcp"],
            pass_fds=(write_end,),
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        self._processes.append(xvfb)
        os.close(write_end)
        with os.fdopen(read_end) as stream:
            number = stream.readline().strip()
        if not number:
            raise GuiError(f"Xvfb did not start: {(self.scratch / 'xvfb.log').read_text()}")
        self.name = f":{number}"
        wm_log = (self.scratch / "openbox.log").open("wb")
        self._processes.append(
            subprocess.Popen(
                ["openbox", "--sm-disable"],
                env=self.env(),
                stdout=wm_log,
                stderr=subprocess.STDOUT,
            )
        )
        wait_for("the window manager", self._wm_running, timeout=15)
        return self

    def _wm_running(self) -> bool:
        out = subprocess.run(
            ["xprop", "-root", "_NET_SUPPORTING_WM_CHECK"],
            env=self.env(),
            capture_output=True,
            text=True,
        ).stdout
        return "window id" in out

    def env(self) -> dict[str, str]:
        return {**os.environ, "DISPLAY": self.name}

    def xdotool(self, *args: str) -> None:
        subprocess.run(["xdotool", *args], env=self.env(), check=True)

    def screenshot(self, path: Path, rect: tuple[int, int, int, int] | None = None) -> Path:
        """The screen (or `rect` of it) as a PNG, taken with imagemagick's `import`."""
        path.parent.mkdir(parents=True, exist_ok=True)
        grab = path.with_suffix(".full.png")
        subprocess.run(
            ["import", "-window", "root", str(grab)], env=self.env(), check=True, timeout=30
        )
        with Image.open(grab) as image:
            picture = image.convert("RGB")
        grab.unlink()
        if rect is not None:
            x, y, w, h = rect
            picture = picture.crop((max(x, 0), max(y, 0), x + w, y + h))
        picture.save(path)
        return path

    def stop(self) -> None:
        for process in reversed(self._processes):
            process.terminate()
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        self._processes.clear()


def content_fraction(path: Path, tolerance: int = 12) -> float:
    """The fraction of pixels farther than `tolerance` from the image's median colour."""
    with Image.open(path) as image:
        pixels = np.asarray(image.convert("RGB"), dtype=np.int16)
    distance = np.abs(pixels - np.median(pixels, axis=(0, 1))).max(axis=2)
    return float((distance > tolerance).mean())


def assert_not_blank(path: Path, minimum: float = 0.02) -> None:
    """A screenshot shows something: enough pixels differ from its dominant colour."""
    fraction = content_fraction(path)
    if fraction < minimum:
        raise GuiError(f"{path} looks blank: {fraction:.1%} of its pixels differ from the median")


StartMeshLab = Callable[..., "MeshLab"]


class MeshLab:
    """One MeshLab process on `display`, with the probe and scratch settings."""

    def __init__(self, display: Display, run_dir: Path, scratch: Path, artifacts: Path) -> None:
        self.display = display
        self.run_dir = run_dir
        self.scratch = scratch
        self.artifacts = artifacts
        # A socket path must stay under 108 bytes: not in pytest's long tmp_path.
        self.socket_path = Path(tempfile.mkdtemp(prefix="sdgui-")) / "probe"
        self.log_path = scratch / "meshlab.log"
        self.process: subprocess.Popen[bytes] | None = None
        self.answered_statistics_prompt = False

    # --- process ---

    def start(self, *files: Path) -> MeshLab:
        """Starts MeshLab on `files` and waits for its main window."""
        home = self.scratch / "home"
        runtime = self.scratch / "runtime"
        for folder in (home, runtime, self.scratch / "config", self.scratch / "data"):
            folder.mkdir(parents=True, exist_ok=True)
        runtime.chmod(0o700)
        self._seed_settings()
        env = {
            key: value
            for key, value in self.display.env().items()
            if not key.startswith(("QT_", "LD_", "XDG_"))
        }
        env.update(
            HOME=str(home),
            XDG_CONFIG_HOME=str(self.scratch / "config"),
            XDG_DATA_HOME=str(self.scratch / "data"),
            XDG_CACHE_HOME=str(self.scratch / "cache"),
            XDG_RUNTIME_DIR=str(runtime),
            LD_PRELOAD=str(self.run_dir / "libsdstylize_gui_probe.so"),
            SDSTYLIZE_GUI_PROBE=str(self.socket_path),
        )
        self.socket_path.parent.mkdir(exist_ok=True)
        self.socket_path.unlink(missing_ok=True)
        with self.log_path.open("ab") as log:
            self.process = subprocess.Popen(
                [str(self.run_dir / "meshlab"), *map(str, files)],
                env=env,
                stdout=log,
                stderr=subprocess.STDOUT,
                cwd=self.scratch,
            )
        try:
            wait_for("the probe in MeshLab", self._probe_answers, timeout=60)
        except GuiError as error:
            raise GuiError(f"{error}; MeshLab's output:\n{self.output()}") from None
        self._first_window()
        return self

    def _seed_settings(self) -> None:
        """Settings as if MeshLab had checked for a new version today: else a first start asks
        meshlab.net and, when a newer MeshLab is out, opens a "new version" box at a random
        moment. The first-start statistics prompt is left as it is."""
        settings = self.scratch / "config" / "VCG" / "MeshLab_64bit_dp.conf"
        if settings.exists():
            return
        today = datetime.date.today()
        # QDate::toString() in Qt::TextDate, which MeshLab parses back.
        weekday = WEEKDAYS[today.weekday()]
        month = MONTHS[today.month - 1]
        settings.parent.mkdir(parents=True, exist_ok=True)
        settings.write_text(
            "[General]\ndontRemindMeAboutUpgrade=true\n"
            f"lastTimeMeshLabVersionCheckedOnStart={weekday} {month} {today.day} {today.year}\n"
        )

    def _probe_answers(self) -> bool:
        self.assert_running()
        try:
            return "pid" in self.probe("ping")
        except OSError:
            return False

    def _first_window(self) -> None:
        """Waits for the main window. The first start asks first whether to send usage
        statistics (a modal box): answered No. Any other box (e.g. plugins that failed to load)
        is an error."""

        def shown() -> Window | None:
            box = self.window(cls="QMessageBox")
            return box or self.main_window_now()

        first = wait_for("MeshLab's main window", shown, timeout=60)
        if first.cls == "QMessageBox" and first.title == STATISTICS_PROMPT:
            self.click(first.one("QPushButton", "No"))
            self.answered_statistics_prompt = True
            first = wait_for("MeshLab's main window", shown, timeout=60)
        if first.cls == "QMessageBox":
            self.screenshot("unexpected-message-box", check=False)
            text = " ".join(w.text for w in first.widgets if w.cls == "QLabel")
            raise GuiError(f"MeshLab showed {first.title!r}: {text}")

    def output(self) -> str:
        """The end of MeshLab's stdout and stderr."""
        return self.log_path.read_text(errors="replace")[-3000:]

    def assert_running(self) -> None:
        if self.process is None or self.process.poll() is not None:
            code = None if self.process is None else self.process.returncode
            raise GuiError(
                f"MeshLab is not running (exit status {code}); its output:\n{self.output()}"
            )

    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    def stop(self) -> None:
        if self.process is None:
            return
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        shutil.copy(self.log_path, self.artifacts / f"{self.scratch.name}.meshlab.log")
        shutil.rmtree(self.socket_path.parent, ignore_errors=True)
        self.process = None

    # --- the probe ---

    def probe(self, command: str, timeout: float = 120.0) -> Any:
        """One probe command. MeshLab answers from its event loop, so a busy MeshLab (a filter
        running) answers when it is done."""
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as connection:
            connection.settimeout(timeout)
            connection.connect(str(self.socket_path))
            connection.sendall(command.encode() + b"\n")
            reply = b""
            while not reply.endswith(b"\n"):
                chunk = connection.recv(1 << 20)
                if not chunk:
                    raise OSError("the probe closed the connection")
                reply += chunk
        return json.loads(reply)

    def windows(self) -> list[Window]:
        return [
            Window(w, [Widget(x) for x in w["widgets"]])
            for w in self.probe("widgets")
            if w["rect"]["w"] > 0
        ]

    def window(self, title: str | None = None, cls: str | None = None) -> Window | None:
        """The visible top-level window with this title and/or class, if there is exactly one."""
        found = [
            w
            for w in self.windows()
            if (title is None or w.title == title) and (cls is None or w.cls == cls)
        ]
        return found[0] if len(found) == 1 else None

    def main_window_now(self) -> Window | None:
        return self.window(cls="MainWindow")

    def main_window(self) -> Window:
        return wait_for("MeshLab's main window", self.main_window_now)

    def menus(self) -> list[dict[str, Any]]:
        return list(self.probe("menus"))

    def latencies(self) -> list[dict[str, Any]]:
        """The inputs since the last call, each with its latency_ms until MeshLab was idle."""
        return list(self.probe("latency"))

    def log_text(self) -> str:
        """MeshLab's log pane (under the layers)."""
        return self.main_window().one_named("logPlainTextEdit").text

    def layer_names(self) -> list[str]:
        """The project's layers as the layer dialog lists them (each row shows the visibility
        icon, the layer id and the name, with " *" once modified)."""
        tree = self.main_window().one_named("meshTreeWidget")
        return [item["texts"][-1].removesuffix(" *") for item in tree.raw.get("items", [])]

    def clipboard(self) -> str:
        return str(self.probe("clipboard")["text"])

    # --- input, through the X server ---

    def click(self, target: Widget | tuple[int, int], button: int = 1) -> None:
        x, y = target.center if isinstance(target, Widget) else target
        self.display.xdotool("mousemove", "--sync", str(x), str(y))
        self.display.xdotool("click", str(button))

    def drag(self, start: tuple[int, int], end: tuple[int, int], steps: int = 10) -> None:
        """Drags with the left button, in steps and at a hand's pace: MeshLab's selection
        tools track the rectangle through repaints, and a window moves on motion."""
        self.display.xdotool("mousemove", "--sync", *map(str, start))
        time.sleep(0.2)
        self.display.xdotool("mousedown", "1")
        time.sleep(0.2)
        for i in range(1, steps + 1):
            x = start[0] + (end[0] - start[0]) * i // steps
            y = start[1] + (end[1] - start[1]) * i // steps
            self.display.xdotool("mousemove", "--sync", str(x), str(y))
            time.sleep(0.05)
        time.sleep(0.2)
        self.display.xdotool("mouseup", "1")

    def toggle(self, checkbox: Widget) -> None:
        """Clicks a check box on its indicator (a click right of its text misses it)."""
        x, y, _, h = checkbox.rect
        self.click((x + 8, y + h // 2))

    def key(self, *keys: str) -> None:
        self.display.xdotool("key", "--delay", "30", *keys)

    def press(self, *keys: str) -> None:
        """Presses keys and waits until MeshLab has handled them (the probe saw input, then
        none for two polls) and is idle."""
        self.latencies()
        self.key(*keys)
        wait_for(f"MeshLab to handle {keys}", self.latencies)
        quiet = 0
        while quiet < 2:
            time.sleep(0.1)
            quiet = 0 if self.latencies() else quiet + 1

    def type(self, text: str) -> None:
        self.display.xdotool("type", "--delay", "20", text)

    def replace_text(self, editor: Widget, text: str) -> None:
        """Types `text` into a line edit in place of its content."""
        self.click(editor)
        self.key("ctrl+a")
        self.type(text)

    def open_menu(self, *path: str) -> Window:
        """Opens the menu bar's `path[0]`, then each submenu; returns the last menu shown."""
        bar = self.main_window().one("QMenuBar")
        self.click(self._action_point(bar.raw, path[0]))
        menu = wait_for(f"menu {path[0]!r}", lambda: self._menu(path[0]))
        for title in path[1:]:
            # A click opens a submenu at once (hovering waits for Qt's popup delay).
            self.click(self._action_point(menu, title))
            menu = wait_for(f"submenu {title!r}", lambda t=title: self._menu(t))
        return Window(menu, [Widget(menu)])

    def trigger_menu(self, *path: str) -> None:
        """Clicks the menu item at the end of `path`."""
        menu = self.open_menu(*path[:-1])
        self.click(self._action_point(menu.raw, path[-1]))

    def _menu(self, title: str) -> dict[str, Any] | None:
        # Popup menus are top-level windows (QMenu or a subclass) with actions.
        for window in self.windows():
            top = window.widgets[0].raw if window.widgets else {}
            if "actions" in top and top["text"].replace("&", "") == title.replace("&", ""):
                return top
        return None

    @staticmethod
    def _action_point(menu: dict[str, Any], text: str) -> tuple[int, int]:
        for action in menu["actions"]:
            if action["text"].replace("&", "") == text.replace("&", ""):
                if not action["enabled"]:
                    raise GuiError(f"menu item {text!r} is disabled")
                r = action["rect"]
                return r["x"] + r["w"] // 2, r["y"] + r["h"] // 2
        raise GuiError(f"no item {text!r} in {[a['text'] for a in menu['actions']]}")

    # --- higher level ---

    def screenshot(self, name: str, window: Window | None = None, check: bool = True) -> Path:
        """Saves build/test-artifacts/gui/<name>.png (of `window` only if given), checked not
        blank."""
        path = self.display.screenshot(
            self.artifacts / f"{name}.png", None if window is None else window.rect
        )
        if check:
            assert_not_blank(path)
        return path

    def parameter_rows(self, dialog: Window) -> list[ParameterRow]:
        """A filter dialog's parameters, in order: each row of the parameter grid holds the
        label (column 0, a ClickableLabel with the tooltip) and the editors (column 1)."""
        layouts = {w.grid[0] for w in dialog.find("ClickableLabel") if w.grid}
        if len(layouts) != 1:
            raise GuiError(f"{len(layouts)} parameter grids in {dialog.title!r}")
        cells: dict[int, dict[int, list[Widget]]] = {}
        for w in dialog.widgets:
            if w.grid and w.grid[0] in layouts:
                cells.setdefault(w.grid[1], {}).setdefault(w.grid[2], []).append(w)
        rows = []
        for row in sorted(cells):
            labels = [w for w in cells[row].get(0, []) if w.cls == "ClickableLabel"]
            if labels:
                rows.append(ParameterRow(labels[0], cells[row].get(1, [])))
        return rows

    def dialog_buttons(self, dialog: Window) -> dict[str, Widget]:
        return {w.text.replace("&", ""): w for w in dialog.find("QPushButton")}

    def message_box(self, timeout: float = 60.0) -> Window:
        return wait_for("a message box", lambda: self.window(cls="QMessageBox"), timeout=timeout)

    def file_dialog(self, timeout: float = 30.0) -> Window:
        return wait_for("a file dialog", lambda: self.window(cls="QFileDialog"), timeout=timeout)

    def choose_file(self, path: Path) -> None:
        """Types an absolute path into the open file dialog's name field and accepts it."""
        dialog = self.file_dialog()
        name = [w for w in dialog.find("QLineEdit") if w.raw.get("focus")] or dialog.find(
            "QLineEdit"
        )
        self.replace_text(name[0], str(path))
        self.key("Return")
        wait_for("the file dialog to close", lambda: self.window(cls="QFileDialog") is None)

    def export_mesh(self, path: Path) -> Path:
        """File > Export Mesh As...: the file dialog, then the attributes dialog's OK."""
        path.unlink(missing_ok=True)
        self.trigger_menu("File", "Export Mesh As...")
        self.choose_file(path)
        options = wait_for(
            "the save options dialog", lambda: self.window(cls="SaveMeshAttributesDialog")
        )
        self.click(self.dialog_buttons(options)["OK"])
        wait_for(f"{path} to be written", lambda: path.is_file() and path.stat().st_size > 0)
        wait_for("the save options dialog to close", lambda: self.window(cls="QDialog") is None)
        return path


def tree_texts(nodes: Iterable[dict[str, Any]], prefix: tuple[str, ...] = ()) -> Iterator[tuple]:
    """Every (menu, ..., item) path of a probe `menus` tree."""
    for node in nodes:
        path = (*prefix, node["text"].replace("&", ""))
        yield path
        yield from tree_texts(node.get("children", []), path)
