"""Live-assistance latency through Python (issue 12): ``AssistSession.update()`` per frame for
3, 4 and 5 fingers on the built-in screwdriver, beside ``update_raw()`` (the binding's dict,
no Python objects) in the same run; frames as in bench/bench_assist.cpp (fingertips walked
0-3 cm along the surface from an optimal grasp, normal forces 0.3-1.5 N).

    .venv/bin/python bench/bench_assist.py [--frames N] [--write docs/benchmarks.md]
"""
from __future__ import annotations

import argparse
import datetime
import os
import re
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "py"))
import grasp_tool as gt  # noqa: E402
from test_assist import walk  # noqa: E402  (fingertips walked along the surface)

BEGIN, END = "<!-- bench_assist_py:begin -->", "<!-- bench_assist_py:end -->"


def timed(call, frames, count):
    """Per-call wall times (s) and the median process CPU time per call."""
    wall, cpu = [], []
    for k in range(count):
        p, f = frames[k % len(frames)]
        c0, t0 = time.thread_time(), time.perf_counter()
        call(p, f)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
    return wall, cpu


def pct(v, q):
    v = sorted(v)
    return v[min(len(v) - 1, int(np.ceil(q * len(v))) - 1)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10000)
    ap.add_argument("--write", type=Path, default=None)
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    obj = gt.load_object("screwdriver", samples=1500, seed=3)
    rows = []
    for n in (3, 4, 5):
        res = gt.optimize(obj, contacts=n, budget=4000, seed=1, threads=1)
        s = gt.AssistSession(obj, res)
        rng = np.random.default_rng(42 + n)
        frames = [(np.array([walk(s, q, rng.uniform(0, 0.03), rng) for q in res.best.points]),
                   rng.uniform(0.3, 1.5, size=n)) for _ in range(200)]
        for p, f in frames:
            s.update(p, f)  # warm-up
        wall, cpu = timed(lambda p, f: s.update(p, f), frames, args.frames)
        raw_wall, raw_cpu = timed(lambda p, f: s.update_raw(p, f), frames, args.frames)
        rows.append(dict(n=n, med=statistics.median(wall), p99=pct(wall, 0.99), max=max(wall),
                         cpu=statistics.median(cpu), cpu99=pct(cpu, 0.99),
                         raw=statistics.median(raw_cpu), raw99=pct(raw_cpu, 0.99)))
        print(f"{n} fingers: median {1e6 * rows[-1]['med']:.1f} us", file=sys.stderr)
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [f"Measured {now}, Python {sys.version.split()[0]}, numpy {np.__version__}; load average "
             f"{', '.join(f'{x:.1f}' for x in load0)} at the start, "
             f"{', '.join(f'{x:.1f}' for x in os.getloadavg())} at the end.", "",
             f"Command (from the repository root): `.venv/bin/python bench/bench_assist.py --frames {args.frames} "
             "--write docs/benchmarks.md`", "",
             f"Built-in screwdriver, {args.frames} frames per row (200 distinct, after a warm-up pass). "
             "`update()` returns an AssistFrame with numpy arrays and Suggestion objects; "
             "`update_raw()` the binding's dict (the C++ frame plus the array conversion). Wall: "
             "perf_counter around each call; CPU: the thread's CPU time.", "",
             "| fingers | update() wall median us | wall p99 us | wall max us | CPU median us | CPU p99 us | update_raw() CPU median us | CPU p99 us | update / update_raw |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['n']} | {1e6 * r['med']:.1f} | {1e6 * r['p99']:.1f} | {1e6 * r['max']:.0f} | "
                     f"{1e6 * r['cpu']:.1f} | {1e6 * r['cpu99']:.1f} | {1e6 * r['raw']:.1f} | "
                     f"{1e6 * r['raw99']:.1f} | {r['cpu'] / r['raw']:.2f}x |")
    lines += ["", "Target (issue 12, quiet machine): p99 <= 1 ms through Python for up to 5 fingers."]
    text = "\n".join(lines)
    if args.write:
        doc = args.write.read_text()
        doc = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: f"{BEGIN}\n{text}\n{END}", doc, flags=re.S)
        args.write.write_text(doc)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
