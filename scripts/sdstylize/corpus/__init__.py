"""The corpus of real game characters: where each comes from and how it is converted.

Every character is a Debian package's model, converted by `sdstylize.corpus.build` into the
file a user's pipeline would hand the filter: PLY with per-vertex texture coordinates, or OBJ
with an .mtl, its vertices duplicated along UV seams as the game stores them and exporters
write them, its separate parts (rider and horse, weapon, hair, head on its tag) kept apart.
Nothing is welded or repaired. `scripts/setup/fetch_corpus.sh` downloads the packages and
runs the conversion; the folder it makes is build/samples/corpus, with manifest.json.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

Template = Literal["biped", "quadruped"]


@dataclass(frozen=True)
class Package:
    name: str
    version: str
    sha256: str
    archive: str | None = None
    """A zip in the package too big to keep (0 A.D.'s 3.2 GB public.zip): the set-up extracts it
    once, keeps only the members the corpus reads, and deletes it and the package."""


MEGAGLEST = Package(
    "megaglest-data", "3.13.0-3", "ed4783d9fc78e201a548b266f7c30325eb16cfd58a20bf4597dd6e622f84a07e"
)
OPENARENA = Package(
    "openarena-data",
    "0.8.5split-14",
    "fa68862434f02a826b7ef22008f25f406623abf4e37113c1bfab5460065483c8",
)
MINETEST = Package(
    "minetest-data",
    "5.6.1+dfsg+~1.9.0mt8+dfsg-2",
    "91371dd2bd51cfcd4fa60c138667989a47047dfe1a47f7523b9ad1782d397585",
)
UFOAI = Package(
    "ufoai-data", "2.5-2", "de889e5fe78c054724c3fa584e26591362f3e479488e92c9788ce1cd68b6ac22"
)
ZERO_AD = Package(
    "0ad-data",
    "0.0.26-1",
    "53745ae74d05bccf6783400fa98f3932b21729ab9d2e86151aa2c331c3455178",
    "usr/share/games/0ad/mods/public/public.zip",
)
PACKAGES = (MEGAGLEST, OPENARENA, MINETEST, UFOAI, ZERO_AD)

_UNITS = "usr/share/games/megaglest/techs/megapack/factions"
_PLAYER_API = "usr/share/games/minetest/games/minetest_game/mods/player_api/models"
_UFO_MODELS = "usr/share/games/ufoai/base/0models.pk3!models"
_PLAYERS = "usr/share/games/openarena/baseoa/pak0.pk3"


@dataclass(frozen=True)
class Character:
    """One corpus character: its source, the frame taken, what it should be recognised as."""

    name: str
    package: str
    members: tuple[str, ...]
    """Paths in the package (a pk3 member after "!")."""
    source: Literal["g3d", "md3", "b3d", "md2", "pmd"]
    frame: str
    template: Template
    up: str
    format: Literal["ply", "obj"]

    @property
    def file(self) -> str:
        return f"{self.name}.{self.format}"


def _unit(name: str, faction: str, unit: str, model: str, template: Template, fmt="ply"):
    member = f"{_UNITS}/{faction}/units/{unit}/models/{model}.g3d"
    return Character(name, MEGAGLEST.name, (member,), "g3d", "0", template, "+Y", fmt)


def _player(name: str, skin: str) -> Character:
    folder = f"{_PLAYERS}!models/players/{name}"
    members = tuple(f"{folder}/{p}.md3" for p in ("lower", "upper", "head"))
    members += (
        f"{folder}/animation.cfg",
        *(f"{folder}/{p}_{skin}.skin" for p in ("lower", "upper", "head")),
    )
    frame = "LEGS_IDLE / TORSO_STAND (animation.cfg), head 0"
    return Character(name, OPENARENA.name, members, "md3", frame, "biped", "+Z", "obj")


def _ufo(name: str, folder: str, body: str, textures: tuple[str, str]) -> Character:
    files = (f"{body}.md2", f"{body}.anm", f"{body}.tag", "head01.md2", *textures)
    members = tuple(f"{_UFO_MODELS}/{folder}/{f}" for f in files)
    frame = "stand0 (.anm), head 0 on tag_head"
    return Character(name, UFOAI.name, members, "md2", frame, "biped", "+Z", "ply")


def _animal(name: str, mesh: str, texture: str, fmt="ply") -> Character:
    """A 0 A.D. animal: its skeletal mesh and the colour texture its actor (art/actors/fauna)
    names, both as the game's cache stores them in public.zip."""
    members = (
        f"{ZERO_AD.archive}!art/meshes/skeletal/{mesh}.dae.cached.pmd",
        f"{ZERO_AD.archive}!art/textures/skins/skeletal/{texture}.cached.dds",
    )
    return Character(name, ZERO_AD.name, members, "pmd", "bind pose", "quadruped", "+Y", fmt)


CHARACTERS: tuple[Character, ...] = (
    # Bipeds
    _player("sarge", "default"),
    _player("sorceress", "red"),
    Character(
        "minetest_player",
        MINETEST.name,
        tuple(f"{_PLAYER_API}/{f}" for f in ("character.b3d", "character.png")),
        "b3d",
        "rest pose",
        "biped",
        "+Y",
        "obj",
    ),
    _unit("anubis_warrior", "egypt", "anubis_warrior", "anubis_standing", "biped"),
    _unit("mummy", "egypt", "mummy", "mummy_standing", "biped"),
    _unit("indian_archer", "indian", "archer", "archer_standing", "biped", "obj"),
    _unit("shaman", "indian", "shaman", "shaman_standing", "biped"),
    _unit("battlemage", "magic", "battlemage", "battlemage_standing", "biped"),
    _unit("behemoth", "magic", "behemoth", "behemoth_standing", "biped"),
    _unit("valkyrie", "norsemen", "valkyrie", "valkyrie_standing", "biped"),
    _unit("thor", "norsemen", "thor", "thor_standing", "biped"),
    _unit("princess", "persian", "princess", "princess_standing", "biped", "obj"),
    _unit("gladiator", "romans", "gladiator", "g_stand", "biped"),
    _unit("roman_general", "romans", "general", "general_idle1", "biped"),
    _ufo("ufo_soldier", "soldiers/female", "body", ("body.png", "head01a.png")),
    _ufo("taman", "aliens/taman", "body01", ("body01a.png", "head01.png")),
    _ufo("ortnok", "aliens/ortnok", "body01", ("body01a.png", "head01.png")),
    _ufo("shevaar", "aliens/shevaar", "body01", ("body01a.jpg", "head01.jpg")),
    # Quadrupeds
    _unit("bull", "indian", "bull", "bull_standing", "quadruped"),
    _unit("sheep", "persian", "sheep", "sheep_standing", "quadruped"),
    _unit("wild_sow", "norsemen", "wild_sow", "pig_standing", "quadruped"),
    _unit("war_elephant", "persian", "elephant", "elephant_idle", "quadruped"),
    _unit("indian_horseman", "indian", "horseman", "horseman_standing", "quadruped", "obj"),
    _unit("roman_cavalry", "romans", "cavalry", "calvary_idle1", "quadruped"),
    _unit("tribune", "romans", "tribune", "tribune_idle", "quadruped"),
    _unit("flying_valkyrie", "norsemen", "flying_valkyrie", "flyingvalkyrie_standing", "quadruped"),
    _animal("fox", "fox", "animal_fox_red.png", "obj"),
    _animal("pig", "pig", "animal_pig_01.png"),
    _animal("boar", "animal_boar", "animal_boar_01.png"),
    _animal("donkey", "donkey", "animal_donkey.dds"),
    _animal("horse", "horse_celtic", "horse_brown.png"),
    _animal("lion", "animal_lion", "animal_lion.png"),
    _animal("rhino", "rhino", "animal_rhino.png"),
    _animal("african_elephant", "elephant_african_bush", "animal-elephant-base.dds"),
    _animal("camel", "camel", "animal_camel_a.png"),
    _animal("giraffe", "giraffe_adult", "animal_giraffe.png", "obj"),
)


def manifest(sizes: dict[str, dict[str, int]]) -> str:
    """The manifest.json of the corpus folder: packages (with versions) and characters, with
    the vertices, faces and parts each file was written with (`sizes`, by name)."""
    versions = {p.name: p.version for p in PACKAGES}
    rows = [
        asdict(c) | {"file": c.file, "version": versions[c.package]} | sizes[c.name]
        for c in CHARACTERS
    ]
    return json.dumps({"packages": [asdict(p) for p in PACKAGES], "characters": rows}, indent=1)


def written(name: str) -> dict[str, int]:
    """The vertices, faces and parts the corpus file of character `name` was written with."""
    rows = json.loads((folder() / "manifest.json").read_text())["characters"]
    (row,) = (r for r in rows if r["name"] == name)
    return {k: row[k] for k in ("vertices", "faces", "parts")}


def folder() -> Path:
    """build/samples/corpus of the repository (made by `make setup`)."""
    path = Path(__file__).resolve().parents[3] / "build" / "samples" / "corpus"
    if not (path / "manifest.json").is_file():
        raise FileNotFoundError(f"{path} is missing: run `make setup`")
    return path
