"""Benchmark (issue 17): the default search on a broad object set with a held-out test part.

    .venv/bin/python bench/bench_search_broad.py --random-urdfs DIR [--part test|dev|all]
        [--rows power3,power4,precision3] [--seeds 10] [--mus 0.3,0.5] [--threads 2]
        [--certify-seconds 120] [--long-factor 8] [--json out.json] [--write] [--list]

DIR is `pybullet_data/random_urdfs` of a pybullet installed into a separate venv (a benchmark
input only, never a dependency of grasp-tool or its tests; bench/README.md):

    python3 -m venv bench/.venv-bench && bench/.venv-bench/bin/pip install pybullet
    bench/.venv-bench/bin/python -c "import pybullet_data; print(pybullet_data.getDataPath())"

Objects: the 3 built-ins, the 3 YCB scans of tests/data/ycb and 34 of pybullet's random
objects (NNN/NNN.obj, drawn by a fixed seed; each scaled so that its largest bounding-box side
is 0.15 m). The 40 are split once, by a fixed seed, into a development part (20 objects, which
one may tune on) and a test part (20, reported, never tuned on); --list prints the split.
Every object: 2000 samples (seed 0), L1 GWS, 8 cone edges.

Rows, per object and mu, each with --seeds seeds of the default strategy (its default budget):
- power3: 3 contacts, power. Best known: the certificate (certify=True, seed 0, at most
  --certify-seconds) where it completes, else the best of every run including one run at
  --long-factor x the default budget.
- power4: 4 contacts, power; precision3: 3 contacts, precision. Best known: the best of every
  run including one at --long-factor x the default budget (precision3: that one only with
  --long-precision, but always one of the former search, precision_share=0, at --long-factor x
  4000; with --before also --seeds runs of the former search at its budget of 4000, reported
  beside the default).
Reported: the mean's and the worst seed's gap to the best known (relative; positive = worse),
CV (std / mean) and the median wall time of a run on --threads threads, of the search over the
sample (each run's best before the surface refinement: the certificate bounds that, and the
issue's targets are on it); beside it the refined result (what optimize returns) against the
best refined run of the row (before 2026-12-22 14:00 the table compared refined runs with the
certificate's optimum over the sample, which mixed the two). --write puts the table
into docs/benchmarks.md (one block per part and row kind).
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import pathlib
import statistics
import sys
import time

import numpy as np

import grasp_tool as gt

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bench_docs import write_section  # noqa: E402
from bench_search import BUILTINS, SCANS, YCB, machine  # noqa: E402

SELECT_SEED = 17   # draws the random objects
SPLIT_SEED = 1017  # splits the 40 objects into dev and test
RANDOM_COUNT = 34
ACROSS = 0.15      # m, the largest bounding-box side after scaling
# The default budgets (docs/search.md) the long runs multiply.
DEFAULT_BUDGET = {"power3": 16000, "power4": 16000, "precision3": None}
ROWS = {"power3": (3, "power"), "power4": (4, "power"), "precision3": (3, "precision")}


def obj_extent(path: pathlib.Path) -> float:
    """Largest bounding-box side of an OBJ's vertices (file units)."""
    v = [list(map(float, line.split()[1:4])) for line in path.read_text().splitlines()
         if line.startswith("v ")]
    v = np.asarray(v)
    return float((v.max(axis=0) - v.min(axis=0)).max())


def object_set(random_urdfs: pathlib.Path):
    """[(name, path or built-in name, scale or None)], the 40 objects in a fixed order."""
    objs = [(b, b, None) for b in BUILTINS] + [(s, str(YCB / f"{s}.stl"), None) for s in SCANS]
    order = np.random.default_rng(SELECT_SEED).permutation(1000)
    for i in order[:RANDOM_COUNT]:
        p = random_urdfs / f"{i:03d}" / f"{i:03d}.obj"
        objs.append((f"random_{i:03d}", str(p), ACROSS / obj_extent(p)))
    return objs


def split(objs):
    """(dev, test): a fixed-seed permutation of the 40, the first half dev."""
    perm = np.random.default_rng(SPLIT_SEED).permutation(len(objs))
    half = len(objs) // 2
    return [objs[i] for i in sorted(perm[:half])], [objs[i] for i in sorted(perm[half:])]


def load(entry):
    _, src, scale = entry
    return gt.load_object(src, samples=2000, seed=0, scale=scale)


def run(obj, contacts, grasp, mu, seed, threads, budget=None, **kw):
    t0 = time.perf_counter()
    r = gt.optimize(obj, contacts=contacts, mu=mu, grasp=grasp, seed=seed, threads=threads,
                    budget=budget, **kw)
    return r, time.perf_counter() - t0


def qualities(r):
    """(over the sample, refined): the search's best over the sample (before the surface
    refinement) and what optimize returns (refined on the mesh when the refinement won)."""
    if not r.found:
        return None, None
    ref = r.refinement
    sample = ref.unrefined.quality if ref is not None and ref.unrefined is not None else r.best.quality
    return sample, r.best.quality


def gap_stats(qs, best, sign, seeds):
    """Mean and worst relative gap to best (positive = worse) and CV of one row's runs."""
    q = np.array(qs, dtype=float)
    gaps = sign * (best - q) / abs(best)
    return {"mean_gap": float(gaps.mean()) if len(qs) == seeds else 1.0,
            "worst_gap": float(gaps.max()) if len(qs) == seeds else 1.0,
            "cv": float(q.std(ddof=1) / abs(q.mean())) if len(q) > 1 else 0.0}


def row(entry, obj, kind, mu, a):
    """One row. The issue's targets are on the search over the sample: its best before the
    surface refinement, against the best known over the same sample (the certificate's
    optimum where it completes). What optimize returns (refined on the mesh) is reported
    beside, against the best refined result of the row's runs: a refined grasp lies off the
    sample, so no certificate over the sample bounds it."""
    contacts, grasp = ROWS[kind]
    sign = 1.0 if grasp == "power" else -1.0  # larger sign * quality is better
    runs = []
    for seed in range(a.seeds):
        r, wall = run(obj, contacts, grasp, mu, seed, a.threads)
        sq, rq = qualities(r)
        runs.append({"quality": sq, "refined": rq, "seconds": wall,
                     "evaluations": r.stats.evaluations})
    qs = [x["quality"] for x in runs if x["quality"] is not None]
    rqs = [x["refined"] for x in runs if x["refined"] is not None]
    before = []
    if kind == "precision3" and a.before:  # the search before issue 17's precision seeding
        for seed in range(a.seeds):
            r, wall = run(obj, contacts, grasp, mu, seed, a.threads, budget=4000, precision_share=0)
            before.append({"quality": qualities(r)[0], "seconds": wall})
    source, extra = "runs", [x["quality"] for x in before if x["quality"] is not None]
    certified = None
    if kind == "power3":
        r, wall = run(obj, contacts, grasp, mu, 0, a.threads, certify=True,
                      certify_seconds=a.certify_seconds)
        c = r.certificate
        if r.found:
            extra.append(r.best.quality)
        if c.complete:
            source = f"certificate ({c.seconds:.1f} s)"
            certified = r.best.quality if r.found else None
    if certified is None and not (kind == "precision3" and not a.long_precision):
        budget = DEFAULT_BUDGET[kind] or runs[0]["evaluations"]
        r, wall = run(obj, contacts, grasp, mu, 1000, a.threads, budget=a.long_factor * budget)
        sq, _ = qualities(r)
        if sq is not None:
            extra.append(sq)
        source = f"best of runs + {a.long_factor}x run" if source == "runs" else source
    if kind == "precision3":  # a long run of the former search (random seeding)
        r, wall = run(obj, contacts, grasp, mu, 1001, a.threads, budget=a.long_factor * 4000,
                      precision_share=0)
        sq, _ = qualities(r)
        if sq is not None:
            extra.append(sq)
        source = ("best of runs + " + (f"{a.long_factor}x default run + " if a.long_precision else "")
                  + f"{a.long_factor}x4000 run of the former search")
    out = {"object": entry[0], "kind": kind, "mu": mu, "runs": runs, "source": source,
           "load": os.getloadavg()[0]}
    every = qs + extra
    if not every:
        out["best_known"] = None
        return out
    # The certificate's optimum is the best over the sample: no run can beat it (a run that
    # did would be a bug, and would show as a negative gap).
    best = certified if certified is not None else max(every, key=lambda q: sign * q)
    out.update({"best_known": best, "found": len(qs), **gap_stats(qs, best, sign, a.seeds),
                "seconds": float(statistics.median(x["seconds"] for x in runs)),
                "evaluations": float(np.mean([x["evaluations"] for x in runs]))})
    if rqs:
        rbest = max(rqs + [best], key=lambda q: sign * q)
        out["refined"] = {"best": rbest, **gap_stats(rqs, rbest, sign, a.seeds)}
    qb = [x["quality"] for x in before if x["quality"] is not None]
    if qb:
        out["before"] = {**gap_stats(qb, best, sign, a.seeds),
                         "seconds": float(statistics.median(x["seconds"] for x in before))}
    return out


def summary(xs, worst_count=False):
    """Counts and extremes of gap_stats() dicts: how many rows meet the targets."""
    text = (f"mean within 1%: {sum(x['mean_gap'] <= 0.01 for x in xs)}/{len(xs)}, CV at most 1%: "
            f"{sum(x['cv'] <= 0.01 for x in xs)}/{len(xs)}")
    if worst_count:
        text += f", worst seed within 3%: {sum(x['worst_gap'] <= 0.03 for x in xs)}/{len(xs)}"
    return (text + f"; worst mean gap {100 * max(x['mean_gap'] for x in xs):.2f}%, worst seed "
            f"{100 * max(x['worst_gap'] for x in xs):.2f}%, largest CV {100 * max(x['cv'] for x in xs):.2f}%")


def table(rows, kind):
    with_before = any("before" in r for r in rows)
    lines = ["| object | mu | best known | from | mean gap | worst seed | CV | median s | evals | load |"
             " refined: best | mean gap | worst | CV |"
             + (" before: mean gap | worst | CV | median s |" if with_before else ""),
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|" + ("---|---|---|---|" if with_before else "")]
    for r in rows:
        if r.get("best_known") is None:
            lines.append(f"| {r['object']} | {r['mu']:g} | none found | | | | | | | {r['load']:.1f} |")
            continue
        lines.append(f"| {r['object']} | {r['mu']:g} | {r['best_known']:.5g} | {r['source']} | "
                     f"{100 * r['mean_gap']:.2f}% | {100 * r['worst_gap']:.2f}% | {100 * r['cv']:.2f}% | "
                     f"{r['seconds']:.2f} | {r['evaluations']:.0f} | {r['load']:.1f} |"
                     + (f" {r['refined']['best']:.5g} | {100 * r['refined']['mean_gap']:.2f}% | "
                        f"{100 * r['refined']['worst_gap']:.2f}% | {100 * r['refined']['cv']:.2f}% |"
                        if "refined" in r else " | | | |")
                     + (f" {100 * r['before']['mean_gap']:.2f}% | {100 * r['before']['worst_gap']:.2f}% | "
                        f"{100 * r['before']['cv']:.2f}% | {r['before']['seconds']:.2f} |"
                        if "before" in r else ""))
    done = [r for r in rows if r.get("best_known") is not None]
    if done:
        targets = (f"mean within 1%: {sum(r['mean_gap'] <= 0.01 for r in done)}/{len(done)} rows, "
                   f"CV at most 1%: {sum(r['cv'] <= 0.01 for r in done)}/{len(done)}")
        if kind == "power3":
            targets += (f", worst seed within 3%: {sum(r['worst_gap'] <= 0.03 for r in done)}/{len(done)}, "
                        f"median time at most 2 s: {sum(r['seconds'] <= 2.0 for r in done)}/{len(done)}")
        targets += (f"; worst mean gap {100 * max(r['mean_gap'] for r in done):.2f}%, "
                    f"worst seed {100 * max(r['worst_gap'] for r in done):.2f}%, "
                    f"largest CV {100 * max(r['cv'] for r in done):.2f}%, median of the median "
                    f"times {statistics.median(r['seconds'] for r in done):.2f} s.")
        lines += ["", "Targets met (the search over the sample): " + targets]
        rf = [r["refined"] for r in done if "refined" in r]
        if rf:
            lines += ["", "Refined (what optimize returns, against the best refined run of its row): "
                          + summary(rf, worst_count=True) + "."]
        b = [r["before"] for r in done if "before" in r]
        if b:
            lines += ["", "Before (precision_share=0, budget 4000: the search before the precision "
                          "seeding), same rows and best known: " + summary(b) + ", median of the median "
                          f"times {statistics.median(x['seconds'] for x in b):.2f} s."]
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--random-urdfs", type=pathlib.Path, required=True)
    ap.add_argument("--part", choices=["test", "dev", "all"], default="test")
    ap.add_argument("--rows", default="power3,power4,precision3")
    ap.add_argument("--objects", default=None, help="only these names (comma-separated)")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--mus", default="0.3,0.5")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--certify-seconds", type=float, default=120.0)
    ap.add_argument("--long-factor", type=int, default=8)
    ap.add_argument("--json", default=None)
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--list", action="store_true", help="print the split and exit")
    ap.add_argument("--long-precision", action="store_true",
                    help="precision3: also a long run of the default (slow; off: only the former search's)")
    ap.add_argument("--before", action="store_true",
                    help="precision3 rows: also the former search (precision_share=0, budget 4000)")
    a = ap.parse_args(argv)
    dev, test = split(object_set(a.random_urdfs))
    if a.list:
        print("dev: " + ", ".join(e[0] for e in dev))
        print("test: " + ", ".join(e[0] for e in test))
        return
    entries = {"dev": dev, "test": test, "all": dev + test}[a.part]
    if a.objects:
        keep = set(a.objects.split(","))
        entries = [e for e in entries if e[0] in keep]
    mus = [float(m) for m in a.mus.split(",")]
    kinds = a.rows.split(",")
    started = dt.datetime.now(dt.timezone.utc)
    info = machine()
    print(f"{started:%Y-%m-%d %H:%M} UTC, {info}", flush=True)
    # A reference measured in the same run: the built-in screwdriver's demo run (3 contacts,
    # power, mu 0.5, seed 0), at the start and at the end.
    demo = load(("screwdriver", "screwdriver", None))
    ref = [run(demo, 3, "power", 0.5, 0, a.threads)[1]]
    results = {k: [] for k in kinds}
    for entry in entries:
        obj = load(entry)
        for kind in kinds:
            for mu in mus:
                r = row(entry, obj, kind, mu, a)
                results[kind].append(r)
                if r.get("best_known") is not None:
                    print(f"{kind:10s} {entry[0]:26s} mu {mu:g}: best {r['best_known']:.5g} ({r['source']}) "
                          f"mean gap {100 * r['mean_gap']:.2f}% worst {100 * r['worst_gap']:.2f}% "
                          f"cv {100 * r['cv']:.2f}% {r['seconds']:.2f} s load {r['load']:.1f}", flush=True)
                else:
                    print(f"{kind:10s} {entry[0]:26s} mu {mu:g}: nothing found", flush=True)
                if a.json:
                    pathlib.Path(a.json).write_text(json.dumps(results, indent=1))
    ref.append(run(demo, 3, "power", 0.5, 0, a.threads)[1])
    command = ("`nice .venv/bin/python bench/bench_search_broad.py --random-urdfs DIR "
               + " ".join(x for x in (argv if argv is not None else sys.argv[1:])
                          if not x.startswith("--random-urdfs") and x != str(a.random_urdfs)) + "`")
    for kind in kinds:
        contacts, grasp = ROWS[kind]
        text = (f"Measured {started:%Y-%m-%d %H:%M} UTC on {info}; load average at the end "
                f"{os.getloadavg()[0]:.1f}. Command: {command}. {a.part} part, {contacts} contacts, "
                f"{grasp}, 2000 samples, {a.seeds} seeds per row on {a.threads} threads, the "
                f"default budget. Gaps relative to the best known over the sample (positive = "
                f"worse) of each run's best over the sample, before the surface refinement; the "
                f"refined columns: what optimize returns, against the best refined run of the "
                f"row. Reference "
                f"measured in the same run: the built-in screwdriver's demo run (3 contacts, power, "
                f"mu 0.5, seed 0) took {ref[0]:.2f} s at the start and {ref[1]:.2f} s at the end.\n\n"
                + table(results[kind], kind))
        print(text)
        if a.write:
            write_section(f"bench_search_broad_{a.part}_{kind}",
                          f"Broad search benchmark (issue 17): {a.part} part, {kind}", text)


if __name__ == "__main__":
    main()
