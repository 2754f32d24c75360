"""Converts the corpus characters from the extracted Debian packages: `python -m
sdstylize.corpus.build SOURCE OUT`, SOURCE holding one folder per package (its files as
dpkg-deb extracts them; a Package.archive as `keep` reduced it to the members the corpus
reads). Writes OUT/NAME.ply or NAME.obj (+ .mtl), the textures as PNG, and OUT/manifest.json.

The files are written as game exporters write them: one vertex per (position, texture
coordinate) the game stores, so UV seams are duplicated vertices; each part (a G3D mesh, an
MD3 surface, a B3D or PMD mesh) is its own set of vertices. Positions are the game's float32
values.
"""

from __future__ import annotations

import io
import sys
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from . import CHARACTERS, PACKAGES, Character, b3d, g3d, manifest, md2, md3, pmd


@dataclass(frozen=True)
class Part:
    name: str
    vertices: NDArray[np.float64]
    uv: NDArray[np.float64] | None
    faces: NDArray[np.int64]
    texture: bytes | None
    """The texture image's file bytes, any format PIL reads."""


def _member(source: Path, character: Character, member: str) -> bytes:
    path, _, inner = member.partition("!")
    file = source / character.package / path
    if not inner:
        return file.read_bytes()
    with zipfile.ZipFile(file) as pk3:
        return pk3.read(inner)


def _g3d_parts(source: Path, character: Character) -> list[Part]:
    model = source / character.package / character.members[0]
    parts = []
    for mesh in g3d.read(model, int(character.frame)):
        texture = model.parent / mesh.texture if mesh.texture else None
        image = texture.read_bytes() if texture is not None and texture.is_file() else None
        parts.append(Part(mesh.name, mesh.vertices, mesh.uv, mesh.faces, image))
    return parts


def _skin(text: str) -> dict[str, str]:
    pairs = (line.split(",", 1) for line in text.splitlines() if "," in line)
    return {surface.strip(): image.strip() for surface, image in pairs if image.strip()}


def _md3_parts(source: Path, character: Character) -> list[Part]:
    lower, upper, head, cfg, *skins = (_member(source, character, m) for m in character.members)
    archive = character.members[0].partition("!")[0]
    textures = {}
    for skin in skins:
        textures |= _skin(skin.decode("latin-1"))
    parts = []
    for file, surface in md3.player(lower, upper, head, cfg.decode("latin-1")):
        image = None
        if surface.name in textures:
            image = _optional(source, character, f"{archive}!{textures[surface.name]}")
        parts.append(
            Part(f"{file}_{surface.name}", surface.vertices, surface.uv, surface.faces, image)
        )
    return parts


def _b3d_parts(source: Path, character: Character) -> list[Part]:
    model, texture = (_member(source, character, m) for m in character.members)
    return [Part(m.name, m.vertices, m.uv, m.faces, texture) for m in b3d.read(model)]


def _optional(source: Path, character: Character, member: str) -> bytes | None:
    try:
        return _member(source, character, member)
    except KeyError:  # an image the package does not hold
        return None


def _md2_parts(source: Path, character: Character) -> list[Part]:
    body, anm, tags, head = (_member(source, character, m) for m in character.members[:4])
    body_image, head_image = (_optional(source, character, m) for m in character.members[4:])
    frame = md2.first_frame(anm.decode("latin-1"), "stand0")
    origin, axes = md2.tag(tags, "tag_head", frame)
    vertices, uv, faces = md2.read(body, frame)
    head_vertices, head_uv, head_faces = md2.read(head, 0)
    return [
        Part("body", vertices, uv, faces, body_image),
        Part("head", origin + head_vertices @ axes, head_uv, head_faces, head_image),
    ]


def _pmd_parts(source: Path, character: Character) -> list[Part]:
    model, texture = (_member(source, character, m) for m in character.members)
    mesh = pmd.read(model, character.members[0])
    return [Part("body", mesh.vertices, mesh.uv, mesh.faces, texture)]


READERS = {
    "g3d": _g3d_parts,
    "md3": _md3_parts,
    "b3d": _b3d_parts,
    "md2": _md2_parts,
    "pmd": _pmd_parts,
}


def _png(image: bytes, path: Path) -> None:
    Image.open(io.BytesIO(image)).convert("RGB").save(path)


def _number(x: float) -> str:
    return f"{x:.9g}"  # float32 round-trips through 9 significant digits


def write_ply(parts: list[Part], path: Path, texture: str | None) -> None:
    """ASCII PLY, per-vertex texture_u/texture_v (0 where a part has none), one texture."""
    vertices = np.vstack([p.vertices for p in parts])
    uv = np.vstack([p.uv if p.uv is not None else np.zeros((len(p.vertices), 2)) for p in parts])
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts])
    faces = np.vstack([p.faces + o for p, o in zip(parts, offsets[:-1], strict=True)])
    header = ["ply", "format ascii 1.0", "comment converted by sdstylize.corpus.build"]
    if texture:
        header.append(f"comment TextureFile {texture}")
    header += [f"element vertex {len(vertices)}"]
    header += [f"property float {a}" for a in ("x", "y", "z", "texture_u", "texture_v")]
    header += [f"element face {len(faces)}", "property list uchar int vertex_indices"]
    lines = header + ["end_header"]
    lines += [" ".join(map(_number, (*v, *t))) for v, t in zip(vertices, uv, strict=True)]
    lines += [f"3 {a} {b} {c}" for a, b, c in faces]
    path.write_text("\n".join(lines) + "\n")


def write_obj(parts: list[Part], path: Path, textures: list[str | None]) -> None:
    """OBJ + .mtl: a `v` and a `vt` line per vertex (as assimp writes them), an object and a
    material per part."""
    mtl = path.with_suffix(".mtl")
    lines = [f"mtllib {mtl.name}"]
    materials = []
    base = 1
    for k, part in enumerate(parts):
        lines += [f"o {part.name or f'part{k}'}", f"usemtl part{k}"]
        lines += ["v " + " ".join(map(_number, v)) for v in part.vertices]
        uv = part.uv if part.uv is not None else np.zeros((len(part.vertices), 2))
        lines += ["vt " + " ".join(map(_number, t)) for t in uv]
        lines += ["f " + " ".join(f"{i + base}/{i + base}" for i in face) for face in part.faces]
        base += len(part.vertices)
        materials += [f"newmtl part{k}", "Kd 0.8 0.8 0.8"]
        if textures[k]:
            materials.append(f"map_Kd {textures[k]}")
    mtl.write_text("\n".join(materials) + "\n")
    path.write_text("\n".join(lines) + "\n")


def convert(source: Path, out: Path, character: Character) -> dict[str, int]:
    parts = READERS[character.source](source, character)
    if character.format == "ply":  # one texture a file: the first part's that has one
        first = next((p.texture for p in parts if p.texture is not None), None)
        parts = [replace(p, texture=first if p.texture == first else None) for p in parts]
    textures: list[str | None] = []
    written: dict[bytes, str] = {}
    for part in parts:
        if part.texture is None:
            textures.append(None)
            continue
        if part.texture not in written:
            name = f"{character.name}_{len(written)}.png"
            _png(part.texture, out / name)
            written[part.texture] = name
        textures.append(written[part.texture])
    path = out / character.file
    if character.format == "ply":
        write_ply(parts, path, next((t for t in textures if t), None))
    else:
        write_obj(parts, path, textures)
    return {
        "vertices": sum(len(p.vertices) for p in parts),
        "faces": sum(len(p.faces) for p in parts),
        "parts": len(parts),
    }


def members(package: str) -> list[str]:
    """What to extract from `package` (dpkg-deb tar patterns): each file a character needs,
    a G3D model's whole folder (its textures sit beside it)."""
    wanted = set()
    for character in CHARACTERS:
        if character.package != package:
            continue
        for member in character.members:
            path = member.partition("!")[0]
            wanted.add(str(Path(path).parent / "*") if character.source == "g3d" else path)
    return sorted(f"./{m}" for m in wanted)


def _archive_members(package: str) -> list[str]:
    """The members of `package`'s archive (Package.archive) the characters read."""
    (archive,) = (p.archive for p in PACKAGES if p.name == package)
    wanted = (m.partition("!") for c in CHARACTERS if c.package == package for m in c.members)
    return sorted({inner for path, _, inner in wanted if path == archive})


def kept(package: str, path: Path) -> bool:
    """Whether `path`, the zip `keep` wrote, holds every member of the archive the corpus reads."""
    try:
        with zipfile.ZipFile(path) as archive:
            return set(_archive_members(package)) <= set(archive.namelist())
    except (OSError, zipfile.BadZipFile):
        return False


def keep(package: str, archive: Path, out: Path) -> None:
    """Copies the members of `package`'s archive the corpus reads into the zip `out`."""
    with zipfile.ZipFile(archive) as big, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as small:
        for member in _archive_members(package):
            small.writestr(member, big.read(member))


def main(argv: list[str]) -> None:
    if argv == ["--packages"]:
        print("\n".join(f"{p.name} {p.version} {p.sha256} {p.archive or '-'}" for p in PACKAGES))
        return
    if len(argv) == 2 and argv[0] == "--members":
        print("\n".join(members(argv[1])))
        return
    if len(argv) == 3 and argv[0] == "--kept":
        sys.exit(0 if kept(argv[1], Path(argv[2])) else 1)
    if len(argv) == 4 and argv[0] == "--keep":
        keep(argv[1], Path(argv[2]), Path(argv[3]))
        return
    if len(argv) != 2:
        sys.exit(
            "usage: python -m sdstylize.corpus.build SOURCE OUT | --packages | --members PACKAGE"
            " | --kept PACKAGE ZIP | --keep PACKAGE ARCHIVE ZIP"
        )
    source, out = map(Path, argv)
    out.mkdir(parents=True, exist_ok=True)
    sizes = {character.name: convert(source, out, character) for character in CHARACTERS}
    (out / "manifest.json").write_text(manifest(sizes) + "\n")


if __name__ == "__main__":
    main(sys.argv[1:])
