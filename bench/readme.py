"""The README sections that `make bench` writes: the text between a pair of marker comments."""

from __future__ import annotations

from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def update_section(begin: str, end: str, markdown: str) -> None:
    """Replace what stands between the markers `begin` and `end` of the README (if both are
    there) by `markdown`."""
    text = README.read_text()
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        _, tail = rest.split(end, 1)
        README.write_text(f"{head}{begin}\n{markdown}{end}{tail}")
