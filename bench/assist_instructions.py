"""Instructions per assist frame (issue 12), the repeatable figure on a shared machine:
runs ``bench_assist --sequence`` under callgrind, which counts the instructions of each
``AssistSession::update()`` call alone (the bench zeroes the counts before each frame and
dumps them after, through valgrind's client requests), and prints per row (object,
fingers) the median, p99 and max over the fixed 200-frame sequence, and which kind of frame
the most expensive ones are.

    .venv/bin/python bench/assist_instructions.py [--bench build/cpp/bench/bench_assist] [--out DIR]
"""
from __future__ import annotations

import argparse
import collections
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, max(0, -(-int(q * len(v) * 1000) // 1000) - 1))]


def dumps(out: Path):
    """Instruction totals of callgrind's per-frame dumps, in dump order."""
    files = sorted(out.glob("callgrind.out.*"), key=lambda f: int(f.name.rsplit(".", 1)[1]) if f.name.count(".") > 2 else 0)
    totals = []
    for f in files:
        if f.name.count(".") < 3:
            continue  # the final dump at exit (collection off)
        m = re.search(r"^(?:totals|summary):\s*(\d+)", f.read_text(), flags=re.M)
        totals.append(int(m.group(1)) if m else 0)
    return totals


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bench", type=Path, default=ROOT / "build/cpp/bench/bench_assist")
    ap.add_argument("--out", type=Path, default=None, help="keep the callgrind files here")
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="assist-callgrind-"))
    out.mkdir(parents=True, exist_ok=True)
    for f in out.glob("callgrind.out.*"):
        f.unlink()
    # The targets (a search per row) natively first: valgrind then only reads them.
    targets = out / "targets.txt"
    subprocess.run([str(args.bench), "--sequence", "--targets", str(targets)], capture_output=True, check=True)
    cmd = ["valgrind", "--tool=callgrind", "--dump-instr=no", f"--callgrind-out-file={out}/callgrind.out.%p",
           str(args.bench), "--sequence", "--targets", str(targets)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
    lines = proc.stdout.strip().splitlines()
    header, rows = lines[0].split("\t"), [dict(zip(lines[0].split("\t"), ln.split("\t"))) for ln in lines[1:]]
    ir = dumps(out)
    if len(ir) != len(rows):
        sys.exit(f"expected {len(rows)} callgrind dumps (one per frame), got {len(ir)} in {out}")
    groups = collections.defaultdict(list)
    for r, n in zip(rows, ir):
        r["ir"] = n
        groups[(r["object"], int(r["fingers"]))].append(r)
    print("| object | fingers | frames | instructions median | p99 | max | FC frames | the 5% most expensive: placement FC, measured FC, mean checked directions |")
    print("|---|---|---|---|---|---|---|---|")
    for (obj, n), g in groups.items():
        v = [r["ir"] for r in g]
        top = sorted(g, key=lambda r: -r["ir"])[: max(1, len(g) // 20)]
        pfc = sum(int(r["placement_force_closure"]) for r in top) / len(top)
        mfc = sum(int(r["force_closure"]) for r in top) / len(top)
        dirs = sum(int(r["directions"]) for r in top) / len(top)
        fc = sum(int(r["force_closure"]) for r in g) / len(g)
        print(f"| {obj} | {n} | {len(g)} | {statistics.median(v):,.0f} | {pct(v, 0.99):,} | {max(v):,} | "
              f"{100 * fc:.0f}% | {100 * pfc:.0f}%, {100 * mfc:.0f}%, {dirs:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
