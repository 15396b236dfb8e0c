"""Figures of the contact regions (issue 20): region area per finger (cm^2) at fractions 0.5 and
0.8 for the power (and precision) optimum of each built-in object and YCB scan, and the time to
compute them, against the search that found the grasp (measured in the same run).

    .venv/bin/python bench/bench_regions.py [--samples 2000] [--repeats 5] [--write]

The grasp is the default strategy's optimum (seed 1, default budget, 2 threads). Region times
are medians over the repeats of one contact_regions() call (which builds its kNN graph and the
grasp's hull); the search time is that of the one optimize() call. --write puts the table into
docs/regions.md and docs/benchmarks.md between the bench_regions markers.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import platform
import statistics
import sys
import time

import numpy as np

import grasp_tool as gt

ROOT = pathlib.Path(__file__).resolve().parents[1]
YCB = ROOT / "tests" / "data" / "ycb"
OBJECTS = ["screwdriver", "hammer", "tweezers", "043_phillips_screwdriver", "044_flat_screwdriver", "048_hammer"]
BEGIN, END = "<!-- bench_regions:begin -->", "<!-- bench_regions:end -->"


def load(name, samples):
    source = name if name in gt.builtin_objects() else YCB / f"{name}.stl"
    return gt.load_object(source, samples=samples)


def row(name, obj, grasp, mu, repeats, method="zones"):
    t = time.perf_counter()
    res = gt.optimize(obj, mu=mu, grasp=grasp, seed=1, threads=2)
    search = time.perf_counter() - t
    cells = []
    for fraction in (0.5, 0.8):
        times, cr = [], None
        for _ in range(repeats):
            cr = gt.contact_regions(obj, res, fraction=fraction, method=method)
            times.append(cr.seconds)
        areas = " / ".join(f"{1e4 * a:.2f}" for a in cr.areas)
        sizes = "/".join(str(len(r)) for r in cr.regions)
        cells.append((areas, sizes, statistics.median(times)))
    (a5, s5, t5), (a8, s8, t8) = cells
    return (f"| {name} | {grasp} | {mu:g} | {method} | {a5} ({s5}) | {a8} ({s8}) | "
            f"{1e3 * t5:.0f} / {1e3 * t8:.0f} | {1e3 * search:.0f} | {t5 / search:.2f} |")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--write", action="store_true")
    args = ap.parse_args(argv)
    load0 = os.getloadavg()[0]
    lines = ["| object | grasp | mu | method | area per finger at 0.5, cm^2 (samples) | at 0.8 | "
             "regions ms (0.5 / 0.8) | search ms | regions / search |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in OBJECTS:
        obj = load(name, args.samples)
        for grasp, mu, method in (("power", 0.5, "zones"), ("power", 0.5, "hausdorff"),
                                  ("power", 0.3, "zones"), ("precision", 0.5, "zones")):
            lines.append(row(name, obj, grasp, mu, args.repeats, method))
            print(lines[-1], flush=True)
    header = (f"Measured {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on "
              f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, load average "
              f"{load0:.1f} at the start and {os.getloadavg()[0]:.1f} at the end (a shared machine); "
              f"`{' '.join(['.venv/bin/python', 'bench/bench_regions.py'] + (argv or sys.argv[1:]))}`, "
              f"{args.samples} samples, grasp_tool {gt.__version__}.")
    text = "\n".join([header, ""] + lines)
    print(text)
    if args.write:
        for doc in (ROOT / "docs" / "regions.md", ROOT / "docs" / "benchmarks.md"):
            s = doc.read_text()
            i, j = s.index(BEGIN) + len(BEGIN), s.index(END)
            doc.write_text(s[:i] + "\n" + text + "\n" + s[j:])


if __name__ == "__main__":
    main()
