"""The fuzz corpus: mutated characters through the SD filter at its defaults, one subprocess each.

Every case takes a sample character (procedural, CGAL's, the MakeHuman body), mutates it with a
fixed seed (corrupt face indices, non-finite or extreme coordinates, noise, broken topology) and
runs the filter on it with no skeleton file. A case passes when

- pymeshlab refuses to build the mesh with an exception (out-of-range indices), or
- the filter returns a valid output: finite, with the input's vertex count and faces, or
- the filter refuses with a message that names the problem in the user's terms (one of
  REFUSALS, never an internal error) and leaves the mesh unchanged,

and then, in the same process, another load and another filter call work. A crash (signal) or a
hang (the time limit) fails the case. The subprocesses are forked from a server that has imported
pymeshlab once, so a case costs its filter run, not the start-up.

    python tests/fuzz.py                 # the whole corpus (make fuzz)
    python tests/fuzz.py --slice         # the fast slice that `make test` runs
    python tests/fuzz.py --case armadillo/noise-1%  # one case, by name
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import re
import sys
import time
import zlib
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO / "build" / "samples"
FILTER = "apply_coord_sd_stylization"
# Meshes above this many faces are decimated once (into BASES), so the corpus stays fast.
MAX_FACES = 10000
BASES = REPO / "build" / "fuzz" / f"bases-{MAX_FACES}"
TIME_LIMIT = 60.0  # seconds per case; under the sanitizers, more (--time-limit)

SOURCES = {
    **{
        name: SAMPLES / "procedural" / f"{name}.ply"
        for name in (
            "humanoid_A",
            "humanoid_T",
            "humanoid_down",
            "humanoid_longlegs",
            "quadruped",
            "quadruped_longneck",
        )
    },
    **{
        name: SAMPLES / "cgal" / f"{name}.off"
        for name in ("armadillo", "camel", "man", "homer", "cow", "bull", "elephant", "diplodocus")
    },
    "anny": SAMPLES / "anny" / "notoes.obj",
}

# Refusals in the user's terms: every message the corpus may meet, by kind. A refusal matching
# none of them fails its case, so that a new message is read (and added here) by a person.
REFUSALS = {
    "non-finite coordinates": r"vertices have non-finite \(NaN or infinite\) coordinates; remove",
    "missing vertex": r"a face refers to a vertex that does not exist",
    "no plausible skeleton": r"no plausible (biped|quadruped) skeleton fits this mesh .* give some "
    r"joints as hints",
    "no volume": r"the mesh encloses no volume .* a skeleton needs a solid character",
    "collapsed skeleton": r"the automatic skeleton collapsed: .* give some joints as hints",
    "skeleton astray": r"the automatic skeleton went astray: .* give some joints as hints",
    "no limbs": r"the shape has no limbs .* a skeleton needs a character with a body and limbs",
    "coincident vertices": r"all vertices of the mesh coincide",
    "no triangles": r"the mesh has no triangles",
}
# pymeshlab's own refusal to build a Mesh (an exception, not a crash).
CONSTRUCTION_REFUSALS = {"face index out of range": r"Error while creating mesh: bad vertex index"}


@dataclass(frozen=True)
class Case:
    base: str
    mutation: str
    level: float = 0.0  # the mutation's strength, where it has one (noise: fraction of height)

    @property
    def name(self) -> str:
        return f"{self.base}/{self.mutation}" + (f"-{self.level:g}%" if self.level else "")

    @property
    def seed(self) -> int:
        return zlib.crc32(self.name.encode())


NOISE_LEVELS = (0.1, 0.3, 0.5, 1.0, 2.0, 5.0)  # % of the character's height


def mutate(V: np.ndarray, F: np.ndarray, case: Case) -> tuple[np.ndarray, np.ndarray, str]:
    """The mutated vertices and faces, and what was done (for the failure report)."""
    rng = np.random.default_rng(case.seed)
    V, F = V.copy(), F.copy()
    n, m = len(V), len(F)
    height = float(np.ptp(V, axis=0).max())
    kind = case.mutation
    if kind == "index-out-of-range":
        k = int(rng.integers(1, 20))
        F.flat[rng.choice(F.size, k, replace=False)] = n + rng.integers(0, 1000, k)
        return V, F, f"{k} face indices set beyond the {n} vertices"
    if kind == "index-negative":
        k = int(rng.integers(1, 20))
        F.flat[rng.choice(F.size, k, replace=False)] = -rng.integers(1, 1000, k)
        return V, F, f"{k} face indices set negative"
    if kind == "duplicate-faces":
        k = int(rng.integers(1, max(2, m // 5)))
        return V, np.vstack([F, F[rng.choice(m, k)]]), f"{k} faces duplicated"
    if kind == "reverse-faces":
        flip = rng.random(m) < rng.uniform(0.1, 0.5)
        F[flip] = F[flip][:, ::-1]
        return V, F, f"{int(flip.sum())} faces reversed"
    if kind in ("nan", "inf"):
        k = int(rng.integers(1, 10))
        value = np.nan if kind == "nan" else np.inf
        V.flat[rng.choice(V.size, k, replace=False)] = value * rng.choice([-1, 1], k)
        return V, F, f"{k} coordinates set to ±{value}"
    if kind in ("scale-1e12", "scale-1e-12"):
        factor = 1e12 if kind == "scale-1e12" else 1e-12
        return V * factor, F, f"coordinates scaled by {factor:g}"
    if kind == "noise":
        sigma = case.level / 100 * height
        return V + rng.normal(0, sigma, V.shape), F, f"Gaussian noise of {case.level}% of height"
    if kind == "delete-faces":
        keep = rng.random(m) >= rng.uniform(0.01, 0.2)
        return V, F[keep], f"{m - int(keep.sum())} random faces deleted"
    if kind == "split-seams":
        return split_seams(V, F, rng)
    if kind == "soup":
        return V[F].reshape(-1, 3), np.arange(3 * m).reshape(-1, 3), "a triangle soup"
    if kind == "double-faces":
        return V, np.vstack([F, F]), "every face doubled"
    if kind == "zero-area-faces":
        return zero_area_faces(V, F, rng)
    if kind == "tiny-parts":
        return tiny_parts(V, F, rng)
    if kind == "messy":  # what an exporter or a careless edit leaves, all at once
        done = []
        for step in ("reverse-faces", "duplicate-faces", "delete-faces", "split-seams"):
            V, F, what = mutate(V, F, Case(case.base, step, case.level))
            done.append(what)
        return V, F, ", ".join(done)
    raise ValueError(f"unknown mutation {kind}")


def split_seams(V, F, rng) -> tuple[np.ndarray, np.ndarray, str]:
    """Cuts the surface along 1 to 3 random planes: the vertices on a cut are duplicated for
    the faces on one side, so the pieces touch but share no vertex."""
    planes = int(rng.integers(1, 4))
    centroid = V[F].mean(axis=1)
    for _ in range(planes):
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        offset = float(np.quantile(centroid @ normal, rng.uniform(0.2, 0.8)))
        side = centroid @ normal > offset
        used_inside = np.zeros(len(V), bool)
        used_inside[F[side].ravel()] = True
        used_outside = np.zeros(len(V), bool)
        used_outside[F[~side].ravel()] = True
        seam = np.flatnonzero(used_inside & used_outside)
        copy = np.arange(len(V))
        copy[seam] = len(V) + np.arange(len(seam))
        V = np.vstack([V, V[seam]])
        F = F.copy()
        F[side] = copy[F[side]]
    return V, F, f"cut along {planes} random seams"


def zero_area_faces(V, F, rng) -> tuple[np.ndarray, np.ndarray, str]:
    """Adds faces with a repeated corner and faces whose third corner is a new vertex at the
    midpoint of the other two."""
    k = int(rng.integers(1, max(2, len(F) // 20)))
    picked = F[rng.choice(len(F), k)]
    repeated = picked[:, [0, 0, 1]]
    midpoints = V[picked[:, 0]] / 2 + V[picked[:, 1]] / 2
    flat = np.column_stack([picked[:, 0], picked[:, 1], len(V) + np.arange(k)])
    return np.vstack([V, midpoints]), np.vstack([F, repeated, flat]), f"{2 * k} zero-area faces"


def tiny_parts(V, F, rng) -> tuple[np.ndarray, np.ndarray, str]:
    """Thousands of tiny tetrahedra (dust, 0.1% of the height) over the bounding box."""
    k = int(rng.integers(1000, 5000))
    lo, hi = V.min(axis=0), V.max(axis=0)
    size = 0.001 * float(np.ptp(V, axis=0).max())
    centres = rng.uniform(lo, hi, (k, 3))
    tetra = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) * size
    parts_V = (centres[:, None, :] + tetra[None]).reshape(-1, 3)
    base = len(V) + 4 * np.arange(k)[:, None, None]
    parts_F = (base + np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])).reshape(-1, 3)
    return np.vstack([V, parts_V]), np.vstack([F, parts_F]), f"{k} tiny parts added"


MUTATIONS = (
    "index-out-of-range",
    "index-negative",
    "duplicate-faces",
    "reverse-faces",
    "nan",
    "inf",
    "scale-1e12",
    "scale-1e-12",
    "noise",
    "delete-faces",
    "split-seams",
    "soup",
    "double-faces",
    "zero-area-faces",
    "tiny-parts",
    "messy",
)


def corpus() -> list[Case]:
    """Every base with every mutation, the noise at each of its levels (21 cases a base)."""
    cases = []
    for base in SOURCES:
        for mutation in MUTATIONS:
            if mutation == "noise":
                cases += [Case(base, mutation, level) for level in NOISE_LEVELS]
            else:
                cases.append(Case(base, mutation))
    return cases


def fast_slice(cases: list[Case]) -> list[Case]:
    """30 cases: every mutation at least once, spread over the bases."""
    return cases[::10][:30]


def prepare_bases() -> dict[str, Path]:
    """The base meshes as PLY (decimated above MAX_FACES), made once into BASES."""
    import pymeshlab

    BASES.mkdir(parents=True, exist_ok=True)
    bases = {}
    for name, source in SOURCES.items():
        if not source.is_file():
            continue  # a sample `make setup` could not fetch
        target = BASES / f"{name}.ply"
        if not target.is_file() or target.stat().st_mtime < source.stat().st_mtime:
            ms = pymeshlab.MeshSet()
            ms.load_new_mesh(str(source))
            if ms.current_mesh().face_number() > MAX_FACES:
                ms.meshing_decimation_quadric_edge_collapse(targetfacenum=MAX_FACES)
            partial = target.with_suffix(".part.ply")
            ms.save_current_mesh(str(partial), save_vertex_color=False, save_wedge_texcoord=False)
            partial.replace(target)
        bases[name] = target
    return bases


# --- In the subprocess ---------------------------------------------------------------------------

_KEPT: list = []  # MeshSets whose filter failed: destroying one crashes (PyMeshLab issue #399)


def _refusal_kind(message: str, kinds: dict[str, str]) -> str | None:
    return next((kind for kind, pattern in kinds.items() if re.search(pattern, message)), None)


def run_case(case: Case, bases: dict[str, Path]) -> dict:
    """One case; the result as a dict (outcome: ok, refused, construction refused, or invalid)."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(bases[case.base]))
    V0 = ms.current_mesh().vertex_matrix().copy()
    F0 = ms.current_mesh().face_matrix().copy()
    V, F, what = mutate(V0, F0, case)
    result = {"case": case.name, "seed": case.seed, "mutation": what}
    try:
        mesh = pymeshlab.Mesh(V, F)
    except Exception as error:  # pymeshlab raises plain exceptions here
        kind = _refusal_kind(str(error), CONSTRUCTION_REFUSALS)
        result |= {"message": str(error), "kind": kind or "unexplained"}
        result["outcome"] = "construction refused" if kind else "invalid"
        return result | follow_up(bases)
    ms = pymeshlab.MeshSet()
    ms.add_mesh(mesh)
    before_V = ms.current_mesh().vertex_matrix().copy()
    before_F = ms.current_mesh().face_matrix().copy()
    try:
        report = ms.apply_filter(FILTER)
    except pymeshlab.PyMeshLabException as error:
        _KEPT.append(ms)
        message = str(error)
        kind = _refusal_kind(message, REFUSALS)
        unchanged = np.array_equal(
            ms.current_mesh().vertex_matrix(), before_V, equal_nan=True
        ) and np.array_equal(ms.current_mesh().face_matrix(), before_F)
        result |= {"message": message, "kind": kind or "unexplained"}
        if "internal error" in message or not kind:
            result["outcome"] = "invalid"
        elif not unchanged or ms.mesh_number() != 1:
            result |= {"outcome": "invalid", "why": "a refusal changed the mesh set"}
        else:
            result["outcome"] = "refused"
        return result | follow_up(bases)
    out = ms.current_mesh()
    problems = []
    if not np.isfinite(out.vertex_matrix()).all():
        problems.append("non-finite output")
    if out.vertex_number() != len(before_V) or not np.array_equal(out.face_matrix(), before_F):
        problems.append("connectivity changed")
    result |= {
        "outcome": "invalid" if problems else "ok",
        "why": "; ".join(problems),
        "inverted_faces": int(report["inverted_faces"]),
        "embedding_cost": float(report["embedding_cost"]),
    }
    return result | follow_up(bases)


def follow_up(bases: dict[str, Path]) -> dict:
    """Another load and another filter call in the same process, on an intact character."""
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(bases["humanoid_A"]))
    ms.apply_filter(FILTER, head_proportion=2.0)
    if not np.isfinite(ms.current_mesh().vertex_matrix()).all():
        return {"outcome": "invalid", "why": "the next filter call gave a non-finite output"}
    return {}


def _child(case: Case, bases: dict[str, Path], pipe) -> None:
    import sdstylize

    try:
        sdstylize.load()
        pipe.send(run_case(case, bases))
    except Exception as error:  # the follow-up failed, or a bug of this harness
        pipe.send({"case": case.name, "seed": case.seed, "outcome": "invalid", "why": repr(error)})


# --- In the parent -------------------------------------------------------------------------------


def run(cases: list[Case], workers: int = 2, time_limit: float = TIME_LIMIT, log=print) -> list:
    """Runs the cases, `workers` subprocesses at a time; returns their results in order."""
    bases = prepare_bases()
    cases = [c for c in cases if c.base in bases]
    context = mp.get_context("forkserver")
    context.set_forkserver_preload(["numpy", "pymeshlab", "sdstylize"])
    results: list[dict | None] = [None] * len(cases)
    running: dict[int, tuple] = {}
    pending = list(range(len(cases)))
    try:
        _schedule(cases, bases, context, workers, time_limit, log, results, running, pending)
    finally:  # interrupted: no case outlives the run
        for process, _, _ in running.values():
            process.kill()
    return results


def _schedule(cases, bases, context, workers, time_limit, log, results, running, pending) -> None:
    while pending or running:
        while pending and len(running) < workers:
            i = pending.pop(0)
            receiver, sender = context.Pipe(duplex=False)
            process = context.Process(target=_child, args=(cases[i], bases, sender))
            process.start()
            sender.close()
            running[i] = (process, receiver, time.monotonic())
        for i, (process, receiver, started) in list(running.items()):
            elapsed = time.monotonic() - started
            if receiver.poll():
                results[i] = receiver.recv()
                process.join(10)  # the process's exit (destroying its mesh sets) must work too
                if process.exitcode is None:
                    process.kill()
                    results[i] |= {"outcome": "hang", "why": "at exit"}
                elif process.exitcode != 0:
                    results[i] |= {"outcome": "crash", "why": f"exit code {process.exitcode}"}
            elif not process.is_alive():
                process.join()
                results[i] = {"outcome": "crash", "why": f"exit code {process.exitcode}"}
            elif elapsed > time_limit:
                process.kill()
                process.join()
                results[i] = {"outcome": "hang", "why": f"over {time_limit:g} s"}
            else:
                continue
            case = cases[i]
            results[i] = {"case": case.name, "seed": case.seed} | results[i]
            results[i]["seconds"] = round(elapsed, 2)
            del running[i]
            log(describe(results[i]))
        time.sleep(0.02)


def describe(r: dict) -> str:
    text = f"{r['outcome']:>20}  {r['case']} (seed {r['seed']}, {r.get('seconds', 0):.1f} s)"
    if r.get("mutation"):
        text += f": {r['mutation']}"
    if r.get("kind"):
        text += f" -> {r['kind']}"
    if r["outcome"] in ("invalid", "crash", "hang"):
        text += f"\n{'':>22}{r.get('why', '')} {r.get('message', '')}"
    return text


FAILURES = ("invalid", "crash", "hang")


def summary(results: list[dict], seconds: float) -> str:
    outcomes = Counter(r["outcome"] for r in results)
    kinds = Counter(r["kind"] for r in results if r.get("kind"))
    lines = [
        f"{len(results)} cases in {seconds:.0f} s: "
        + ", ".join(f"{n} {o}" for o, n in outcomes.most_common())
    ]
    lines += [f"  {n:4d} {kind}" for kind, n in kinds.most_common()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--slice", action="store_true", help="only the fast slice (make test)")
    parser.add_argument("--case", action="append", help="run this case (by name); repeatable")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--time-limit", type=float, default=TIME_LIMIT)
    parser.add_argument("--json", type=Path, help="write the results to this file")
    args = parser.parse_args(argv)
    cases = corpus()
    if args.slice:
        cases = fast_slice(cases)
    if args.case:
        cases = [c for c in cases if c.name in args.case]
        if not cases:
            parser.error("no such case; names look like armadillo/noise-1%")
    start = time.monotonic()
    results = run(cases, args.workers, args.time_limit)
    seconds = time.monotonic() - start
    print(summary(results, seconds))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=1))
    return 1 if any(r["outcome"] in FAILURES for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
