"""`make bench`: the SD filter's time per phase and peak memory, from 10k to 1M vertices.

Each run is a fresh process (no factorization to reuse, its own peak memory), applying the filter
once and then re-solving five times with other head proportions (the preview path; their
median). Medians of several runs per size (fewer for the big ones); the folds left at
head_proportion 1.5 are counted too. Writes bench/results.json and bench/results.md, and the
table between the markers in README.md.

    .venv/bin/python bench/run.py [--runs 5] [--max-vertices 1100000]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
from pathlib import Path

import pymeshlab
from readme import update_section

REPO = Path(__file__).resolve().parents[1]
CACHE = REPO / "build" / "bench"
CGAL = REPO / "build" / "samples" / "cgal"
SKELETONS = REPO / "data" / "skeletons"
PHASES = ("time_embedding", "time_weights", "time_assembly", "time_factor", "time_solve")
README_BEGIN, README_END = "<!-- bench:filter -->", "<!-- /bench:filter -->"


def subdivided(name: str, source: Path, rounds: list[float]) -> Path:
    """`source` midpoint-subdivided (one round per threshold, in % of the diagonal), cached."""
    path = CACHE / f"{name}.ply"
    if not path.is_file():
        CACHE.mkdir(parents=True, exist_ok=True)
        meshes = pymeshlab.MeshSet()
        meshes.load_new_mesh(str(source))
        for threshold in rounds:
            meshes.meshing_surface_subdivision_midpoint(
                iterations=1, threshold=pymeshlab.PercentageValue(threshold)
            )
        partial = path.with_suffix(".partial.ply")
        meshes.save_current_mesh(str(partial), save_vertex_color=False, save_vertex_quality=False)
        partial.replace(path)
    return path


def cases() -> list[tuple[str, Path, Path | None]]:
    """(name, mesh, skeleton file); no file: the filter embeds the skeleton itself."""
    armadillo, camel = CGAL / "armadillo.off", CGAL / "camel.off"
    skeleton = SKELETONS / "armadillo.skeleton.json"
    return [
        ("camel", camel, SKELETONS / "camel.skeleton.json"),
        ("armadillo", armadillo, skeleton),
        ("armadillo, automatic skeleton", armadillo, None),
        ("armadillo x4", subdivided("armadillo_104k", armadillo, [0]), skeleton),
        ("armadillo x16", subdivided("armadillo_416k", armadillo, [0, 0]), skeleton),
        # The same million-vertex Armadillo as bench/proxy.py.
        ("armadillo 1M", subdivided("armadillo_1m", armadillo, [0, 0, 0.15]), skeleton),
    ]


# One run, in a child process: filter, re-solve, folds at 1.5; JSON on stdout.
CHILD = """
import json, sys, time, pymeshlab, sdstylize


def peak_gb():
    # VmHWM is this process's own peak: getrusage's ru_maxrss keeps the parent's across exec.
    with open("/proc/self/status") as status:
        kb = next(int(line.split()[1]) for line in status if line.startswith("VmHWM:"))
    return kb / 1e6


sdstylize.load()
mesh, skeleton, template = sys.argv[1:4]
ms = pymeshlab.MeshSet()
ms.load_new_mesh(mesh)
ms.add_mesh(ms.current_mesh())
params = dict(skeleton_file=skeleton, template=template)
start = time.perf_counter()
first = ms.apply_filter(sdstylize.FILTER, **params)
wall = time.perf_counter() - start
resolves = []
for rho in (3.0, 2.0, 3.0, 2.0, 3.0):  # as a preview does, from the input each time
    ms.set_current_mesh(0)
    ms.add_mesh(ms.current_mesh())
    again = ms.apply_filter(sdstylize.FILTER, head_proportion=rho, **params)
    resolves.append(again["time_solve"])
ms.set_current_mesh(0)
ms.add_mesh(ms.current_mesh())
extreme = ms.apply_filter(sdstylize.FILTER, head_proportion=1.5, **params)
print(json.dumps({
    "vertices": ms.mesh(0).vertex_number(), "wall": wall,
    **{k: first[k] for k in (
        "time_embedding", "time_weights", "time_assembly", "time_factor", "time_solve"
    )},
    "resolve": sorted(resolves)[2], "reused": again["reused_factorization"],
    "inverted_default": first["inverted_faces"], "inverted_1_5": extreme["inverted_faces"],
    "peak_rss_gb": peak_gb(),
}))
"""


def run_once(mesh: Path, skeleton: Path | None) -> dict:
    template = "auto" if skeleton is None else json.loads(skeleton.read_text())["template"]
    env = dict(os.environ, PYTHONPATH=str(REPO / "scripts"))
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(mesh), str(skeleton or ""), template],
        capture_output=True,
        text=True,
        env=env,
        check=True,
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def summary(runs: list[dict]) -> dict:
    median = {k: statistics.median(r[k] for r in runs) for k in ("wall", *PHASES, "resolve")}
    return {
        "vertices": runs[0]["vertices"],
        "runs": len(runs),
        **median,
        "peak_rss_gb": max(r["peak_rss_gb"] for r in runs),
        "inverted_default": runs[0]["inverted_default"],
        "inverted_1_5": runs[0]["inverted_1_5"],
    }


def table(rows: dict[str, dict]) -> str:
    lines = [
        "| mesh | vertices | whole filter | embedding | weights | assembly | factor | solve "
        "| re-solve | peak memory | folds (default / rho_H 1.5) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, r in rows.items():
        lines.append(
            f"| {name} | {r['vertices']:,} | {r['wall']:.2f} s | {r['time_embedding']:.2f} s "
            f"| {r['time_weights']:.2f} s "
            f"| {r['time_assembly']:.2f} s | {r['time_factor']:.2f} s | {r['time_solve']:.3f} s "
            f"| {1000 * r['resolve']:.0f} ms | {r['peak_rss_gb']:.2f} GB "
            f"| {r['inverted_default']} / {r['inverted_1_5']} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per mesh below 200k vertices")
    parser.add_argument("--max-vertices", type=int, default=1_100_000)
    args = parser.parse_args()
    rows = {}
    for name, mesh, skeleton in cases():
        runs = [run_once(mesh, skeleton)]
        if runs[0]["vertices"] > args.max_vertices:
            continue
        repeat = args.runs if runs[0]["vertices"] < 200_000 else 2
        runs += [run_once(mesh, skeleton) for _ in range(repeat - 1)]
        rows[name] = summary(runs)
        print(f"{name}: {json.dumps(rows[name])}", flush=True)
    (REPO / "bench" / "results.json").write_text(json.dumps(rows, indent=2) + "\n")
    markdown = table(rows)
    (REPO / "bench" / "results.md").write_text(markdown)
    update_section(README_BEGIN, README_END, markdown)
    print(markdown)
    print(f"(bench process peak {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f} GB)")


if __name__ == "__main__":
    main()
