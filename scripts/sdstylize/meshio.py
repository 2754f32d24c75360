"""Reading meshes with pymeshlab and writing them atomically.

pymeshlab picks the format from the file name, and some formats write several files: an OBJ
writes ``NAME.obj.mtl`` beside it and every format with a texture copies the texture images.
It may also raise after the mesh file is complete (a texture that cannot be written). So a
mesh is written into a private temporary folder next to its destination, and only when every
file is there are they renamed into place, the mesh file last: a reader (or a --resume) that
sees the mesh file sees a finished one. An interrupted write leaves at most a hidden
``.sdstylize-tmp-PID-*`` folder, which `remove_stale_temporaries` deletes once its process is
gone.

Every pymeshlab call that can raise runs inside `refusals_as`, which turns pymeshlab's
exception into the layer's own error with pymeshlab's (or the filter's) message. A MeshSet a
filter raised on needs no other care: `sdstylize.failsafe` keeps pymeshlab safe after it
(PyMeshLab issue #399).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pymeshlab

# The mesh formats pymeshlab 2025.07 reads (its IO plugins; point-cloud-only formats left out:
# the filter needs faces). Batch mode converts the files with these suffixes.
READ_SUFFIXES = frozenset(
    {".ply", ".obj", ".off", ".stl", ".wrl", ".x3d", ".x3dv", ".3ds", ".dae", ".ctm", ".3mf"}
    | {".gltf", ".glb", ".vmi", ".gts", ".tri", ".ptx"}
    | {".vrm"}  # rigged only: the rig path (sdstylize.rig) reads it
)
# The ones it writes (".vmi", glTF and the others are read-only).
WRITE_SUFFIXES = frozenset({".ply", ".obj", ".off", ".stl", ".wrl", ".x3d", ".3ds", ".ctm"})
_TEMP_PREFIX = ".sdstylize-tmp-"

# pymeshlab's save switch for each optional attribute, and the switches each format takes.
# Copying a mesh into a MeshSet (which every run does) enables all optional attributes, so
# without explicit switches a plain input would come out with white colours and zero quality.
_SAVE_SWITCH = {
    "vertex_color": "save_vertex_color",
    "vertex_quality": "save_vertex_quality",
    "vertex_tex_coord": "save_vertex_coord",
    "face_color": "save_face_color",
    "face_quality": "save_face_quality",
    "wedge_tex_coord": "save_wedge_texcoord",
}
_FORMAT_SWITCHES = {
    ".ply": set(_SAVE_SWITCH.values()),
    ".obj": {"save_vertex_color", "save_vertex_coord", "save_face_color", "save_wedge_texcoord"},
    ".off": {"save_vertex_color", "save_vertex_coord", "save_face_color"},
    ".stl": {"save_face_color"},
    ".wrl": {"save_vertex_color", "save_wedge_texcoord"},
    ".x3d": {"save_vertex_color", "save_vertex_coord", "save_face_color", "save_wedge_texcoord"},
    ".3ds": {"save_face_color", "save_wedge_texcoord"},
    ".ctm": {"save_vertex_quality", "save_vertex_color"},
}


class MeshIOError(RuntimeError):
    """A mesh could not be read or written; the message names the file and the reason."""


PYMESHLAB_ERRORS: tuple[type[BaseException], ...] = (
    pymeshlab.PyMeshLabException,
    pymeshlab.InvalidEnumException,  # an enum value the filter does not have (not a subclass)
    IndexError,  # "map::at": a texture pymeshlab has the name but no image of
)
"""The exceptions by which pymeshlab (and a filter through it) refuses a call."""


@contextmanager
def refusals_as(error: Callable[[BaseException], Exception]) -> Iterator[None]:
    """Raise pymeshlab's refusals (see `PYMESHLAB_ERRORS`) in the block as ``error(refusal)``
    (`one_line` gives its message); any other exception goes on unchanged."""
    try:
        yield
    except PYMESHLAB_ERRORS as raised:
        raise error(raised) from None


def load_mesh(path: str | os.PathLike[str]) -> pymeshlab.MeshSet:
    """A MeshSet holding the mesh of `path` as its current mesh (vertices, faces, colours,
    texture coordinates and textures, as pymeshlab reads them)."""
    path = Path(path)
    if path.suffix.lower() not in READ_SUFFIXES:
        raise MeshIOError(
            f"{path}: pymeshlab reads no mesh format with suffix {path.suffix!r}; use one of "
            f"{', '.join(sorted(READ_SUFFIXES))}"
        )
    meshes = pymeshlab.MeshSet()
    with refusals_as(lambda e: MeshIOError(f"cannot read {path}: {one_line(e)}")):
        meshes.load_new_mesh(str(path))
    return meshes


def check_writable_suffix(path: str | os.PathLike[str]) -> None:
    """Fail before any work when pymeshlab cannot write the format `path` asks for."""
    suffix = Path(path).suffix.lower()
    if suffix not in WRITE_SUFFIXES:
        raise MeshIOError(
            f"{path}: pymeshlab writes no mesh format with suffix {suffix!r}; use one of "
            f"{', '.join(sorted(WRITE_SUFFIXES))}"
        )


def attributes_of(mesh: pymeshlab.Mesh) -> dict[str, bool]:
    """Which optional attributes a freshly read (or built) mesh has: the ones to write back."""
    return {
        "vertex_color": mesh.has_vertex_color(),
        "vertex_quality": mesh.has_vertex_scalar(),
        "vertex_tex_coord": mesh.has_vertex_tex_coord(),
        "face_color": mesh.has_face_color(),
        "face_quality": mesh.has_face_scalar(),
        "wedge_tex_coord": mesh.has_wedge_tex_coord(),
    }


def save_mesh(
    meshes: pymeshlab.MeshSet,
    path: str | os.PathLike[str],
    attributes: dict[str, bool] | None = None,
    textures: dict[str, pymeshlab.Image] | None = None,
    warnings: list[str] | None = None,
) -> list[Path]:
    """Write the current mesh to `path` atomically; return every file written (mesh last).

    `attributes` (see `attributes_of`) says which optional attributes to write, as far as the
    format holds them; None writes whatever the mesh has enabled. `textures` (name -> image)
    are written beside the mesh under the names the mesh refers to; None lets pymeshlab
    write the mesh's own. (A mesh copied into another MeshSet keeps its texture names but
    not the images, and pymeshlab then fails to save it: pass the original's textures.)

    A mesh pymeshlab's writers would crash on (see `_writable`) is written as far as that is
    safe; what could not be written is appended to `warnings`.
    """
    target = Path(path)
    check_writable_suffix(target)
    suffix = target.suffix.lower()
    if attributes is None:
        attributes = attributes_of(meshes.current_mesh())
    writable, attributes, dropped = _writable(meshes, suffix, attributes)
    if writable is not meshes and textures is None:  # a copy has the names, not the images
        textures = dict(meshes.current_mesh().textures())
    meshes = writable
    if warnings is not None:
        warnings.extend(f"{target.name}: {note}" for note in dropped)
    accepted = _FORMAT_SWITCHES[suffix]
    switches = {
        _SAVE_SWITCH[name]: bool(value)
        for name, value in attributes.items()
        if _SAVE_SWITCH[name] in accepted
    }
    with staging(target.parent) as folder:
        staged = folder / target.name
        with refusals_as(lambda e: MeshIOError(f"cannot write {target}: {one_line(e)}")):
            meshes.save_current_mesh(str(staged), save_textures=textures is None, **switches)
            for name, image in (textures or {}).items():
                texture = folder / _relative(name)
                texture.parent.mkdir(parents=True, exist_ok=True)
                image.save(str(texture))
        return publish(folder, target.name)


def _writable(
    meshes: pymeshlab.MeshSet, suffix: str, attributes: dict[str, bool]
) -> tuple[pymeshlab.MeshSet, dict[str, bool], list[str]]:
    """The set and attributes to save so that pymeshlab 2025.7's writers neither crash nor
    refuse, and what that leaves out.

    - With more than one texture, the PLY writer writes each face's texture index from its
      wedge texture coordinates, which a mesh with only per-vertex ones (a PLY with `s t` and
      two TextureFile comments) does not have: it reads past an empty array (SIGSEGV). Such a
      mesh is written from a copy whose wedge coordinates are its vertex ones: nothing is
      lost, each face records texture 0 as its vertices did.
    - The OBJ and 3DS writers look a face's texture name up by its index unchecked, and the PLY
      reader takes the indices from the file (`texnumber`): an index past the texture list
      (seen through a PLY probe when there are two textures or more) drops the wedge texture
      coordinates.
    - pymeshlab's CTM reader crashes on the CTM it wrote with vertex quality and no vertex
      colours (it reads the quality from the colours' array): no quality then.
    - The X3D writer refuses vertex and face colours together, and vertex and wedge texture
      coordinates together: it gets the vertex colours and the wedge coordinates.
    """
    mesh = meshes.current_mesh()
    present = attributes_of(mesh)
    wanted = {name: bool(value) and present[name] for name, value in attributes.items()}
    notes: list[str] = []

    def drop(name: str, note: str) -> None:
        wanted[name] = False
        notes.append(note)

    textures = mesh.texture_number()
    if suffix == ".x3d" and wanted["vertex_color"] and wanted["face_color"]:
        drop("face_color", "face colours not written: X3D holds vertex or face colours, not both")
    if suffix == ".x3d" and wanted["vertex_tex_coord"] and wanted["wedge_tex_coord"]:
        drop(
            "vertex_tex_coord",
            "vertex texture coordinates not written: X3D holds vertex or wedge ones, not both "
            "(the wedge ones are written)",
        )
    if suffix == ".ctm" and wanted["vertex_quality"] and not wanted["vertex_color"]:
        drop(
            "vertex_quality",
            "vertex quality not written: pymeshlab crashes reading a CTM file with vertex "
            "quality and no vertex colours; write PLY to keep it",
        )
    if suffix in (".obj", ".3ds") and textures > 1 and wanted["wedge_tex_coord"]:
        indices = _wedge_texture_indices(meshes)
        bad = indices[(indices < -1) | (indices >= textures)]
        if bad.size:
            drop(
                "wedge_tex_coord",
                f"wedge texture coordinates not written: {bad.size} faces refer to texture "
                f"{int(bad[0])}, and the mesh has {textures} textures (0 to {textures - 1}); "
                "fix the texture indices (texnumber) of the input",
            )
    if (
        suffix == ".ply"
        and textures > 1
        and wanted["vertex_tex_coord"]
        and not present["wedge_tex_coord"]
    ):
        copy = pymeshlab.MeshSet()
        copy.add_mesh(mesh)
        copy.compute_texcoord_transfer_vertex_to_wedge()
        return copy, wanted, notes
    return meshes, wanted, notes


def _wedge_texture_indices(meshes: pymeshlab.MeshSet) -> np.ndarray:
    """Each face's texture index (pymeshlab has no accessor: an ASCII PLY of the faces and
    their wedge coordinates holds it as the last number of each face's line)."""
    with tempfile.TemporaryDirectory(prefix="sdstylize-") as scratch:
        probe = Path(scratch) / "probe.ply"
        off = {switch: False for switch in _SAVE_SWITCH.values()}
        meshes.save_current_mesh(
            str(probe), binary=False, save_textures=False, **off | {"save_wedge_texcoord": True}
        )
        lines = probe.read_text().splitlines()
    body = lines[lines.index("end_header") + 1 + meshes.current_mesh().vertex_number() :]
    return np.array([int(line.split()[-1]) for line in body if line.strip()], dtype=np.int64)


def _relative(name: str) -> Path:
    """A texture's path below the mesh's folder (its own relative path, else its name)."""
    path = Path(name)
    if path.is_absolute() or ".." in path.parts:
        return Path(path.name)
    return path


@contextmanager
def staging(directory: Path) -> Iterator[Path]:
    """A private temporary folder in `directory` (same file system: renames are atomic),
    removed on exit whatever happens."""
    directory.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix=f"{_TEMP_PREFIX}{os.getpid()}-", dir=directory))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def publish(folder: Path, main: str) -> list[Path]:
    """Rename every file of `folder` (and its subfolders) into the same place below its
    parent, `main` last; return the new paths."""
    if not (folder / main).is_file():
        raise MeshIOError(f"pymeshlab wrote no {main}")
    names = sorted(
        p.relative_to(folder) for p in folder.rglob("*") if p.is_file() and p.name != main
    )
    written = []
    for name in [*names, Path(main)]:
        destination = folder.parent / name
        destination.parent.mkdir(parents=True, exist_ok=True)
        (folder / name).chmod(0o644)
        os.replace(folder / name, destination)
        written.append(destination)
    return written


def write_bytes_atomic(path: Path, data: bytes) -> Path:
    """Write one file atomically (temporary file in the same folder, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f"{_TEMP_PREFIX}{os.getpid()}-")
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(data)
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def remove_stale_temporaries(directory: Path) -> list[Path]:
    """Delete the temporary files and folders left in `directory` by processes that are gone
    (killed mid-write); those of running processes are left alone."""
    removed = []
    if not directory.is_dir():
        return removed
    for entry in directory.glob(f"{_TEMP_PREFIX}*"):
        pid_text = entry.name[len(_TEMP_PREFIX) :].split("-", 1)[0]
        if pid_text.isdigit() and _alive(int(pid_text)):
            continue
        if entry.is_dir():
            shutil.rmtree(entry, ignore_errors=True)
        else:
            entry.unlink(missing_ok=True)
        removed.append(entry)
    return removed


def _alive(pid: int) -> bool:
    """Whether process `pid` still runs. A killed worker whose parent died too stays a zombie
    until an init reaps it, which a container's PID 1 may never do: a zombie writes nothing."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return True  # no procfs: os.kill's answer stands
    return state not in ("Z", "X")


def file_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 of a file's bytes: --resume redoes a mesh whose input changed."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether two paths name one file (so that writing one would overwrite the other)."""
    a, b = Path(a), Path(b)
    if a.exists() and b.exists():
        return os.path.samefile(a, b)
    return a.resolve() == b.resolve()


def one_line(error: BaseException) -> str:
    """An exception's message on one line (pymeshlab's span several)."""
    return " ".join(str(error).split())
