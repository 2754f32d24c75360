"""`make corpus`: the real game characters of build/samples/corpus through the filter, as they come.

Each character is loaded exactly as its file is, stylized at the defaults with no skeleton
file, and measured by the four checks of sdstylize.quality. Writes the table between the
markers in README.md ("Real characters"), bench/corpus.json, and the contact sheet
docs/images/corpus.png (each character before, with the skeleton the filter embedded, and
after; bipeds from the front, quadrupeds from the side).

    .venv/bin/python bench/corpus.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from readme import update_section
from sdstylize import corpus, pictures, quality, render

REPO = Path(__file__).resolve().parents[1]
README_BEGIN, README_END = "<!-- corpus -->", "<!-- /corpus -->"
SHEET = REPO / "docs" / "images" / "corpus.png"
CELL = (200, 200)


def mark(ok: bool) -> str:
    return "yes" if ok else "**no**"


def row(character: corpus.Character, run: quality.Run) -> dict:
    q = run.quality
    result = {
        "name": character.name,
        "package": character.package,
        "format": character.format,
        "expected": character.template,
        "vertices": len(run.before),
        "faces": len(run.faces),
        "parts": int(quality.welded_parts(run.before, run.faces).max()) + 1,
        "seconds": round(run.seconds, 3),
        "error": run.error,
    }
    if q is not None:
        result |= {
            "template": q.template,
            "clean": q.clean,
            "seams_closed": q.seams_closed,
            "seam_gap": q.seam_gap,
            "parts_attached": q.parts_attached,
            "part_drift": q.part_drift,
            "no_folds": q.no_folds,
            "folds": q.folds,
            "reads_sd": q.reads_sd,
            "head_share_ratio": q.head_share_ratio,
            "head_proportion": q.head_proportion,
            "legs_share_ratio": q.legs_share_ratio,
            "failures": q.failures(),
        }
    return result


def quality_word(q: quality.Quality) -> str:
    return "clean" if q.clean else "not clean"


def refusal(error: str) -> str:
    """The filter's own message, without pymeshlab's wrapping and the advice that follows."""
    return error.split("SD Stylization: ", 1)[-1].split(": give ", 1)[0]


def table(rows: list[dict]) -> str:
    clean = sum(bool(r.get("clean")) for r in rows)
    lines = [
        f"{clean} of {len(rows)} clean ({clean / len(rows):.0%}; the target is 90%).",
        "",
        "| character | package | template expected / found | vertices | parts | seams closed "
        "| parts attached | no folds | reads SD | head share x | head proportion | legs share x "
        "| time (s) |",
        "|---|---|---|--:|--:|---|---|---|---|--:|--:|--:|--:|",
    ]
    for r in rows:
        if r["error"]:
            checks = "refused | | | | | | "
            found = "-"
        else:
            checks = (
                f"{mark(r['seams_closed'])} ({r['seam_gap']:.2g}) "
                f"| {mark(r['parts_attached'])} ({r['part_drift']:.2g}) "
                f"| {mark(r['no_folds'])} ({r['folds']}) | {mark(r['reads_sd'])} "
                f"| {r['head_share_ratio']:.2f} | {r['head_proportion']:.2f} "
                f"| {r['legs_share_ratio']:.2f}"
            )
            found = r["template"]
        lines.append(
            f"| {r['name']} | {r['package']} | {r['expected']} / {found} | {r['vertices']} "
            f"| {r['parts']} | {checks} | {r['seconds']:.2f} |"
        )
    refusals = [r for r in rows if r["error"]]
    failures = [r for r in rows if not r["error"] and not r["clean"]]
    if refusals or failures:
        lines += ["", "Failures:", ""]
        lines += [f"- {r['name']}: refused: {refusal(r['error'])}" for r in refusals]
        lines += [f"- {r['name']}: {'; '.join(r['failures'])}" for r in failures]
    longer = [r for r in rows if not r["error"] and not r["legs_share_ratio"] < 1]
    if longer:
        lines += ["", "Legs not shorter against the figure (legs share x at least 1):", ""]
        lines += [f"- {r['name']}: {r['legs_share_ratio']:.2f}" for r in longer]
    return "\n".join(lines) + "\n"


def refused_cell(message: str) -> np.ndarray:
    image = Image.new("RGB", CELL, "white")
    ImageDraw.Draw(image).text((10, CELL[1] // 2 - 7), message, fill=(160, 40, 40))
    return np.asarray(image)


def cells(character: corpus.Character, run: quality.Run) -> list[np.ndarray]:
    """The character before (with the filter's skeleton) and after, in the view its template
    reads best in; the input alone in the manifest's axes if the filter refused."""
    if run.skeleton is None:
        front = "+X" if character.up.endswith("Z") else "+Z"
        before = render.render(
            run.before, run.faces, "three_quarter", up=character.up, front=front, size=CELL
        )
        return [before, refused_cell("refused")]
    up, front = pictures.view_axes(run.skeleton)
    view = pictures.sweep_view(run.skeleton)
    bones = run.skeleton.drawable()
    return [
        render.render(run.before, run.faces, view, up=up, front=front, size=CELL, skeleton=bones),
        render.render(run.after, run.faces, view, up=up, front=front, size=CELL),
    ]


def main() -> None:
    folder = corpus.folder()
    rows, images, labels = [], [], []
    for character in corpus.CHARACTERS:
        run = quality.run(
            folder / character.file, expected_template=character.template, up=character.up
        )
        rows.append(row(character, run))
        verdict = "refused" if run.quality is None else quality_word(run.quality)
        images += cells(character, run)
        labels += [f"{character.name}", f"after: {verdict}"]
        print(f"{character.name}: {verdict} {rows[-1].get('failures') or rows[-1]['error'] or ''}")
    (REPO / "bench" / "corpus.json").write_text(json.dumps(rows, indent=1) + "\n")
    render.contact_sheet(images, labels, SHEET, columns=8)
    update_section(README_BEGIN, README_END, table(rows))


if __name__ == "__main__":
    main()
