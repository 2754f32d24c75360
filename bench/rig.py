"""`make bench`: the rig path (read, map, filter, write a rigged glTF) against the filter alone.

On a 26,000-vertex rigged character (the procedural biped exported by sdstylize.rigged, Mixamo
names, a walk and a wave), each measure in a fresh process so that the filter reuses nothing:
"filter alone" times only the pymeshlab call the rig path makes (the same mesh, skeleton file and
skin weights as vertex attributes, built beforehand); "glTF path" times the whole
`sdstylize.rig.convert` from the file to the written file. The issue's bound: the glTF path takes
at most 1.3 times the filter alone. Medians of --runs runs; writes bench/rig.md and the table
between the markers in README.md.

    .venv/bin/python bench/rig.py [--runs 5] [--vertices 26000]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

from readme import update_section

REPO = Path(__file__).resolve().parents[1]
CACHE = REPO / "build" / "bench"
README_BEGIN, README_END = "<!-- bench:rig -->", "<!-- /bench:rig -->"
WEIGHTS_BEGIN, WEIGHTS_END = "<!-- bench:rig-weights -->", "<!-- /bench:rig-weights -->"
BOUND = 1.3

_FILTER_ALONE = r"""
import json, sys, tempfile, time
from pathlib import Path
import numpy as np, pymeshlab, sdstylize
from sdstylize import gltf as gl, rig, rigmap
from sdstylize.skeleton import BONES
sdstylize.load()
document = gl.Document.load(sys.argv[1])
mesh = gl.skinned_mesh(document)
mapped = rig._rig(document, mesh, None)
bones = list(BONES["biped"])
weights = rigmap.bone_weights(mesh.influences, mesh.joints, mapped.skeleton.node_bone, bones)
filter_mesh = pymeshlab.Mesh(mesh.vertices, mesh.faces)
for c, bone in enumerate(bones):
    filter_mesh.add_vertex_custom_scalar_attribute(np.ascontiguousarray(weights[:, c]),
                                                   f"bone_weight_{bone}")
meshes = pymeshlab.MeshSet()
meshes.add_mesh(filter_mesh)
with tempfile.TemporaryDirectory() as scratch:
    skeleton = Path(scratch) / "s.json"
    skeleton.write_text(json.dumps(mapped.skeleton.skeleton_json()))
    start = time.perf_counter()
    meshes.apply_filter(sdstylize.FILTER, skeleton_file=str(skeleton), use_weight_attributes=True,
                        save_skeleton_file=str(Path(scratch) / "used.json"))
    print(json.dumps({"seconds": time.perf_counter() - start}))
"""

_GLTF_PATH = r"""
import json, sys, time
from sdstylize import load, rig
load()
start = time.perf_counter()
result = rig.convert(sys.argv[1], sys.argv[2])
print(json.dumps({"seconds": time.perf_counter() - start, "timings": result.report.timings,
                  "inverted_faces": result.report.filter["inverted_faces"]}))
"""


# One conversion with the given weights, and the real-character checks (sdstylize.quality).
_WEIGHTS = r"""
import json, sys
import numpy as np
from sdstylize import load, quality, rig
from sdstylize.skeleton import Skeleton
load()
result = rig.convert(sys.argv[1], weights=sys.argv[2])
f, used = result.report.filter, result.skeleton
skeleton = Skeleton.parse(json.dumps(used))
up = np.asarray(used["joints"]["neck"]) - np.asarray(used["joints"]["pelvis"])
checks = quality.measure(result.mesh.vertices, result.vertices, result.mesh.faces,
                         up=up / np.linalg.norm(up), expected_template="biped",
                         skeleton=skeleton, head_proportion=f["measured_head_proportion"])
print(json.dumps({"time_weights": f["time_weights"], "time_solve": f["time_solve"],
                  "filter": result.report.timings["filter"], "repaired": f["repaired_faces"],
                  "folds": f["inverted_faces"], "head_proportion": f["measured_head_proportion"],
                  "clean": checks.clean, "failures": checks.failures()}))
"""


def makehuman() -> Path | None:
    anny = REPO / "build" / "samples" / "anny"
    if not (anny / "notoes.obj").is_file():
        return None
    path = CACHE / "anny_rigged.glb"
    if not path.is_file():
        from sdstylize import rigged

        CACHE.mkdir(parents=True, exist_ok=True)
        rigged.makehuman(anny / "notoes.obj", anny / "rig.default.json", path)
    return path


def weights_table(characters: dict[str, Path]) -> tuple[str, dict]:
    """Skin against heat weights on each character: times (medians of 3 fresh processes),
    folds, the real-character checks."""
    rows, measured = [], {}
    for name, path in characters.items():
        for weights in ("skin", "heat"):
            runs = [run(_WEIGHTS, str(path), weights) for _ in range(3)]
            m = dict(runs[0])  # the same result each time; the times vary: their medians
            for key in ("time_weights", "time_solve", "filter"):
                m[key] = statistics.median(r[key] for r in runs)
            measured[f"{name}/{weights}"] = m
            verdict = "yes" if m["clean"] else "no: " + "; ".join(m["failures"])
            rows.append(
                f"| {name} | {weights} | {m['time_weights']:.2f} s | {m['time_solve']:.2f} s | "
                f"{m['filter']:.2f} s | {m['repaired']} | {m['folds']} | "
                f"{m['head_proportion']:.2f} | {verdict} |"
            )
    table = (
        "| character | weights | weights phase | solve (with repair) | filter | folds repaired "
        "| folds left | head proportion | checks of the real characters |\n"
        "|---|---|---:|---:|---:|---:|---:|---:|---|\n" + "\n".join(rows) + "\n"
    )
    return table, measured


def asset(vertices: int) -> Path:
    path = CACHE / f"hero_rigged_{vertices // 1000}k.glb"
    if not path.is_file():
        from sdstylize import procedural, rigged

        CACHE.mkdir(parents=True, exist_ok=True)
        rigged.export(procedural.humanoid("A", target_vertices=vertices), path, "mixamo")
    return path


def run(script: str, *args: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", script, *args], capture_output=True, text=True, check=True
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--vertices", type=int, default=26000)
    args = parser.parse_args()
    source = asset(args.vertices)
    out = CACHE / "hero_rigged_sd.glb"
    alone, path, phases = [], [], []
    for _ in range(args.runs):  # interleaved: the machine's load hits both alike
        alone.append(run(_FILTER_ALONE, str(source))["seconds"])
        measured = run(_GLTF_PATH, str(source), str(out))
        path.append(measured["seconds"])
        phases.append(measured["timings"])
    from sdstylize import gltf as gl

    vertices = len(gl.skinned_mesh(gl.Document.load(source)).vertices)
    result = {
        "vertices": vertices,
        "runs": args.runs,
        "filter_alone": statistics.median(alone),
        "gltf_path": statistics.median(path),
        "phases": {k: statistics.median(p[k] for p in phases) for k in phases[0]},
        "all": {"filter_alone": alone, "gltf_path": path},
    }
    ratio = result["gltf_path"] / result["filter_alone"]
    phase = result["phases"]
    table = (
        "| rigged character | vertices | filter alone | glTF path | ratio (bound 1.3) | read | "
        "map | filter | write | save |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
        f"| procedural biped, Mixamo rig, walk and wave | {vertices:,} | "
        f"{result['filter_alone']:.2f} s | {result['gltf_path']:.2f} s | {ratio:.2f} | "
        f"{phase['read']:.3f} s | {phase['map']:.3f} s | {phase['filter']:.2f} s | "
        f"{phase['write']:.3f} s | {phase['save']:.3f} s |\n"
    )
    characters = {f"procedural biped, {vertices:,} vertices": source}
    if (anny := makehuman()) is not None:
        characters["MakeHuman body, 12,272 vertices"] = anny
    weights, result["weights"] = weights_table(characters)
    (REPO / "bench" / "rig.json").write_text(json.dumps(result, indent=2) + "\n")
    (REPO / "bench" / "rig.md").write_text(
        f"Medians of {args.runs} fresh processes each (`bench/rig.py`).\n\n{table}\n"
        f"Skin weights against heat weights (medians of 3 runs):\n\n{weights}"
    )
    update_section(README_BEGIN, README_END, table)
    update_section(WEIGHTS_BEGIN, WEIGHTS_END, weights)
    print(table)
    print(weights)
    if ratio > BOUND:
        sys.exit(f"the glTF path takes {ratio:.2f} times the filter alone (bound {BOUND})")


if __name__ == "__main__":
    main()
