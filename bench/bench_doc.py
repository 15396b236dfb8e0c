"""Writing a benchmark's block into docs/benchmarks.md (shared by the Python benchmarks)."""
from __future__ import annotations

import re
from pathlib import Path


def write_block(path: Path, begin: str, end: str, text: str, heading: str) -> None:
    """Replaces the text between the `begin` and `end` markers of `path`, or, when they are
    missing, puts the block under `heading` (appended as a new section if it is missing too)."""
    doc = path.read_text()
    block = f"{begin}\n{text}\n{end}"
    if begin in doc:
        doc = re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda _: block, doc, flags=re.S)
    elif heading + "\n" in doc:
        doc = doc.replace(heading + "\n", heading + "\n\n" + block + "\n", 1)
    else:
        doc = doc.rstrip("\n") + "\n\n" + heading + "\n\n" + block + "\n"
    path.write_text(doc)
