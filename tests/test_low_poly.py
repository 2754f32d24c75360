"""Resolution independence down to game-asset sizes (issue 9): a character decimated to 150 to
500 vertices comes out as its 8,000-vertex original does.

The decimation keeps a subset of the original's vertices (quadric edge collapse without optimal
placement), so the two outputs are compared at the very same input points: each decimated
vertex against the original's vertex at its position, as a fraction of the original output's
height. Both runs take the procedural character's exact skeleton, so the comparison is of the
stylization alone (weights, target skeleton, terms, solve, fold repair).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pymeshlab
import pytest
import sdstylize
from scipy.spatial import cKDTree
from sdstylize.procedural import humanoid, quadruped

TOLERANCE = 0.02  # of the output height
SIZES = (150, 300, 500)  # target vertex counts


@pytest.fixture(scope="module", params=["biped", "quadruped"])
def original(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """The 8,000-vertex character, its skeleton file and its output at the defaults."""
    folder = tmp_path_factory.mktemp("low_poly")
    make = humanoid if request.param == "biped" else quadruped
    make(target_vertices=8000).save(folder, request.param)
    mesh, skeleton = folder / f"{request.param}.ply", folder / f"{request.param}.skeleton.json"
    vertices, after, report = stylize(mesh, skeleton)
    return mesh, skeleton, vertices, after, report


def stylize(mesh: Path, skeleton: Path, faces: int | None = None):
    """Input vertices, output vertices and report, decimated to `faces` faces first if given."""
    sdstylize.load()
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(mesh))
    if faces:
        meshes.meshing_decimation_quadric_edge_collapse(
            targetfacenum=faces, optimalplacement=False, preservenormal=True, qualitythr=0.5
        )
    before = meshes.current_mesh().vertex_matrix().copy()
    report = meshes.apply_filter(sdstylize.FILTER, skeleton_file=str(skeleton))
    return before, meshes.current_mesh().vertex_matrix().copy(), report


@pytest.mark.parametrize("size", SIZES)
def test_a_decimated_character_comes_out_as_its_original(original, size: int) -> None:
    mesh, skeleton, vertices, after, full = original
    before, low, report = stylize(mesh, skeleton, faces=2 * size)
    assert 0.8 * size <= len(before) <= 1.2 * size
    distance, same = cKDTree(vertices).query(before)
    assert distance.max() == 0.0, "the decimated vertices are the original's"
    height = np.ptp(after[:, 1])
    error = np.linalg.norm(low - after[same], axis=1) / height
    assert error.max() <= TOLERANCE, f"{error.max():.4f} of the height at {len(before)} vertices"
    assert report["inverted_faces"] == 0
    assert np.ptp(low[:, 1]) == pytest.approx(np.ptp(after[same][:, 1]), rel=TOLERANCE)
    # The measured proportions stay meaningful on the coarse mesh: measured on the subdivision
    # its weights come from, they are the extents of its bones' regions, within 10%.
    keys = ("measured_head_proportion", "input_measured_head_proportion")
    for key in (*keys, "input_measured_body_width_proportion"):
        assert report[key] == pytest.approx(full[key], rel=0.1), (key, report[key], full[key])
