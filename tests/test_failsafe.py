"""A refusal by the filter leaves pymeshlab safe for any later call (PyMeshLab issue #399).

Each case is a script run as users write them, in its own process, so that a crash fails the
test instead of killing pytest. pymeshlab 2025.7 leaves its process-wide logger pointing into
the MeshSet a filter raised on; `sdstylize.failsafe` (installed by ``import sdstylize``) resets
it. The free-fill AddressSanitizer runs make a write into a freed MeshSet fail every time
(freed memory is filled, so the dangling log's list pointer is garbage) instead of now and then.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from sdfilter import REPO
from sdstylize.procedural import humanoid

# Formats the corpus and the layer read and write (those pymeshlab writes and reads back).
FORMATS = ("ply", "obj", "off", "stl", "wrl", "x3d", "3ds", "ctm")

PRELUDE = """
import gc, sys
from pathlib import Path
import pymeshlab
import sdstylize
sdstylize.load()
FILTER = sdstylize.FILTER
FOLDER = Path(sys.argv[1])
HERO = sys.argv[2]
REFUSED = [str(FOLDER / "torus.ply"), str(FOLDER / "cube.obj")]
LOADS = sorted(str(p) for p in FOLDER.glob("load.*"))

def refuse(ms):
    try:
        ms.apply_filter(FILTER)
    except pymeshlab.PyMeshLabException as error:
        assert "no plausible" in str(error), error
    else:
        raise AssertionError("the filter accepted a mesh it refuses")
"""


def asan_runtime() -> str | None:
    """The AddressSanitizer runtime (with the C++ runtime it must precede), or None."""
    found = []
    for library in ("libasan.so", "libstdc++.so"):
        run = subprocess.run(
            ["gcc", f"-print-file-name={library}"], capture_output=True, text=True, check=False
        )
        path = run.stdout.strip()
        if run.returncode != 0 or not Path(path).is_file():
            return None
        found.append(path)
    return " ".join(found)


# Freed memory is filled with 0xbe, so a write through a dangling pointer into it faults.
ASAN_OPTIONS = "detect_leaks=0:max_free_fill_size=1048576:free_fill_byte=190"


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Meshes the filter refuses (a torus, a cube) and a cube in every format."""
    import pymeshlab

    folder = tmp_path_factory.mktemp("failsafe")
    ms = pymeshlab.MeshSet()
    ms.create_torus()
    ms.save_current_mesh(str(folder / "torus.ply"))
    ms.create_cube()
    ms.save_current_mesh(str(folder / "cube.obj"))
    for suffix in FORMATS:
        ms.save_current_mesh(str(folder / f"load.{suffix}"))
    humanoid(target_vertices=3000).save(folder, "hero")  # small: a conversion takes ~0.2 s
    return folder


def run(
    folder: Path, body: str, asan: bool = False, timeout: float = 300
) -> subprocess.CompletedProcess[str]:
    script = folder / "case.py"
    script.write_text(PRELUDE + textwrap.dedent(body) + '\nprint("survived")\n')
    env = dict(os.environ)
    if asan:
        runtime = asan_runtime()
        if runtime is None:
            pytest.skip("no AddressSanitizer runtime (gcc -print-file-name=libasan.so)")
        env |= {"LD_PRELOAD": runtime, "ASAN_OPTIONS": ASAN_OPTIONS}
    return subprocess.run(
        [sys.executable, str(script), str(folder), str(folder / "hero.ply")],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=folder,
        check=False,
    )


def assert_survived(result: subprocess.CompletedProcess[str]) -> None:
    assert result.returncode == 0 and result.stdout.rstrip().endswith("survived"), (
        f"exit status {result.returncode}\n{result.stdout[-2000:]}\n{result.stderr[-4000:]}"
    )


# The loop of issue 10, as a user writes it: rebinding `ms` destroys the previous set. The
# filter refuses the torus and the cubes (no plausible skeleton) and converts the character.
USER_LOOP = """
paths = [REFUSED[0], LOADS[0], HERO, REFUSED[1], LOADS[1], HERO, REFUSED[0]]
outcomes = []
for path in paths:
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(path)
    try:
        ms.apply_filter(FILTER)
        outcomes.append("accepted")
    except pymeshlab.PyMeshLabException:
        outcomes.append("refused")
assert outcomes.count("accepted") == 2, outcomes
# Then cheap refusals (a parameter out of range) between loads of every format.
for _ in range(ROUNDS):
    for path in LOADS:
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(path)
        try:
            ms.apply_filter(FILTER, head_proportion=9.0)
        except pymeshlab.PyMeshLabException:
            pass
"""


def test_the_users_loop_survives(folder: Path) -> None:
    assert_survived(run(folder, "ROUNDS = 50\n" + USER_LOOP))


def test_the_users_loop_survives_under_address_sanitizer(folder: Path) -> None:
    result = run(folder, "ROUNDS = 5\n" + USER_LOOP, asan=True)
    assert "AddressSanitizer" not in result.stderr, result.stderr[-4000:]
    assert_survived(result)


def test_without_the_failsafe_pymeshlab_writes_into_the_freed_set(folder: Path) -> None:
    """The bug the failsafe works around, still in pymeshlab: if this starts passing
    (pymeshlab fixed it), the failsafe can go."""
    undo = (
        "for name in ('apply_filter', 'apply_filter_script'):\n"
        "    method = getattr(pymeshlab.MeshSet, name)\n"
        "    setattr(pymeshlab.MeshSet, name, method.__wrapped__)\n"
    )
    body = undo + "ms = pymeshlab.MeshSet()\nms.load_new_mesh(REFUSED[0])\nrefuse(ms)\n"
    body += "del ms\ngc.collect()\npymeshlab.MeshSet().load_new_mesh(LOADS[0])\n"
    result = run(folder, body, asan=True)
    assert result.returncode != 0
    assert "GLLogStream" in result.stderr, result.stderr[-4000:]


@pytest.mark.parametrize(
    "body",
    [
        # The refused set destroyed at once, then loads and saves of every format.
        """
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(REFUSED[0])
        refuse(ms)
        del ms
        gc.collect()
        other = pymeshlab.MeshSet()
        for path in LOADS:
            other.load_new_mesh(path)
            other.save_current_mesh(str(FOLDER / ("copy-" + Path(path).name)))
        """,
        # Two refused sets destroyed in either order, a filter in between.
        """
        a, b = pymeshlab.MeshSet(), pymeshlab.MeshSet()
        a.load_new_mesh(REFUSED[0])
        b.load_new_mesh(REFUSED[1])
        refuse(a)
        refuse(b)
        del a
        c = pymeshlab.MeshSet()
        c.load_new_mesh(HERO)
        c.apply_filter(FILTER)
        del b
        gc.collect()
        c.load_new_mesh(LOADS[1])
        del c
        pymeshlab.MeshSet().load_new_mesh(LOADS[0])
        """,
        # The refused set kept and used again: another refusal, a load, a success.
        """
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(REFUSED[1])
        refuse(ms)
        refuse(ms)
        ms.load_new_mesh(HERO)
        ms.apply_filter(FILTER)
        other = pymeshlab.MeshSet()
        other.load_new_mesh(LOADS[0])
        del ms, other
        pymeshlab.MeshSet().load_new_mesh(LOADS[2])
        """,
        # A saved filter script holding the filter, refused; the generated filter methods.
        f"""
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(REFUSED[0])
        ms.load_filter_script({str(REPO / "filters.mlx")!r})
        try:
            ms.apply_filter_script()
        except pymeshlab.PyMeshLabException as error:
            assert "no plausible" in str(error), error
        else:
            raise AssertionError("the script's filter accepted a torus")
        del ms
        gc.collect()
        ms = pymeshlab.MeshSet()
        ms.load_new_mesh(LOADS[0])
        try:  # another plugin's filter refusing, through its generated method
            ms.compute_selection_by_condition_per_vertex(condselect="(((")
        except pymeshlab.PyMeshLabException:
            pass
        else:
            raise AssertionError("a broken expression was accepted")
        del ms
        pymeshlab.MeshSet().load_new_mesh(LOADS[1])
        """,
        # Refusals of every kind (parameter, skeleton file, mesh), sets dropped at once.
        """
        for kwargs in [{"head_proportion": 9.0}, {"skeleton_file": "/nonexistent.json"},
                       {"use_quality_as_importance": True}, {}]:
            ms = pymeshlab.MeshSet()
            ms.load_new_mesh(REFUSED[0])
            try:
                ms.apply_filter(FILTER, **kwargs)
            except pymeshlab.PyMeshLabException:
                pass
            ms = None
            pymeshlab.MeshSet().load_new_mesh(LOADS[0])
        """,
    ],
    ids=["destroyed-then-loads", "two-sets-any-order", "kept-and-reused", "scripts", "kinds"],
)
def test_any_order_of_refusals_sets_and_loads_survives(folder: Path, body: str) -> None:
    result = run(folder, body, asan=True)
    assert "AddressSanitizer" not in result.stderr, result.stderr[-4000:]
    assert_survived(result)


def test_a_refusal_costs_under_a_millisecond_more(folder: Path) -> None:
    """The reset is one tiny filter on a scratch set."""
    body = """
    import time
    from sdstylize import failsafe
    start = time.perf_counter()
    for _ in range(200):
        failsafe.reset_logger()
    per_reset = (time.perf_counter() - start) / 200
    assert per_reset < 1e-3, per_reset
    """
    assert_survived(run(folder, body))
