"""Benchmark (issue 17): a default run on dense samples against 2000 samples, in one run.

    .venv/bin/python bench/bench_dense.py [--object tests/data/ycb/048_hammer.stl]
        [--samples 2000,20000] [--mu 0.5] [--threads 2]

One default search (3 contacts, power, L1, seed 0) per sample count; prints wall time, epsilon,
evaluations and the load average (docs/benchmarks.md, "Dense samples").
"""
import argparse
import os
import time

import grasp_tool as gt


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", default="tests/data/ycb/048_hammer.stl")
    ap.add_argument("--samples", default="2000,20000")
    ap.add_argument("--mu", type=float, default=0.5)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    print("| samples | wall s | epsilon | evaluations | load |\n|---|---|---|---|---|")
    for k in [int(x) for x in a.samples.split(",")]:
        obj = gt.load_object(a.object, samples=k, seed=0)
        t = time.perf_counter()
        r = gt.optimize(obj, mu=a.mu, seed=0, threads=a.threads)
        wall = time.perf_counter() - t
        print(f"| {k} | {wall:.2f} | {r.best.quality:.6f} | {r.stats.evaluations} | {os.getloadavg()[0]:.1f} |",
              flush=True)


if __name__ == "__main__":
    main()
