"""The pictures of a conversion, drawn by sdstylize.render: before/after, sweep and batch sheets.

The camera axes come from the skeleton the filter used (`view_axes`), so a "front" picture
shows the character's face whichever way its model was authored. The before/after draws that
skeleton over the input: with an automatic skeleton, it is where the user sees whether the
embedding found the limbs. Bipeds are shown from the front in sweeps, quadrupeds from the side,
the views in which their proportions read best.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pymeshlab
from numpy.typing import NDArray
from PIL import Image

from . import decimate, geometry, render
from .skeleton import Skeleton

BEFORE_AFTER_VIEWS: tuple[render.View, ...] = ("front", "side", "three_quarter")
_CELL = (320, 320)
_SHEET_CELL = (256, 256)
# A picture of a few hundred pixels shows no more with more faces than this; bigger meshes
# are drawn through a clustered copy (software rendering of 2M faces takes 4 s a view).
_DRAWN_FACES = 200_000


def view_axes(skeleton: Skeleton) -> tuple[str, str]:
    """The renderer's (up, front) axis names: the body's axes snapped to +-X/Y/Z.

    The filter measures along the body's axes but does not report them, so the camera takes
    them from the joints as the filter's body_axes does (plugin/core/src/measure.cpp): up from
    the feet to the top of the body, lateral from the right shoulder (and hip) to the left.
    The character faces lateral x up, so a "front" view shows its face whichever way the model
    was authored (the armadillo faces -Z, the procedural characters +Z). The filter reports the
    up axis of an embedded skeleton only, so a given one is oriented the same way. This is the
    layer's only use of joint names; it orients pictures and measures nothing.
    """
    j = skeleton.joints
    if skeleton.template == "quadruped":
        paws = ("l_front_paw", "r_front_paw", "l_hind_paw", "r_hind_paw")
        feet = np.mean([j[name] for name in paws], axis=0)
        top = 0.5 * (j["pelvis"] + j["chest"])
        lateral = j["l_shoulder"] - j["r_shoulder"] + j["l_hip"] - j["r_hip"]
    else:
        feet = 0.5 * (j["l_ankle"] + j["r_ankle"])
        top = j["head_top"]
        lateral = j["l_shoulder"] - j["r_shoulder"]
    up = top - feet
    up_name = _snap(up)
    front = np.cross(lateral, up)
    front["XYZ".index(up_name[1])] = 0.0  # the front is never the up axis
    return up_name, _snap(front)


def _snap(vector: NDArray[np.float64]) -> str:
    k = int(np.argmax(np.abs(vector)))
    return ("+" if vector[k] >= 0 else "-") + "XYZ"[k]


def _drawable(
    mesh: tuple[NDArray[np.float64], NDArray[np.int64]], rgb: NDArray[np.float64] | None
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64] | None]:
    vertices, faces = mesh
    if len(faces) <= _DRAWN_FACES:
        return vertices, faces, rgb
    cell = math.sqrt(len(faces) / _DRAWN_FACES)
    drawn_vertices, drawn_faces = decimate.cluster(vertices, faces.astype(np.int64), cell)
    if rgb is not None:
        rgb = rgb[geometry.nearest_vertices(vertices, drawn_vertices)]
    return drawn_vertices, drawn_faces, rgb


def before_after(
    before: tuple[NDArray[np.float64], NDArray[np.int64]],
    after: tuple[NDArray[np.float64], NDArray[np.int64]],
    skeleton: Skeleton,
    path: str | os.PathLike[str],
    colors: tuple[NDArray[np.float64] | None, NDArray[np.float64] | None] = (None, None),
) -> Path:
    """Input on top with `skeleton` drawn over it, output below, in front, side and
    three-quarter views.

    Each row is fitted to its own mesh: an SD character is much shorter than its input (the
    head keeps its size), and at a shared scale its body would be a few pixels tall. The
    report has the actual sizes. `colors` are optional per-vertex RGB for each mesh.
    """
    up, front = view_axes(skeleton)
    cells, labels = [], []
    rows = zip(
        ("before", "after"), (before, after), colors, (skeleton.drawable(), None), strict=True
    )
    for name, mesh, rgb, bones in rows:
        vertices, faces, drawn_rgb = _drawable(mesh, rgb)
        for view in BEFORE_AFTER_VIEWS:
            cells.append(
                render.render(
                    vertices,
                    faces,
                    view,
                    up=up,
                    front=front,
                    size=_CELL,
                    colors=drawn_rgb,
                    skeleton=bones,
                )
            )
            labels.append(f"{name}: {view.replace('_', ' ')}")
    return render.contact_sheet(cells, labels, path, columns=len(BEFORE_AFTER_VIEWS))


def vertex_colors(mesh: pymeshlab.Mesh, attributes: dict[str, bool]) -> NDArray[np.float64] | None:
    """The mesh's per-vertex RGB in [0, 1] if it really has vertex colours (painted marks
    then show in the pictures), else None for plain clay."""
    if attributes.get("vertex_color") and mesh.has_vertex_color():
        return mesh.vertex_color_matrix()[:, :3]
    return None


def sweep_view(skeleton: Skeleton) -> render.View:
    return "side" if skeleton.template == "quadruped" else "front"


def sweep_sheet(
    meshes: Sequence[tuple[NDArray[np.float64], NDArray[np.int64]]],
    labels: Sequence[str],
    skeleton: Skeleton,
    path: str | os.PathLike[str],
    columns: int,
    reference: tuple[NDArray[np.float64], NDArray[np.int64]] | None = None,
) -> Path:
    """One picture per variant, all fitted to one frame so that their sizes compare (as in
    the paper's Fig. 8 and 9); `reference` (the input), if given, comes first, fitted alone."""
    up, front = view_axes(skeleton)
    view = sweep_view(skeleton)
    drawn = [_drawable(mesh, None)[:2] for mesh in meshes]
    frame = np.vstack([v for v, _ in drawn])
    cells = [
        render.render(v, f, view, up=up, front=front, size=_SHEET_CELL, frame=frame)
        for v, f in drawn
    ]
    names = list(labels)
    if reference is not None:
        v, f, _ = _drawable(reference, None)
        cells.insert(0, render.render(v, f, view, up=up, front=front, size=_SHEET_CELL))
        names.insert(0, "input (own scale)")
    return render.contact_sheet(cells, names, path, columns=columns)


def batch_sheet(
    pictures: Sequence[str | os.PathLike[str]],
    labels: Sequence[str],
    path: str | os.PathLike[str],
    columns: int = 3,
) -> Path:
    """The before/after pictures of a batch, half size, in one sheet."""
    thumbnails = []
    for picture in pictures:
        with Image.open(picture) as image:
            rgb = image.convert("RGB")
            thumbnails.append(np.asarray(rgb.reduce(2)))
    return render.contact_sheet(thumbnails, list(labels), path, columns=columns)
