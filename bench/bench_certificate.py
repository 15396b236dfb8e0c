"""Benchmark (issue 17): time to a complete certificate of optimality over the sample.

    .venv/bin/python bench/bench_certificate.py [--objects hammer,048_hammer] [--mus 0.3,0.5]
        [--samples 500,1000,2000,4000] [--threads 2] [--limit 600] [--json out.json] [--write]

For every object (built-ins by name, YCB scans by file stem), mu and sample count: one default
search (seed 0, default budget) then its certificate (optimize(..., certify=True)), 3 contacts,
power, L1, 8 cone edges. Reports the search's and the certificate's wall time, whether the
certificate completed (within --limit seconds), whether it improved on the search, the gap of
the search's grasp to the certified optimum, and the certificate's evaluations. --write puts
the table into docs/benchmarks.md between the bench_certificate markers.
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import pathlib
import sys

import grasp_tool as gt

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bench_docs import write_section  # noqa: E402
from bench_search import BUILTINS, SCANS, YCB, machine  # noqa: E402

def load(name, samples):
    path = YCB / f"{name}.stl"
    return gt.load_object(path if path.exists() else name, samples=samples, seed=0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", default=",".join(BUILTINS + SCANS))
    ap.add_argument("--mus", default="0.3,0.5")
    ap.add_argument("--samples", default="500,1000,2000,4000")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--limit", type=float, default=600.0, help="certificate time limit, s")
    ap.add_argument("--json", default=None)
    ap.add_argument("--write", action="store_true")
    a = ap.parse_args(argv)
    head = (f"Measured {dt.datetime.now(dt.timezone.utc):%Y-%m-%d %H:%M} UTC on {machine()}; "
            f"{a.threads} threads, command `.venv/bin/python bench/bench_certificate.py "
            f"--objects {a.objects} --mus {a.mus} --samples {a.samples} --threads {a.threads}`.")
    print(head, flush=True)
    rows = []
    lines = ["| object | mu | samples | search s | certificate s | complete | search gap | improved | cert. evaluations | load |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name in a.objects.split(","):
        for k in [int(x) for x in a.samples.split(",")]:
            obj = load(name, k)
            for mu in [float(x) for x in a.mus.split(",")]:
                plain = gt.optimize(obj, mu=mu, seed=0, threads=a.threads)
                res = gt.optimize(obj, mu=mu, seed=0, threads=a.threads, certify=True,
                                  certify_seconds=a.limit)
                c = res.certificate
                assert plain.best.indices.tolist() == res.ggl.indices[0].tolist() or c.improved
                gap = (res.best.quality - plain.best.quality) / res.best.quality
                row = {"object": name, "mu": mu, "samples": k, "search_seconds": res.stats.seconds,
                       "certificate_seconds": c.seconds, "complete": c.complete, "gap": gap,
                       "upper_bound": c.upper_bound, "epsilon": res.best.quality,
                       "improved": c.improved, "evaluations": c.evaluations, "pairs": c.pairs,
                       "load": os.getloadavg()[0]}
                rows.append(row)
                lines.append(f"| {name} | {mu} | {k} | {row['search_seconds']:.2f} | {c.seconds:.2f} | "
                             f"{'yes' if c.complete else 'no (bound %.4g)' % c.upper_bound} | "
                             f"{100 * gap:.2f}% | {'yes' if c.improved else 'no'} | {c.evaluations} | "
                             f"{row['load']:.1f} |")
                print(lines[-1], flush=True)
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(rows, indent=1))
    if a.write:
        write_section("bench_certificate", "Certificate (issue 17)", head + "\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
