"""The layer never hands pymeshlab a save its writers crash on (issue 10, part 2).

pymeshlab 2025.7's PLY writer crashes on a mesh with two textures and only per-vertex texture
coordinates (an assimp PLY: `s t` per vertex, two TextureFile comments), and its OBJ and 3DS
writers on a texture index past the texture list. The cases are 8-vertex cubes written as ASCII
PLY with every combination of the attributes pymeshlab's readers produce, each saved to every
format the layer writes, in a subprocess (a crash fails the test and names the case)."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
from pathlib import Path

import pytest
from sdstylize.meshio import WRITE_SUFFIXES

CUBE = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
FACES = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1)]
FACES += [(2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
PNG = bytes.fromhex(  # a 1x1 white PNG
    "89504e470d0a1a0a0000000d4948445200000001000000010802000000907753de0000000c4944415408d763f8"
    "ffff3f0005fe02fea7d6a4e10000000049454e44ae426082"
)


def cube_ply(
    path: Path,
    *,
    texcoords: str = "vertex",
    textures: int = 2,
    images: bool = False,
    texnumber: int | None = None,
    colors: bool = False,
    quality: bool = False,
) -> Path:
    """An ASCII PLY cube; `texcoords` is "none", "vertex" (s t), "wedge" (texcoord lists) or
    "both"; `textures` TextureFile comments, their images on disk if `images`; `texnumber` a
    per-face texture index; per-vertex and per-face colours and quality."""
    names = [f"{path.stem}-{k}.png" for k in range(textures)]
    if images:
        for name in names:
            (path.parent / name).write_bytes(PNG)
    header = ["ply", "format ascii 1.0", *(f"comment TextureFile {n}" for n in names)]
    header += ["element vertex 8", *(f"property float {c}" for c in "xyz")]
    vertex_uv = texcoords in ("vertex", "both")
    wedge_uv = texcoords in ("wedge", "both")
    header += ["property float s", "property float t"] if vertex_uv else []
    header += [f"property uchar {c}" for c in ("red", "green", "blue")] if colors else []
    header += ["property float quality"] if quality else []
    header += ["element face 12", "property list uchar int vertex_indices"]
    header += ["property list uchar float texcoord"] if wedge_uv else []
    header += ["property int texnumber"] if texnumber is not None else []
    header += [f"property uchar {c}" for c in ("red", "green", "blue")] if colors else []
    header += ["property float quality"] if quality else []
    lines = [*header, "end_header"]
    for i, (x, y, z) in enumerate(CUBE):
        row = [x, y, z] + ([0.5 * x + 0.25 * z, 0.5 * y] if vertex_uv else [])
        row += [200, 30 * i, 10] if colors else []
        row += [i / 7] if quality else []
        lines.append(" ".join(map(str, row)))
    for k, face in enumerate(FACES):
        row = [3, *face]
        row += [6, 0, 0, 1, 0, 1, 1] if wedge_uv else []
        row += [texnumber] if texnumber is not None else []
        row += [10, 20 * k, 200] if colors else []
        row += [k / 11] if quality else []
        lines.append(" ".join(map(str, row)))
    path.write_text("\n".join(lines) + "\n")
    return path


SAVE_ALL = """
import json, sys
from pathlib import Path
import pymeshlab
from sdstylize import meshio
cases = json.loads(Path(sys.argv[1]).read_text())
results = {}
for source, out in cases:
    print("saving", source, "as", out, flush=True)
    meshes = meshio.load_mesh(source)
    attributes = meshio.attributes_of(meshes.current_mesh())
    warnings = []
    written = meshio.save_mesh(meshes, out, attributes, warnings=warnings)
    reread = meshio.load_mesh(out)  # owns the mesh: keep it while reading
    back = reread.current_mesh()
    results[out] = {
        "files": [p.name for p in written],
        "warnings": warnings,
        "faces": back.face_number(),
        "box": [list(back.bounding_box().min()), list(back.bounding_box().max())],
        "vertex_uv": back.has_vertex_tex_coord(),
        "wedge_uv": back.has_wedge_tex_coord(),
        "textures": back.texture_number(),
    }
Path(sys.argv[2]).write_text(json.dumps(results))
print("survived")
"""


def save_all(tmp_path: Path, cases: list[tuple[Path, Path]]) -> dict[str, dict]:
    """Saves each (source, output) with sdstylize.meshio.save_mesh in one subprocess and
    reads each output back; a crash fails naming the case."""
    listing, script = tmp_path / "cases.json", tmp_path / "save_all.py"
    results = tmp_path / "results.json"
    listing.write_text(json.dumps([[str(a), str(b)] for a, b in cases]))
    script.write_text(SAVE_ALL)
    run = subprocess.run(
        [sys.executable, str(script), str(listing), str(results)],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    last = [line for line in run.stdout.splitlines() if line.startswith("saving")][-1:]
    assert run.returncode == 0 and run.stdout.rstrip().endswith("survived"), (
        f"exit status {run.returncode} while {last}\n{run.stderr[-3000:]}"
    )
    return json.loads(results.read_text())


def test_pymeshlab_itself_still_crashes_on_the_cube(tmp_path: Path) -> None:
    """The bug worked around: if pymeshlab stops crashing, the workaround can go."""
    cube = cube_ply(tmp_path / "cube.ply")
    script = f"import pymeshlab; ms = pymeshlab.MeshSet(); ms.load_new_mesh({str(cube)!r}); "
    script += f"ms.save_current_mesh({str(tmp_path / 'o.ply')!r})"
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=120)
    assert run.returncode == -11, run  # SIGSEGV in ExporterPLY


def test_the_cube_of_the_issue_is_written_whole(tmp_path: Path) -> None:
    """Two missing textures, vertex texture coordinates: every format, and the PLY keeps the
    coordinates and both texture names (each face then records texture 0)."""
    cube = cube_ply(tmp_path / "cube.ply")
    out = tmp_path / "out"
    results = save_all(tmp_path, [(cube, out / f"cube{s}") for s in sorted(WRITE_SUFFIXES)])
    for name, result in results.items():
        assert result["faces"] == 12, name
        assert result["box"] == [[0, 0, 0], [1, 1, 1]], name
        assert not result["warnings"], name
    ply = results[str(out / "cube.ply")]
    assert ply["vertex_uv"] and ply["textures"] == 2


COMBINATIONS = [
    {"texcoords": t, "textures": n, "images": i, "colors": c, "quality": q}
    for t, n, i, c, q in itertools.product(
        ("none", "vertex", "wedge", "both"), (0, 1, 2), (False, True), (False, True), (False, True)
    )
    if not (i and n == 0)
]


def test_every_combination_of_attributes_is_written_to_every_format(tmp_path: Path) -> None:
    cases = []
    for k, combination in enumerate(COMBINATIONS):
        source = cube_ply(tmp_path / f"in{k}.ply", **combination)
        cases += [(source, tmp_path / f"out{k}" / f"cube{s}") for s in sorted(WRITE_SUFFIXES)]
    results = save_all(tmp_path, cases)
    assert len(results) == len(COMBINATIONS) * len(WRITE_SUFFIXES)
    for k, combination in enumerate(COMBINATIONS):
        for suffix in WRITE_SUFFIXES:
            result = results[str(tmp_path / f"out{k}" / f"cube{suffix}")]
            assert result["faces"] == 12, (combination, suffix)
            # pymeshlab's CTM reader crashes on quality without colours, and X3D takes vertex
            # or face colours, vertex or wedge texture coordinates: what is not written is said.
            expected = []
            if suffix == ".ctm" and combination["quality"] and not combination["colors"]:
                expected = ["vertex quality not written"]
            if suffix == ".x3d" and combination["colors"]:
                expected.append("face colours not written")
            if suffix == ".x3d" and combination["texcoords"] == "both":
                expected.append("vertex texture coordinates not written")
            warnings = [w.split(": ", 1)[1].split(":")[0] for w in result["warnings"]]
            assert warnings == expected, (combination, suffix)
        if combination["texcoords"] != "none":  # PLY and OBJ keep texture coordinates
            for suffix in (".ply", ".obj"):
                result = results[str(tmp_path / f"out{k}" / f"cube{suffix}")]
                assert result["vertex_uv"] or result["wedge_uv"], (combination, suffix)


@pytest.mark.parametrize("texnumber", [0, 1, 7, -5])
def test_texture_indices_past_the_list_drop_the_wedge_coordinates_with_a_warning(
    tmp_path: Path, texnumber: int
) -> None:
    cube = cube_ply(tmp_path / "cube.ply", texcoords="wedge", texnumber=texnumber)
    cases = [(cube, tmp_path / "out" / f"cube{s}") for s in sorted(WRITE_SUFFIXES)]
    results = save_all(tmp_path, cases)
    valid = -1 <= texnumber < 2
    for suffix in (".obj", ".3ds"):
        result = results[str(tmp_path / "out" / f"cube{suffix}")]
        assert result["faces"] == 12
        if valid:
            assert not result["warnings"] and result["wedge_uv"]
        else:
            (warning,) = result["warnings"]
            assert f"12 faces refer to texture {texnumber}" in warning
            assert "texnumber" in warning
            assert suffix == ".3ds" or not result["wedge_uv"]  # the 3DS reader always has them


def test_the_command_line_converts_a_character_written_that_way(
    characters: Path, tmp_path: Path
) -> None:
    """`sdstylize IN.ply -o OUT.ply` on a character with `s t` per vertex and two TextureFile
    comments whose images are missing (it died with SIGSEGV in the PLY writer)."""
    import pymeshlab

    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(characters / "hero.ply"))
    vertices, faces = meshes.current_mesh().vertex_matrix(), meshes.current_mesh().face_matrix()
    header = ["ply", "format ascii 1.0", "comment TextureFile a.png", "comment TextureFile b.png"]
    header += [f"element vertex {len(vertices)}", *(f"property float {c}" for c in "xyzst")]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    rows = [f"{x} {y} {z} {x % 1} {y % 1}" for x, y, z in vertices]
    rows += [f"3 {a} {b} {c}" for a, b, c in faces]
    source = tmp_path / "hero.ply"
    source.write_text("\n".join([*header, "end_header", *rows]) + "\n")
    run = subprocess.run(
        [sys.executable, "-c", "import sys, sdstylize.cli; sys.exit(sdstylize.cli.main())"]
        + [str(source), "-o", str(tmp_path / "out" / "sd.ply"), "--no-pictures"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert run.returncode == 0, run.stderr
    out = pymeshlab.MeshSet()
    out.load_new_mesh(str(tmp_path / "out" / "sd.ply"))
    mesh = out.current_mesh()
    assert mesh.face_number() == len(faces) and mesh.texture_number() == 2
    assert mesh.has_vertex_tex_coord()
