"""Tests of the headless renderer: sizes, content, orientation, scale sharing, determinism."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pymeshlab
import pytest
from PIL import Image
from sdstylize import render as render_module
from sdstylize.render import (
    VIEWS,
    axis,
    before_after,
    contact_sheet,
    is_blank,
    render,
    write_png,
)

BUNNY = Path(pymeshlab.__file__).parent / "tests" / "sample_meshes" / "bunny.obj"
WHITE = np.array([255, 255, 255])


def _mesh(create: str, **parameters: object) -> tuple[np.ndarray, np.ndarray]:
    meshes = pymeshlab.MeshSet()
    getattr(meshes, create)(**parameters)
    mesh = meshes.current_mesh()
    return mesh.vertex_matrix(), mesh.face_matrix()


@pytest.fixture(scope="module")
def sphere() -> tuple[np.ndarray, np.ndarray]:
    return _mesh("create_sphere", subdiv=3)


@pytest.fixture(scope="module")
def torus() -> tuple[np.ndarray, np.ndarray]:
    """26,000 vertices and 52,000 faces: the size the renderer must draw well under 1 s."""
    return _mesh("create_torus", hsubdiv=200, vsubdiv=130)


@pytest.fixture(scope="module")
def bunny() -> tuple[np.ndarray, np.ndarray]:
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(BUNNY))
    return meshes.current_mesh().vertex_matrix(), meshes.current_mesh().face_matrix()


@pytest.fixture(scope="module")
def nosed() -> tuple[np.ndarray, np.ndarray]:
    """A unit sphere with a cone nose pointing +Z: a head that faces +Z with +Y up."""
    head, head_faces = _mesh("create_sphere", subdiv=3)
    nose, nose_faces = _mesh("create_cone", r0=0.3, r1=0.0, h=0.8)
    nose = nose[:, [0, 2, 1]] + [0.0, 0.0, 1.4]  # cone axis Y -> Z, in front of the head
    return np.vstack([head, nose]), np.vstack([head_faces, nose_faces[:, ::-1] + len(head)])


def _drawn(image: np.ndarray) -> np.ndarray:
    """Mask of the pixels that are not background."""
    return np.abs(image.astype(int) - WHITE).max(axis=-1) > 12


def _rows(image: np.ndarray) -> np.ndarray:
    return np.flatnonzero(_drawn(image).any(axis=1))


def _nose_side(image: np.ndarray, axis: int) -> int:
    """Which way along a picture axis (0: down, 1: right) the nose of `nosed` sticks out: +1 or -1.

    The head's centre is where the silhouette is thickest; the nose is on the far side of it.
    """
    thickness = _drawn(image).sum(axis=1 - axis)
    drawn = np.flatnonzero(thickness)
    centre = np.argmax(thickness)
    return 1 if drawn.max() - centre > centre - drawn.min() else -1


@pytest.mark.parametrize("name", ["sphere", "torus", "bunny"])
def test_render_has_the_size_asked_and_draws_something(
    name: str, request: pytest.FixtureRequest
) -> None:
    vertices, faces = request.getfixturevalue(name)
    image = render(vertices, faces, "three_quarter", size=(160, 120))
    assert image.shape == (120, 160, 3)
    assert image.dtype == np.uint8
    assert not is_blank(image)
    assert (image[0, 0] == WHITE).all(), "the background is white"
    assert len(np.unique(image[_drawn(image)], axis=0)) > 50, "the surface is shaded, not flat"


@pytest.mark.parametrize("name", ["torus", "bunny"])
def test_views_differ(name: str, request: pytest.FixtureRequest) -> None:
    vertices, faces = request.getfixturevalue(name)
    images = [render(vertices, faces, view, size=(96, 96)) for view in VIEWS]
    for i, first in enumerate(images):
        for second in images[i + 1 :]:
            assert np.abs(first.astype(int) - second).mean() > 2.0


def test_the_same_call_gives_the_same_pixels(bunny: tuple[np.ndarray, np.ndarray]) -> None:
    first = render(*bunny, "three_quarter", size=(128, 128))
    assert np.array_equal(first, render(*bunny, "three_quarter", size=(128, 128)))


@pytest.mark.parametrize("display", [None, ":99"], ids=["no DISPLAY", "DISPLAY without server"])
def test_another_process_gives_the_same_pixels_whatever_the_display(
    display: str | None, bunny: tuple[np.ndarray, np.ndarray], tmp_path: Path
) -> None:
    """Rendering never touches X: a process with DISPLAY unset, or naming no server, gives
    exactly the pixels of this one."""
    output = tmp_path / "bunny.npy"
    script = (
        "import sys, numpy, pymeshlab\n"
        "from sdstylize.render import render\n"
        "meshes = pymeshlab.MeshSet()\n"
        "meshes.load_new_mesh(sys.argv[1])\n"
        "mesh = meshes.current_mesh()\n"
        "image = render(mesh.vertex_matrix(), mesh.face_matrix(), 'side', size=(128, 128))\n"
        "numpy.save(sys.argv[2], image)\n"
    )
    environment = {key: value for key, value in os.environ.items() if key != "DISPLAY"}
    if display is not None:
        environment["DISPLAY"] = display
    package_root = str(Path(render_module.__file__).parents[1])
    environment["PYTHONPATH"] = os.pathsep.join(
        [package_root, *filter(None, [environment.get("PYTHONPATH")])]
    )
    subprocess.run(
        [sys.executable, "-c", script, str(BUNNY), str(output)],
        env=environment,
        check=True,
        timeout=120,
    )
    assert np.array_equal(np.load(output), render(*bunny, "side", size=(128, 128)))


def test_large_mesh_renders_well_under_a_second(torus: tuple[np.ndarray, np.ndarray]) -> None:
    render(*torus, size=(64, 64))  # start-up: VTK and Mesa load their code once
    start = time.perf_counter()
    image = render(*torus, "three_quarter", size=(512, 512))
    assert time.perf_counter() - start < 1.0
    assert not is_blank(image)


def test_views_follow_up_and_front(nosed: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = nosed
    side = render(vertices, faces, "side", size=(128, 128))
    assert _nose_side(side, axis=1) == 1, "in profile the nose points right"
    top = render(vertices, faces, "top", size=(128, 128))
    assert _nose_side(top, axis=0) == 1, "from above the nose points down"
    assert _nose_side(render(vertices, faces, "side", front="-Z", size=(128, 128)), 1) == -1
    # The same head lying with its up along +Z and facing -Y looks the same from every view.
    turned = vertices[:, [0, 2, 1]] * [1.0, -1.0, 1.0]
    for view in VIEWS:
        upright = render(vertices, faces, view, size=(96, 96))
        lying = render(turned, faces, view, up="+Z", front="-Y", size=(96, 96))
        assert np.mean(upright != lying) < 0.01


def test_frame_shares_one_scale(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = sphere
    small = vertices * 0.5
    alone = render(small, faces, size=(128, 128))
    framed = render(small, faces, size=(128, 128), frame=np.vstack([vertices, small]))
    big = render(vertices, faces, size=(128, 128), frame=np.vstack([vertices, small]))
    assert np.ptp(_rows(alone)) == pytest.approx(np.ptp(_rows(big)), abs=2)
    assert np.ptp(_rows(framed)) == pytest.approx(np.ptp(_rows(big)) / 2, abs=2)


def test_colors_tint_the_surface(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = sphere
    red = np.tile([1.0, 0.0, 0.0], (len(vertices), 1))
    image = render(vertices, faces, size=(64, 64), colors=red)
    centre = image[32, 32].astype(int)
    assert centre[0] > centre[1] + 100 and centre[0] > centre[2] + 100
    as_bytes = render(vertices, faces, size=(64, 64), colors=(red * 255).astype(np.uint8))
    assert np.array_equal(image, as_bytes)


def test_skeleton_shows_through_the_mesh(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = sphere
    joints = np.array([[0.0, -0.6, 0.0], [0.0, 0.6, 0.0]])  # a bone inside the sphere
    plain = render(vertices, faces, size=(96, 96))
    overlaid = render(vertices, faces, size=(96, 96), skeleton=(joints, [(0, 1)]))
    bone = overlaid[40, 48].astype(int)
    assert bone[0] > bone[1] + 80, "the bone is drawn over the surface in a warm colour"
    assert np.array_equal(plain[:, :30], overlaid[:, :30]), "nothing else changes"


def test_before_after_writes_one_png_with_both_rows(
    sphere: tuple[np.ndarray, np.ndarray], tmp_path: Path
) -> None:
    vertices, faces = sphere
    path = before_after(
        (vertices, faces), (vertices * 0.5, faces), tmp_path / "pair.png", size=(128, 96)
    )
    assert path == tmp_path / "pair.png"
    assert list(tmp_path.iterdir()) == [path], "no temporary file is left behind"
    sheet = np.asarray(Image.open(path).convert("RGB"))
    height, width, _ = sheet.shape
    assert 2 * 128 <= width <= 2 * 128 + 64 and 2 * 96 <= height <= 2 * 96 + 96
    top, bottom = sheet[: height // 2], sheet[height // 2 :]
    assert _drawn(top).sum() > 3 * _drawn(bottom).sum(), "the half-size output looks smaller"


def test_contact_sheet_takes_arrays_and_paths(
    sphere: tuple[np.ndarray, np.ndarray], tmp_path: Path
) -> None:
    images = [render(*sphere, view, size=(64, 48)) for view in VIEWS]
    on_disk = write_png(images[0], tmp_path / "cells" / "first.png")
    path = contact_sheet([on_disk, *images[1:]], list(VIEWS), tmp_path / "sheet.png", columns=3)
    sheet = Image.open(path)
    assert 3 * 64 <= sheet.width <= 3 * 64 + 96 and 2 * 48 <= sheet.height <= 2 * 48 + 96
    with pytest.raises(ValueError, match="labels"):
        contact_sheet(images, ["one"], tmp_path / "bad.png")


def test_is_blank() -> None:
    image = np.full((32, 32, 3), 250, np.uint8)
    assert is_blank(image)
    image[10:12, 10:12] = 90
    assert not is_blank(image)


@pytest.mark.parametrize(
    ("name", "expected"), [("+Y", [0, 1, 0]), ("-z", [0, 0, -1]), ("X", [1, 0, 0])]
)
def test_axis_names(name: str, expected: list[int]) -> None:
    assert axis(name).tolist() == expected


def test_bad_arguments_are_refused(sphere: tuple[np.ndarray, np.ndarray]) -> None:
    vertices, faces = sphere
    with pytest.raises(ValueError, match="axis"):
        axis("up")
    with pytest.raises(ValueError, match="different axes"):
        render(vertices, faces, up="+Y", front="-Y")
    with pytest.raises(ValueError, match="view"):
        render(vertices, faces, "back")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="index"):
        render(vertices, faces + len(vertices))


def test_missing_osmesa_is_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    render_module._require_osmesa.cache_clear()
    try:
        with pytest.raises(RuntimeError, match="libosmesa6"):
            render(np.eye(3), [[0, 1, 2]])
    finally:
        render_module._require_osmesa.cache_clear()
