"""Batch throughput (issue 19): objects per minute of `grasp_tool.batch` on the local cores,
the process pool against a Dask LocalCluster, for the YCB test scans and pybullet's random objects.

Run from the repository root:

    .venv/bin/python bench/bench_batch.py --random-urdfs DIR [--count 100] [--repeats 2] [--write]

DIR is `pybullet_data/random_urdfs` of a pybullet installed into a separate venv (a benchmark
input only, never a dependency of grasp-tool or its tests):

    python3 -m venv build/venv-pybullet && build/venv-pybullet/bin/pip install pybullet
    build/venv-pybullet/bin/python -c "import pybullet_data; print(pybullet_data.getDataPath())"

Its objects NNN/NNN.obj are taken in order with the scale their URDFs give (0.015). Each
repeat runs every set with both executors (the order alternates between repeats, so load
drift hits both), each into a fresh output folder; the wall time includes starting the pool
or cluster. --write puts the table into docs/benchmarks.md between its markers.
"""
import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import grasp_tool

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- bench_batch:begin -->", "<!-- bench_batch:end -->"
OPTIONS = {"samples": 500, "budget": 2000, "visuals": False, "seed": 0}
MODES = {"pool": None, "Dask LocalCluster": "local"}


def cpu() -> str:
    out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    names = [line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name:")]
    return names[0] if names else platform.processor() or "unknown CPU"


def load() -> str:
    return ", ".join(f"{x:.1f}" for x in os.getloadavg())


def run(files, scheduler, workers, extra) -> tuple:
    with tempfile.TemporaryDirectory(prefix="bench_batch-") as out:
        start = time.perf_counter()
        doc = grasp_tool.batch(files, out, scheduler=scheduler, workers=workers, progress=False,
                               **OPTIONS, **extra)
        wall = time.perf_counter() - start
    if doc["counts"]["done"] != len(files):
        sys.exit(f"bench_batch: expected {len(files)} objects done, got {json.dumps(doc['counts'])}")
    return wall, [r["results"][0]["quality"] for r in doc["objects"]]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--random-urdfs", type=Path, required=True, help="pybullet_data/random_urdfs")
    ap.add_argument("--count", type=int, default=100, help="random objects (default 100)")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = ap.parse_args(argv)

    ycb = sorted(str(p) for p in (ROOT / "tests" / "data" / "ycb").iterdir() if p.suffix in (".stl", ".obj"))
    random = [str(p / f"{p.name}.obj") for p in sorted(args.random_urdfs.iterdir()) if (p / f"{p.name}.obj").is_file()]
    if len(random) < args.count:
        sys.exit(f"bench_batch: {args.random_urdfs}: expected {args.count} objects NNN/NNN.obj, found {len(random)}")
    sets = {"YCB test scans (tests/data/ycb)": (ycb, {}),
            f"pybullet random_urdfs 000-{args.count - 1:03d}": (random[:args.count], {"scale": 0.015})}
    started, load_start = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), load()
    walls = {(s, m): [] for s in sets for m in MODES}
    agree = {s: True for s in sets}
    for r in range(args.repeats):
        for name, (files, extra) in sets.items():
            qualities = {}
            for mode in (list(MODES) if r % 2 == 0 else list(MODES)[::-1]):
                wall, qualities[mode] = run(files, MODES[mode], args.workers, extra)
                walls[name, mode].append(wall)
                print(f"repeat {r + 1} {name} {mode}: {wall:.1f} s, {60 * len(files) / wall:.1f} objects/min "
                      f"(load {load()})", file=sys.stderr)
            agree[name] &= len(set(map(tuple, qualities.values()))) == 1
    load_end = time.strftime("%H:%M UTC", time.gmtime()), load()

    lines = [BEGIN,
             f"Measured {started} on {cpu()} ({os.cpu_count()} cores, shared with other jobs), "
             f"Python {platform.python_version()}, grasp_tool {grasp_tool.__version__}; load average "
             f"{load_start} at the start, {load_end[1]} at the end ({load_end[0]}).", "",
             f"Command (from the repository root): `.venv/bin/python bench/bench_batch.py --random-urdfs DIR "
             f"--count {args.count} --repeats {args.repeats} --workers {args.workers}"
             f"{' --write' if args.write else ''}`", "",
             f"- `grasp_tool.batch` with {args.workers} workers (each search single-threaded), options "
             f"{', '.join(f'{k}={v}' for k, v in OPTIONS.items())} (3 contacts, power grasp, mu 0.5), each "
             "run into a fresh folder; wall time from the call to its return (starting the pool or the "
             "cluster included). Median over the repeats; the ratio is per repeat, same set, back to back.",
             "- \"same\": both executors gave the same quality for every object.", "",
             "| set | objects | executor | median wall s | objects / min | / pool | same |", "|---|---|---|---|---|---|---|"]
    for name, (files, _) in sets.items():
        for mode in MODES:
            wall = statistics.median(walls[name, mode])
            ratio = statistics.median(p / w for p, w in zip(walls[name, "pool"], walls[name, mode]))
            lines.append(f"| {name} | {len(files)} | {mode} | {wall:.1f} | {60 * len(files) / wall:.1f} | "
                         f"{ratio:.2f}x | {'yes' if agree[name] else 'NO'} |")
    lines.append(END)
    block = "\n".join(lines)
    print(block)
    if args.write:
        doc = ROOT / "docs" / "benchmarks.md"
        text = doc.read_text()
        if BEGIN in text:
            text = text.split(BEGIN)[0] + block + text.split(END, 1)[1]
        else:
            text = text.rstrip("\n") + "\n\n## Batch (issue 19)\n\n" + block + "\n"
        doc.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
