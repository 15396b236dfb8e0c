"""Benchmark (issue 17, "The surface, not the sample"): quality against sample count, with and
without the surface refinement (docs/search.md, "Surface refinement").

    .venv/bin/python bench/bench_refine.py [--samples 500,2000,8000,16000] [--mus 0.5]
        [--objects dev|test|NAME,NAME] [--threads 2] [--json out.json] [--write]

Per object, mu and sample count: one default run (3 contacts, power, L1, seed 0, the default
budget) with ``refine=True``; its unrefined best (``result.refinement.unrefined``, the search's
grasp over the sample) is the "without" column, the refined one the "with" column, both
confirmed by scipy's qhull on the contacts' primitive wrenches. "best" is the best epsilon over
every run of the object and mu (the largest sample count with refinement, mostly). The default
is the 2000-sample run with refinement; its gap to the best is reported per row.

Objects: the repository's (built-ins and YCB scans) on both sides of docs/search.md's split:
development part (tune here) tweezers, 043_phillips_screwdriver, 044_flat_screwdriver,
048_hammer; test part (reported, never tuned on) screwdriver, hammer. The random_urdfs objects
(bench/bench_search_broad.py, pybullet in bench/.venv-bench) are not included.
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import pathlib
import sys
import time

import numpy as np
from scipy.spatial import ConvexHull

import grasp_tool as gt

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from bench_docs import write_section  # noqa: E402
from bench_search import YCB, machine  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests" / "py"))
from test_quality import ref_primitive_wrenches  # noqa: E402

DEV = ["tweezers", "043_phillips_screwdriver", "044_flat_screwdriver", "048_hammer"]
TEST = ["screwdriver", "hammer"]


def load(name, samples):
    path = YCB / f"{name}.stl"
    return gt.load_object(path if path.exists() else name, samples=samples, seed=0)


def qhull_epsilon(obj, points, normals, mu, edges=8):
    """Epsilon of the L1 GWS of explicit contacts by scipy's qhull (independent of the C++;
    the wrenches of tests/py/test_quality.py's reference)."""
    w = ref_primitive_wrenches(np.asarray(points, float), np.asarray(normals, float), mu, edges,
                               float(obj.radius), np.asarray(obj.center_of_mass, float))
    h = ConvexHull(w, qhull_options="Qt")
    return float(max(0.0, (-h.equations[:, -1]).min()))


def one_run(name, mu, k, threads):
    obj = load(name, k)
    t0 = time.perf_counter()
    r = gt.optimize(obj, contacts=3, mu=mu, grasp="power", seed=0, threads=threads, refine=True)
    wall = time.perf_counter() - t0
    u, b = r.refinement.unrefined, r.best
    run = {"samples": k, "without": u.epsilon, "with": b.epsilon,
           "without_qhull": qhull_epsilon(obj, u.points, u.normals, mu),
           "with_qhull": qhull_epsilon(obj, b.points, b.normals, mu),
           "seconds": wall, "search_seconds": r.stats.seconds, "refine_seconds": r.refinement.seconds,
           "refine_evaluations": r.refinement.evaluations, "load": os.getloadavg()[0]}
    print(f"{name:26s} mu {mu:g} K {k:6d}: without {run['without']:.5f} with {run['with']:.5f} "
          f"(qhull {run['without_qhull']:.5f} / {run['with_qhull']:.5f}) {wall:.2f} s, "
          f"refinement {run['refine_seconds']:.3f} s, {run['refine_evaluations']} evals, "
          f"load {run['load']:.1f}", flush=True)
    return run


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", default="500,2000,8000,16000")
    ap.add_argument("--mus", default="0.5")
    ap.add_argument("--objects", default="dev,test")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", default=None)
    ap.add_argument("--write", action="store_true")
    ap.add_argument("--from-json", default=None, help="the table of a --json file, no runs")
    a = ap.parse_args(argv)
    names = []
    for part in a.objects.split(","):
        names += {"dev": DEV, "test": TEST}.get(part, [part])
    counts = [int(s) for s in a.samples.split(",")]
    mus = [float(m) for m in a.mus.split(",")]
    started = dt.datetime.now(dt.timezone.utc)
    info = machine()
    print(f"{started:%Y-%m-%d %H:%M} UTC, {info}", flush=True)
    # Sample counts outer, so that a run stopped early (--json keeps every run) has every
    # object at the smaller counts; --from-json writes the table of such a file.
    command = "`nice .venv/bin/python bench/bench_refine.py " + " ".join(
        argv if argv is not None else sys.argv[1:]) + "`"
    meta = {"started": f"{started:%Y-%m-%d %H:%M}", "info": info, "command": command}
    runs = {}
    if a.from_json:
        saved = json.loads(pathlib.Path(a.from_json).read_text())
        meta = saved.pop("_meta", meta)
        runs = {tuple(json.loads(k)): v for k, v in saved.items()}
    for k in ([] if a.from_json else counts):
        for name in names:
            for mu in mus:
                runs[(name, mu, k)] = one_run(name, mu, k, a.threads)
                if a.json:
                    pathlib.Path(a.json).write_text(json.dumps(
                        {"_meta": meta, **{json.dumps(list(key)): v for key, v in runs.items()}}, indent=1))
    rows = []
    for name in names:
        for mu in mus:
            rr = [runs[(name, mu, k)] for k in counts if (name, mu, k) in runs]
            if not rr:
                continue
            best = max(max(x["with"], x["without"]) for x in rr)
            part = "dev" if name in DEV else ("test" if name in TEST else "-")
            rows.append({"object": name, "part": part, "mu": mu, "runs": rr, "best": best})
    head = "| object | part | mu | " + " | ".join(f"K={k} without / with" for k in counts) + \
        " | best | default's gap (2000, with) | gap without | refinement s; all but the search s (share of the run), 2000 | run s (2000) |"
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        by_k = {x["samples"]: x for x in r["runs"]}
        cells = [f"{by_k[k]['without']:.5f} / {by_k[k]['with']:.5f}" if k in by_k else "-" for k in counts]
        d = next((x for x in r["runs"] if x["samples"] == 2000), None)
        gap = "-" if d is None else f"{100 * (r['best'] - d['with']) / r['best']:.2f}%"
        gap0 = "-" if d is None else f"{100 * (r['best'] - d['without']) / r['best']:.2f}%"
        extra = None if d is None else d["seconds"] - d["search_seconds"]
        rs = "-" if d is None else f"{d['refine_seconds']:.3f}; {extra:.3f} ({100 * extra / d['seconds']:.1f}%)"
        ws = "-" if d is None else f"{d['seconds']:.2f}"
        lines.append(f"| {r['object']} | {r['part']} | {r['mu']:g} | " + " | ".join(cells) +
                     f" | {r['best']:.5f} | {gap} | {gap0} | {rs} | {ws} |")
    gaps = [(r, (r["best"] - d["with"]) / r["best"]) for r in rows
            for d in [next((x for x in r["runs"] if x["samples"] == 2000), None)] if d is not None]
    top = max((x["samples"] for r in rows for x in r["runs"]), default=0)
    summary = "".join(
        f"\n{part} part: the default (2000 samples, refined) within 1% of the best of its row on "
        f"{sum(g <= 0.01 for r, g in gaps if r['part'] == part)} of "
        f"{sum(r['part'] == part for r, _ in gaps)} rows (gaps "
        + ", ".join(f"{r['object']} {100 * g:.2f}%" for r, g in gaps if r["part"] == part) + ")."
        for part in ("dev", "test") if any(r["part"] == part for r, _ in gaps))
    summary += (f"\nThe best is over sample counts up to {top}"
                + (" (16x the default's 2000)." if top >= 32000 else
                   f" ({top // 2000}x the default's 2000, not the 16x of the goal: 32000 not run)."))
    worst_q = max(abs(x["with"] - x["with_qhull"]) / max(x["with"], 1e-300) for r in rows for x in r["runs"])
    text = (f"Measured {meta['started']} UTC on {meta['info']}; load average at the end "
            f"{os.getloadavg()[0]:.1f}. Command: {meta['command']}. 3 contacts, power, L1, the default search "
            f"(seed 0, its default budget) on {a.threads} threads, then the refinement (4 GGL rows, "
            f"1000 evaluations each). Epsilon without / with the refinement per sample count K; "
            f"every epsilon confirmed by scipy's qhull on the contacts' wrenches (largest relative "
            f"difference {worst_q:.1e}). best: the best epsilon of the row's runs; gaps relative to "
            f"it (positive = worse).\n\n" + "\n".join(lines) + "\n" + summary + "\n")
    print(text)
    if a.write:
        write_section("bench_refine", "Surface refinement (issue 17)", text)


if __name__ == "__main__":
    main()
