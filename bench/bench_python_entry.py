"""Benchmark (issue 17): the Python entry points against scipy in the same run.

    .venv/bin/python bench/bench_python_entry.py [--sets 200] [--repeats 7] [--write]

6-D L1 grasp wrench sets of 3, 4 and 5 contacts (24, 32, 40 points; random grasps on 2000
area samples of the YCB hammer, mu 0.5, 8 cone edges, rho = radius): per call, the median over
--repeats interleaved passes of the mean time per set, of scipy.spatial.ConvexHull (qhull "Qt"),
grasp_tool.convex_hull with its defaults and with neighbors=False, volume=False, and of one
grasp_quality call against the scipy reference of tests/py/test_quality.py (the wrenches in
numpy, qhull, epsilon from the facets). --write puts the table into docs/benchmarks.md between
the bench_python_entry markers.
"""
from __future__ import annotations

import argparse
import datetime as dt
import os
import pathlib
import statistics
import sys
import time

import numpy as np
from scipy.spatial import ConvexHull

import grasp_tool as gt

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests" / "py"))
from bench_docs import write_section  # noqa: E402
from bench_search import YCB, machine  # noqa: E402
from test_quality import ref_primitive_wrenches, ref_quality  # noqa: E402  (the scipy reference)

def wrench_set(obj, idx, mu, m=8):
    return np.ascontiguousarray(ref_primitive_wrenches(obj.samples.points[idx], obj.samples.normals[idx],
                                                       mu, m, obj.radius, obj.center_of_mass))


def per_call(fn, items):
    t = time.perf_counter()
    for x in items:
        fn(x)
    return (time.perf_counter() - t) / len(items)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sets", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args(argv)
    obj = gt.load_object(YCB / "048_hammer.stl", samples=2000, seed=0)
    rng = np.random.default_rng(0)
    mu, rho = 0.5, float(obj.radius)
    head = (f"Measured {dt.datetime.now(dt.timezone.utc):%Y-%m-%d %H:%M} UTC on {machine()}; command "
            f"`.venv/bin/python bench/bench_python_entry.py --sets {a.sets} --repeats {a.repeats}`. "
            "Microseconds per call, medians of the interleaved passes; ratio = scipy / ours.")
    print(head, flush=True)
    lines = ["| contacts | points | scipy ConvexHull Qt | convex_hull() | ratio | convex_hull(neighbors=False, volume=False) | ratio | scipy reference quality | grasp_quality() | ratio | load |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for n in (3, 4, 5):
        grasps = [rng.choice(len(obj.samples.points), n, replace=False) for _ in range(a.sets)]
        sets = [wrench_set(obj, g, mu) for g in grasps]
        contacts = [(obj.samples.points[g], obj.samples.normals[g]) for g in grasps]
        fns = {
            "scipy": (lambda p: ConvexHull(p, qhull_options="Qt"), sets),
            "ours": (gt.convex_hull, sets),
            "ours_bare": (lambda p: gt.convex_hull(p, neighbors=False, volume=False), sets),
            "ref_q": (lambda c: ref_quality(c[0], c[1], mu, 8, rho, obj.center_of_mass, "L1"), contacts),
            "ours_q": (lambda c: gt.grasp_quality(c[0], c[1], mu=mu, torque_scale=rho,
                                                  center=obj.center_of_mass), contacts),
        }
        for fn, items in fns.values():  # warm-up
            per_call(fn, items[:10])
        times = {k: [] for k in fns}
        for _ in range(a.repeats):
            for k, (fn, items) in fns.items():
                times[k].append(per_call(fn, items))
        med = {k: statistics.median(v) * 1e6 for k, v in times.items()}
        lines.append(f"| {n} | {8 * n} | {med['scipy']:.1f} | {med['ours']:.1f} | {med['scipy'] / med['ours']:.1f}x | "
                     f"{med['ours_bare']:.1f} | {med['scipy'] / med['ours_bare']:.1f}x | {med['ref_q']:.1f} | "
                     f"{med['ours_q']:.1f} | {med['ref_q'] / med['ours_q']:.1f}x | {os.getloadavg()[0]:.1f} |")
        print(lines[-1], flush=True)
    if a.write:
        write_section("bench_python_entry", "Python entry points (issue 17)", head + "\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
