"""Benchmark of the proxy mode on a 1M-vertex character: time, and error against the direct
solve.

    .venv/bin/python bench/proxy.py [--runs 5] [--out bench/proxy.json]

The character is CGAL's Armadillo (26,002 vertices) refined by pymeshlab's midpoint
subdivision to 989,314 vertices: twice everywhere, then once more for the edges longer than
0.15% of the bounding-box diagonal. Each timed run is a fresh process (so the filter cannot
reuse a factorization) that stylizes it through the proxy: the time reported is that of
`prepare` + `run`, reading the PLY included (its share is reported too).
The direct solve of the full mesh takes minutes: it is run once and cached in build/bench/,
keyed by the mesh, the parameters and the plugin binary, and its time is reported from the
cache. The error is the Hausdorff distance between the proxy and the direct outputs, as a
fraction of the direct output's bounding-box diagonal: symmetric, sampled by pymeshlab on
vertices, edges and faces, and bounded by the largest distance between corresponding
vertices (the meshes share their connectivity).

Writes the numbers as JSON and prints a markdown table row (also written beside the JSON).
Targets: at most 10 s, at most 1%.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pymeshlab

ROOT = Path(__file__).resolve().parents[1]
ARMADILLO = ROOT / "build" / "samples" / "cgal" / "armadillo.off"
SKELETON = ROOT / "data" / "skeletons" / "armadillo.skeleton.json"
CACHE = ROOT / "build" / "bench"
PARAMETERS = {"head_proportion": 2.0}
TARGET_SECONDS = 10.0
TARGET_ERROR = 0.01


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="timed proxy runs (default 5)")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "proxy.json")
    parser.add_argument("--one-run", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one_run is not None:
        print(json.dumps(one_run(args.one_run)))
        return
    sys.path.insert(0, str(ROOT / "scripts"))
    import sdstylize

    mesh = million_vertex_armadillo()
    runs = [timed_run(mesh) for _ in range(args.runs)]
    seconds = [r["seconds"] for r in runs]
    direct = direct_solve(mesh, sdstylize)
    proxied = CACHE / "armadillo_1m_proxy.ply"
    result = sdstylize.stylize(mesh, proxied, skeleton=SKELETON, proxy="on", **PARAMETERS)
    error = compare(proxied, direct["output"])
    numbers: dict[str, Any] = {
        "mesh": str(mesh.relative_to(ROOT)),
        "vertices": result.report.mesh["vertices"],
        "faces": result.report.mesh["faces"],
        "proxy_faces": result.report.mesh["solved_faces"],
        "parameters": PARAMETERS,
        "proxy_seconds_median": statistics.median(seconds),
        "proxy_seconds": seconds,
        "proxy_phases_median": {
            phase: statistics.median(r["timings"][phase] for r in runs)
            for phase in ("prepare", "filter", "transfer")
        },
        "read_seconds_median": statistics.median(r["read"] for r in runs),
        "direct_seconds": direct["seconds"],
        "hausdorff_fraction": error["hausdorff"],
        "vertex_distance_bound_fraction": error["bound"],
        "mean_distance_fraction": error["mean"],
        "measured_head_proportion": {
            "proxy": result.report.measured["output"]["head_proportion"],
            "direct": direct["measured_head_proportion"],
        },
        "meets_targets": statistics.median(seconds) <= TARGET_SECONDS
        and error["hausdorff"] <= TARGET_ERROR,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(numbers, indent=2) + "\n")
    row = (
        "| proxy mode, 1M-vertex Armadillo | "
        f"{numbers['vertices']:,} vertices, proxy {numbers['proxy_faces']:,} faces | "
        f"{numbers['proxy_seconds_median']:.2f} s median of {len(seconds)} "
        f"(target <= {TARGET_SECONDS:g} s) | direct solve {numbers['direct_seconds']:.0f} s | "
        f"Hausdorff {100 * numbers['hausdorff_fraction']:.3f}% of the diagonal "
        f"(target <= {100 * TARGET_ERROR:g}%) |"
    )
    args.out.with_suffix(".md").write_text(row + "\n")
    print(json.dumps(numbers, indent=2))
    print(row)


def million_vertex_armadillo() -> Path:
    """The Armadillo subdivided to about a million vertices (cached in build/bench/)."""
    path = CACHE / "armadillo_1m.ply"
    if path.is_file():
        return path
    CACHE.mkdir(parents=True, exist_ok=True)
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(ARMADILLO))
    meshes.meshing_surface_subdivision_midpoint(
        iterations=2, threshold=pymeshlab.PercentageValue(0)
    )
    meshes.meshing_surface_subdivision_midpoint(
        iterations=1, threshold=pymeshlab.PercentageValue(0.15)
    )
    partial = path.with_suffix(".partial.ply")
    meshes.save_current_mesh(str(partial), save_vertex_color=False, save_vertex_quality=False)
    partial.replace(path)
    return path


def timed_run(mesh: Path) -> dict[str, Any]:
    """One proxy run in a fresh process (no factorization to reuse)."""
    output = subprocess.run(
        [sys.executable, __file__, "--one-run", str(mesh)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


def one_run(mesh: Path) -> dict[str, Any]:
    sys.path.insert(0, str(ROOT / "scripts"))
    import sdstylize

    sdstylize.load()
    start = time.perf_counter()
    prepared = sdstylize.prepare(mesh, skeleton=SKELETON, proxy="on")
    result = prepared.run(**PARAMETERS)
    seconds = time.perf_counter() - start
    return {
        "seconds": seconds,
        "read": result.report.timings["load"],
        "timings": result.report.timings,
    }


def direct_solve(mesh: Path, sdstylize: Any) -> dict[str, Any]:
    """The full-resolution solve, once per mesh, parameters and plugin build."""
    key = hashlib.sha256()
    for part in (mesh, SKELETON, sdstylize.plugin_path()):
        key.update(hashlib.sha256(Path(part).read_bytes()).digest())
    key.update(json.dumps(PARAMETERS, sort_keys=True).encode())
    record = CACHE / "armadillo_1m_direct.json"
    output = CACHE / "armadillo_1m_direct.ply"
    if record.is_file() and output.is_file():
        cached = json.loads(record.read_text())
        if cached.get("key") == key.hexdigest():
            return cached | {"output": output}
    print("direct solve of the full mesh (minutes, once)...", file=sys.stderr)
    start = time.perf_counter()
    result = sdstylize.stylize(mesh, skeleton=SKELETON, proxy="off", **PARAMETERS)
    seconds = time.perf_counter() - start
    result.save(output)
    cached = {
        "key": key.hexdigest(),
        "seconds": seconds,
        "measured_head_proportion": result.report.measured["output"]["head_proportion"],
        "timings": result.report.timings,
    }
    record.write_text(json.dumps(cached, indent=2) + "\n")
    return cached | {"output": output}


def compare(proxied: Path, direct: Path) -> dict[str, float]:
    meshes = pymeshlab.MeshSet()
    meshes.load_new_mesh(str(direct))
    meshes.load_new_mesh(str(proxied))
    a, b = meshes.mesh(0).vertex_matrix(), meshes.mesh(1).vertex_matrix()
    diagonal = float(np.linalg.norm(np.ptp(a, axis=0)))
    distances = []
    for sampled, target in ((0, 1), (1, 0)):
        values = meshes.get_hausdorff_distance(
            sampledmesh=sampled,
            targetmesh=target,
            samplevert=True,
            sampleedge=True,
            sampleface=True,
            samplenum=len(a),
            maxdist=pymeshlab.PercentageValue(10.0),
        )
        distances.append(values)
    corresponding = np.linalg.norm(a - b, axis=1)
    return {
        "hausdorff": max(d["max"] for d in distances) / diagonal,
        "mean": float(np.mean([d["mean"] for d in distances])) / diagonal,
        "bound": float(corresponding.max()) / diagonal,
    }


if __name__ == "__main__":
    main()
