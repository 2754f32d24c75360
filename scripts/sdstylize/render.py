"""Headless renderer for SD Stylize's before/after pictures, contact sheets and test artifacts.

Meshes are drawn by VTK's OpenGL pipeline into Mesa's off-screen context (OSMesa, Debian's
libosmesa6), so no display and no GPU are needed. OSMesa is chosen explicitly rather than left to
VTK, which would try X first and, with a display, draw on whatever GPU it has: Mesa's llvmpipe
software rasterizer gives bit-identical images for the same input on every run of a machine, with
or without DISPLAY. Each call builds and tears down its own window, so calls share no state; a
512x512 view of a 52k-face mesh takes about 0.2 s after VTK's one-off start-up.

The camera is orthographic and fitted to the projection of a set of points (by default the mesh's
vertices): pictures of one view fitted to the same points are at the same scale, which is what
makes a before/after pair comparable.
"""

from __future__ import annotations

import ctypes.util
import functools
import os
import re
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image, ImageDraw, ImageFont
from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray, vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkPoints
from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
from vtkmodules.vtkFiltersCore import vtkPolyDataNormals
from vtkmodules.vtkRenderingCore import (
    vtkActor,
    vtkCamera,
    vtkLightKit,
    vtkPolyDataMapper,
    vtkRenderer,
    vtkWindowToImageFilter,
)
from vtkmodules.vtkRenderingOpenGL2 import vtkOSOpenGLRenderWindow

View = Literal["front", "side", "three_quarter", "top"]
VIEWS: tuple[View, ...] = ("front", "side", "three_quarter", "top")
Mesh = tuple[ArrayLike, ArrayLike]
"""Vertices (V, 3) and triangle indices (F, 3)."""
Skeleton = tuple[ArrayLike, ArrayLike]
"""Joint positions (J, 3) and bones as joint-index pairs (B, 2)."""

_CLAY = (0.82, 0.80, 0.76)
_BONE = (0.93, 0.27, 0.05)
_JOINT = (0.60, 0.10, 0.02)
_BACKGROUND = (1.0, 1.0, 1.0)
_SUPERSAMPLE = 2  # rendered at 2x and box-filtered down: anti-aliasing that stays bit-exact
_MARGIN = 1.06  # empty border around the framed points, as a factor on their half-extent
_BONE_WIDTH = 3.0  # output pixels
_JOINT_SIZE = 8.0  # output pixels
_FEATURE_ANGLE = 60.0  # degrees: creases sharper than this stay faceted, noise below is smoothed
_THREE_QUARTER = (np.radians(45.0), np.radians(20.0))  # azimuth, elevation
_AXIS = re.compile(r"([+-]?)([XYZ])")


def axis(name: str) -> NDArray[np.float64]:
    """The unit vector of an axis named like "+Y", "-z" or "X" (a bare axis is positive)."""
    match = _AXIS.fullmatch(name.strip().upper())
    if match is None:
        raise ValueError(f"axis must look like '+Y' or '-Z', got {name!r}")
    vector = np.zeros(3)
    vector["XYZ".index(match[2])] = -1.0 if match[1] == "-" else 1.0
    return vector


@functools.cache
def _require_osmesa() -> None:
    """Fail with a clear message where VTK, lacking libOSMesa, would crash on the first render."""
    library = ctypes.util.find_library("OSMesa")
    try:
        if library is None:
            raise OSError("libOSMesa is not on the library path")
        ctypes.CDLL(library)
    except OSError as error:
        raise RuntimeError(
            "rendering needs Mesa's off-screen library: install libosmesa6"
        ) from error


def render(
    vertices: ArrayLike,
    faces: ArrayLike,
    view: View = "front",
    *,
    up: str = "+Y",
    front: str = "+Z",
    size: tuple[int, int] = (512, 512),
    colors: ArrayLike | None = None,
    frame: ArrayLike | None = None,
    skeleton: Skeleton | None = None,
) -> NDArray[np.uint8]:
    """Draw a triangle mesh as light clay on white and return the picture as (H, W, 3) uint8.

    `up` and `front` name the mesh's up axis and the direction the character faces; `view` then
    places the camera: "front" looks at the face, "side" at the character's right flank (the face
    points to the picture's right), "three_quarter" halfway between them and 20 degrees above,
    "top" from above with the character's back at the top of the picture.
    `size` is (width, height). `colors` are optional per-vertex RGB, integers in [0, 255] or
    floats in [0, 1].
    `frame` is the (N, 3) points the picture is fitted to (default: the mesh's vertices and the
    skeleton's joints); pass the vertices of several meshes to draw them all at one scale.
    `skeleton` is drawn over the mesh without depth test, so bones inside the body stay visible.
    """
    _require_osmesa()
    points = _points(vertices)
    triangles = np.asarray(faces, dtype=np.int64)
    if triangles.ndim != 2 or triangles.shape[1] != 3:
        raise ValueError(f"faces must be (F, 3), got {triangles.shape}")
    if triangles.size and (triangles.min() < 0 or triangles.max() >= len(points)):
        raise ValueError("faces index vertices that do not exist")
    width, height = size
    scale = _SUPERSAMPLE

    scene = vtkRenderer()
    scene.SetBackground(*_BACKGROUND)
    scene.AddActor(_mesh_actor(points, triangles, colors))
    vtkLightKit().AddLightsToRenderer(scene)
    joints = np.empty((0, 3)) if skeleton is None else _points(skeleton[0])
    drawn = np.vstack([points, joints])
    fitted = drawn if frame is None else _points(frame)
    camera = scene.GetActiveCamera()
    _aim(camera, fitted, np.vstack([drawn, fitted]), view, axis(up), axis(front), width / height)

    window = vtkOSOpenGLRenderWindow()
    window.SetMultiSamples(0)  # supersampling already anti-aliases; MSAA would double the cost
    window.SetSize(width * scale, height * scale)
    window.AddRenderer(scene)
    if skeleton is not None:
        overlay = vtkRenderer()
        overlay.SetLayer(1)
        overlay.SetActiveCamera(camera)
        for actor in _skeleton_actors(joints, skeleton[1], scale):
            overlay.AddActor(actor)
        window.SetNumberOfLayers(2)
        window.AddRenderer(overlay)
    try:
        window.Render()
        grab = vtkWindowToImageFilter()
        grab.SetInput(window)
        grab.ReadFrontBufferOff()
        grab.ShouldRerenderOff()
        grab.Update()
        pixels = vtk_to_numpy(grab.GetOutput().GetPointData().GetScalars())
    finally:
        window.Finalize()
    image = pixels.reshape(height * scale, width * scale, -1)[::-1, :, :3]
    return np.asarray(Image.fromarray(np.ascontiguousarray(image)).reduce(scale))


def is_blank(image: ArrayLike, tolerance: int = 8) -> bool:
    """Whether every pixel is within `tolerance` of the image's median colour (nothing drawn)."""
    pixels = np.asarray(image, dtype=np.int16)
    return bool(np.abs(pixels - np.median(pixels, axis=(0, 1))).max() <= tolerance)


def write_png(image: ArrayLike | Image.Image, path: str | os.PathLike[str]) -> Path:
    """Write a PNG atomically (temporary file, then rename), so readers never see half a file."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    picture = image if isinstance(image, Image.Image) else Image.fromarray(np.asarray(image))
    handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.")
    try:
        with os.fdopen(handle, "wb") as stream:
            picture.save(stream, format="PNG")
        Path(temporary).chmod(0o644)
        Path(temporary).replace(target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return target


def contact_sheet(
    images: Sequence[ArrayLike | str | os.PathLike[str]],
    labels: Sequence[str],
    path: str | os.PathLike[str],
    *,
    columns: int = 4,
) -> Path:
    """Write a grid of pictures (arrays or PNG paths), each under its label, as one PNG.

    Cells are as large as the largest picture, which is centred in its cell.
    """
    if len(images) != len(labels):
        raise ValueError(f"{len(images)} images but {len(labels)} labels")
    if not images:
        raise ValueError("no images")
    pictures = [
        Image.open(item).convert("RGB")
        if isinstance(item, (str, os.PathLike))
        else Image.fromarray(np.asarray(item)).convert("RGB")
        for item in images
    ]
    font = ImageFont.load_default(size=14)
    pad, label_height = 6, 20
    cell_width = max(p.width for p in pictures) + 2 * pad
    cell_height = max(p.height for p in pictures) + label_height + pad
    columns = min(columns, len(pictures))
    rows = -(-len(pictures) // columns)
    sheet = Image.new("RGB", (columns * cell_width, rows * cell_height), "white")
    draw = ImageDraw.Draw(sheet)
    for index, (picture, label) in enumerate(zip(pictures, labels, strict=True)):
        left = (index % columns) * cell_width
        top = (index // columns) * cell_height
        draw.text((left + pad, top + 3), label, fill=(40, 40, 40), font=font)
        sheet.paste(
            picture,
            (
                left + (cell_width - picture.width) // 2,
                top + label_height + (cell_height - label_height - pad - picture.height) // 2,
            ),
        )
    return write_png(sheet, path)


def before_after(
    before: Mesh,
    after: Mesh,
    path: str | os.PathLike[str],
    *,
    views: Sequence[View] = ("front", "side"),
    up: str = "+Y",
    front: str = "+Z",
    size: tuple[int, int] = (384, 384),
    names: tuple[str, str] = ("before", "after"),
) -> Path:
    """Write one PNG: the input mesh on the top row, the output below, one column per view.

    Both are fitted to the vertices of both meshes, so sizes compare directly.
    """
    frame = np.vstack([_points(before[0]), _points(after[0])])
    pictures, labels = [], []
    for name, (vertices, faces) in zip(names, (before, after), strict=True):
        for view in views:
            pictures.append(
                render(vertices, faces, view, up=up, front=front, size=size, frame=frame)
            )
            labels.append(f"{name}: {view.replace('_', ' ')}")
    return contact_sheet(pictures, labels, path, columns=len(views))


def _points(values: ArrayLike) -> NDArray[np.float64]:
    points = np.asarray(values, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ValueError(f"points must be a non-empty (N, 3) array, got {points.shape}")
    return points


def _polydata(points: NDArray[np.float64]) -> vtkPolyData:
    vtk_points = vtkPoints()
    vtk_points.SetData(numpy_to_vtk(points, deep=True))
    data = vtkPolyData()
    data.SetPoints(vtk_points)
    return data


def _cells(indices: NDArray[np.int64]) -> vtkCellArray:
    """Cells of `indices.shape[1]` points each, copied into VTK's offsets + connectivity form."""
    offsets = np.arange(0, indices.size + 1, indices.shape[1], dtype=np.int64)
    cells = vtkCellArray()
    cells.SetData(
        numpy_to_vtkIdTypeArray(offsets, deep=True),
        numpy_to_vtkIdTypeArray(np.ascontiguousarray(indices).ravel(), deep=True),
    )
    return cells


def _mesh_actor(
    points: NDArray[np.float64], triangles: NDArray[np.int64], colors: ArrayLike | None
) -> vtkActor:
    data = _polydata(points)
    data.SetPolys(_cells(triangles))
    mapper = vtkPolyDataMapper()
    if colors is None:
        mapper.ScalarVisibilityOff()
    else:
        rgb = np.asarray(colors)
        if rgb.shape != points.shape:
            raise ValueError(f"colors must be (V, 3) like the vertices, got {rgb.shape}")
        if np.issubdtype(rgb.dtype, np.floating):
            rgb = np.rint(np.clip(rgb, 0.0, 1.0) * 255.0)
        rgb = np.clip(rgb, 0, 255).astype(np.uint8)
        data.GetPointData().SetScalars(numpy_to_vtk(rgb, deep=True))
        mapper.SetColorModeToDirectScalars()
    normals = vtkPolyDataNormals()
    normals.SetInputData(data)
    normals.SetFeatureAngle(_FEATURE_ANGLE)
    normals.ConsistencyOff()  # keep the caller's triangles; two-sided lighting covers flips
    mapper.SetInputConnection(normals.GetOutputPort())
    actor = vtkActor()
    actor.SetMapper(mapper)
    material = actor.GetProperty()
    material.SetColor(*_CLAY)
    material.SetAmbient(0.12)
    material.SetDiffuse(0.88)
    material.SetSpecular(0.08)
    material.SetSpecularPower(16.0)
    return actor


def _skeleton_actors(joints: NDArray[np.float64], bones: ArrayLike, scale: int) -> list[vtkActor]:
    pairs = np.asarray(bones, dtype=np.int64).reshape(-1, 2)
    if pairs.size and (pairs.min() < 0 or pairs.max() >= len(joints)):
        raise ValueError("bones index joints that do not exist")
    bones_data, joints_data = _polydata(joints), _polydata(joints)
    bones_data.SetLines(_cells(pairs))
    joints_data.SetVerts(_cells(np.arange(len(joints)).reshape(-1, 1)))
    actors = []
    for data, color in ((bones_data, _BONE), (joints_data, _JOINT)):
        mapper = vtkPolyDataMapper()
        mapper.SetInputData(data)
        actor = vtkActor()
        actor.SetMapper(mapper)
        style = actor.GetProperty()
        style.SetColor(*color)
        style.SetLineWidth(_BONE_WIDTH * scale)
        style.SetPointSize(_JOINT_SIZE * scale)
        style.RenderPointsAsSpheresOn()
        actors.append(actor)
    return actors


def _aim(
    camera: vtkCamera,
    fitted: NDArray[np.float64],
    drawn: NDArray[np.float64],
    view: View,
    up: NDArray[np.float64],
    front: NDArray[np.float64],
    aspect: float,
) -> None:
    """Point an orthographic camera along `view`, fitting `fitted` and clipping around `drawn`."""
    if view not in VIEWS:
        raise ValueError(f"view must be one of {VIEWS}, got {view!r}")
    if not np.cross(up, front).any():
        raise ValueError("up and front must be different axes")
    right = np.cross(front, up)  # the character's right hand
    azimuth, elevation = _THREE_QUARTER
    eye, view_up = {
        "front": (front, up),
        "side": (right, up),
        "three_quarter": (
            np.cos(elevation) * (np.cos(azimuth) * front + np.sin(azimuth) * right)
            + np.sin(elevation) * up,
            up,
        ),
        "top": (up, -front),
    }[view]
    screen_right = np.cross(view_up, eye)
    screen_right /= np.linalg.norm(screen_right)
    screen_up = np.cross(eye, screen_right)
    basis = np.stack([screen_right, screen_up, eye])
    low, high = (fitted @ basis.T).min(axis=0), (fitted @ basis.T).max(axis=0)
    centre = (low + high) / 2 @ basis
    half_width, half_height, _ = (high - low) / 2
    half_view = _MARGIN * max(half_height, half_width / aspect)
    if half_view <= 0.0:
        raise ValueError("the frame has no extent in this view")
    depth = (drawn - centre) @ eye  # towards the camera
    pad = 0.01 * (np.ptp(depth) + half_view)
    distance = depth.max() + np.ptp(depth) + half_view
    camera.ParallelProjectionOn()
    camera.SetFocalPoint(*centre)
    camera.SetPosition(*(centre + distance * eye))
    camera.SetViewUp(*screen_up)
    camera.SetParallelScale(half_view)
    camera.SetClippingRange(distance - depth.max() - pad, distance - depth.min() + pad)
