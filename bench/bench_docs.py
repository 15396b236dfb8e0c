"""Writes a benchmark's table into docs/benchmarks.md between its markers
(<!-- NAME:begin --> ... <!-- NAME:end -->), appending a section with `heading` the first time."""
from __future__ import annotations

import pathlib

DOC = pathlib.Path(__file__).resolve().parents[1] / "docs" / "benchmarks.md"


def write_section(name: str, heading: str, text: str, doc: pathlib.Path = DOC) -> None:
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    s = doc.read_text()
    if begin in s and end in s:
        s = s[:s.index(begin) + len(begin)] + "\n" + text + s[s.index(end):]
    else:
        s += f"\n## {heading}\n\n{begin}\n{text}{end}\n"
    doc.write_text(s)
