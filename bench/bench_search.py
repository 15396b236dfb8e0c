"""Benchmark (issue 5): the paper's Table 3 layout for the grasp search, paper vs default.

    .venv/bin/python bench/bench_search.py [--objects hammer,048_hammer] [--seeds 20]
        [--grasps power,precision] [--mus 0.3,0.5] [--long-factor 100] [--long-seeds 1]
        [--threads 2] [--json out.json] [--write]

For every object (built-ins by name, YCB scans by file stem), grasp type and mu: R seeds of
each strategy (default budget), and --long-seeds runs of the default with --long-factor times
its budget. "best known" is the best of all those runs. Then the 1-thread vs 2-thread speedup of
the default (same seeds, results checked identical) and the wall time of the 3-contact YCB
hammer power grasp. --write puts the tables into docs/benchmarks.md between the bench_search
markers. Objects are loaded with 2000 samples, seed 0; 3 contacts, L1 GWS, 8 cone edges.
"""
from __future__ import annotations

import argparse
import datetime as dt
import json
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
BEGIN, END = "<!-- bench_search:begin -->", "<!-- bench_search:end -->"
BUILTINS = ["screwdriver", "hammer", "tweezers"]
SCANS = ["043_phillips_screwdriver", "044_flat_screwdriver", "048_hammer"]
# The default strategy's evaluation budget for 3 contacts (docs/search.md): 16000 for power
# (L1, with the anchor sweep), 4000 for precision.
DEFAULT_BUDGET = {"power": 16000, "precision": 4000}


def machine():
    """CPU model (from /proc/cpuinfo), core count, OS, Python, load at the start."""
    cpu = platform.processor() or "unknown CPU"
    try:
        models = [line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo")
                  if line.startswith("model name")]
        cpu = models[0] if models else cpu
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, grasp_tool {gt.__version__}; load average "
            f"{os.getloadavg()[0]:.1f} at the start (a machine shared with other jobs)")


def load(name):
    path = YCB / f"{name}.stl"
    return gt.load_object(path if path.exists() else name, samples=2000, seed=0)


def run(obj, grasp, mu, strategy, seed, threads, budget=None):
    t0 = time.perf_counter()
    r = gt.optimize(obj, contacts=3, mu=mu, grasp=grasp, strategy=strategy, seed=seed,
                    threads=threads, budget=budget)
    wall = time.perf_counter() - t0
    return {"quality": r.best.quality if r.best is not None else None,
            "indices": r.best.indices.tolist() if r.best is not None else None,
            "evaluations": r.stats.evaluations, "seconds": wall}


def summary(runs, best_known, grasp):
    q = np.array([x["quality"] for x in runs if x["quality"] is not None], dtype=float)
    if len(q) == 0:
        return None
    best = q.max() if grasp == "power" else q.min()
    mean, std = float(q.mean()), float(q.std(ddof=1)) if len(q) > 1 else 0.0
    # Relative gap of the mean to the best known (positive = worse).
    gap = (best_known - mean) / best_known if grasp == "power" else (mean - best_known) / best_known
    return {"best": float(best), "mean": mean, "std": std, "cv": std / abs(mean), "gap": gap,
            "found": len(q), "runs": len(runs),
            "evaluations": float(np.mean([x["evaluations"] for x in runs])),
            "seconds": float(statistics.median(x["seconds"] for x in runs))}


def fmt(v, digits=4):
    return "-" if v is None else f"{v:.{digits}g}"


def table3(rows):
    head = ("| object | grasp | mu | best known | paper best | paper mean | paper std | paper evals | "
            "paper s | default best | default mean | default std | default CV | default gap | "
            "default evals | default s |")
    lines = [head, "|" + "---|" * 16]
    for r in rows:
        p, d = r["paper"], r["default"]
        cells = [r["object"], r["grasp"], f"{r['mu']:g}", fmt(r["best_known"], 6)]
        for s, is_default in ((p, False), (d, True)):
            if s is None:
                cells += ["-"] * (7 if is_default else 5)
                continue
            cells += [fmt(s["best"], 6), fmt(s["mean"], 6), fmt(s["std"], 3)]
            if is_default:
                cells += [f"{100 * s['cv']:.2f}%", f"{100 * s['gap']:.2f}%"]
            cells += [f"{s['evaluations']:.0f}", f"{s['seconds']:.3g}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", default=",".join(BUILTINS + SCANS))
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--grasps", default="power,precision")
    ap.add_argument("--mus", default="0.3,0.5")
    ap.add_argument("--strategies", default="paper,default")
    ap.add_argument("--long-factor", type=int, default=100)
    ap.add_argument("--long-seeds", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--speedup-seeds", type=int, default=5)
    ap.add_argument("--json", default=None, help="write every run here")
    ap.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    a = ap.parse_args(argv)

    started = dt.datetime.now(dt.timezone.utc)
    info = machine()
    objects = [o for o in a.objects.split(",") if o]
    grasps = a.grasps.split(",")
    mus = [float(m) for m in a.mus.split(",")]
    strategies = a.strategies.split(",")
    rows, raw = [], []
    for name in objects:
        obj = load(name)
        for grasp in grasps:
            for mu in mus:
                runs = {s: [run(obj, grasp, mu, s, seed, a.threads) for seed in range(a.seeds)]
                        for s in strategies}
                long_runs = [run(obj, grasp, mu, "default", 1000 + seed, a.threads,
                                 budget=a.long_factor * DEFAULT_BUDGET[grasp])
                             for seed in range(a.long_seeds)]
                every = [x["quality"] for rs in list(runs.values()) + [long_runs] for x in rs
                         if x["quality"] is not None]
                best_known = (max(every) if grasp == "power" else min(every)) if every else None
                row = {"object": name, "grasp": grasp, "mu": mu, "best_known": best_known,
                       "long": [x["quality"] for x in long_runs]}
                for s in ("paper", "default"):
                    row[s] = summary(runs[s], best_known, grasp) if s in runs and best_known else None
                rows.append(row)
                raw.append({"object": name, "grasp": grasp, "mu": mu, "runs": runs, "long": long_runs})
                if a.json:  # after every row, so that an interrupted run keeps what it measured
                    pathlib.Path(a.json).write_text(json.dumps({"rows": rows, "raw": raw}, indent=1))
                d, p = row.get("default"), row.get("paper")
                print(f"{name:26s} {grasp:9s} mu {mu:g}: best known {fmt(best_known, 6)}"
                      + (f"  paper mean {p['mean']:.5g} cv {100 * p['cv']:.1f}%" if p else "")
                      + (f"  default mean {d['mean']:.5g} cv {100 * d['cv']:.2f}% gap "
                         f"{100 * d['gap']:.2f}% {d['seconds']:.2f}s" if d else ""), flush=True)

    # Thread speedup and the hammer wall time: YCB hammer, 3 contacts, power, mu 0.5.
    hammer = load("048_hammer")
    one = [run(hammer, "power", 0.5, "default", s, 1) for s in range(a.speedup_seeds)]
    two = [run(hammer, "power", 0.5, "default", s, 2) for s in range(a.speedup_seeds)]
    identical = all(x["indices"] == y["indices"] and x["evaluations"] == y["evaluations"]
                    for x, y in zip(one, two))
    t1 = statistics.median(x["seconds"] for x in one)
    t2 = statistics.median(x["seconds"] for x in two)
    speed = (f"YCB hammer (2000 samples), 3 contacts, power, mu 0.5, default strategy, seeds "
             f"0..{a.speedup_seeds - 1}: median wall {t1:.3f} s on 1 thread, {t2:.3f} s on 2 "
             f"threads, speedup {t1 / t2:.2f}x; results identical for 1 and 2 threads: "
             f"{'yes' if identical else 'NO'}.")
    print(speed, flush=True)

    command = "`.venv/bin/python bench/bench_search.py " + " ".join(argv if argv is not None else sys.argv[1:]) + "`"
    text = "\n".join([
        f"Measured {started:%Y-%m-%d %H:%M} UTC on {info}.", "",
        f"Command (from the repository root): {command}", "",
        f"3 contacts, L1 GWS, 8 cone edges, f_max 1 N, torque scale = object radius, 2000 samples "
        f"(seed 0); {a.seeds} seeds per strategy on {a.threads} threads; default budget "
        f"{DEFAULT_BUDGET['power']} evaluations for power, {DEFAULT_BUDGET['precision']} for precision, "
        f"paper its fixed schedule. Power: epsilon (larger is better); "
        f"precision: the precision measure (smaller is better). \"best known\": the best of every "
        f"run of the row, including {a.long_seeds} default run(s) with {a.long_factor}x the budget "
        f"(their values: in the JSON output). \"gap\": how far the default's mean is from the best "
        f"known (relative). Evaluations: mean per run (force closure or not); s: median wall "
        f"seconds per run.", "",
        table3(rows), "",
        speed,
    ])
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps({"rows": rows, "raw": raw, "speedup": speed}, indent=1))
    if a.write:
        doc = ROOT / "docs" / "benchmarks.md"
        s = doc.read_text()
        if BEGIN in s and END in s:
            s = s[:s.index(BEGIN) + len(BEGIN)] + "\n" + text + "\n" + s[s.index(END):]
        else:
            marker = "## Search (issue 5)"
            block = f"{BEGIN}\n{text}\n{END}\n"
            s = s.replace(marker, marker + "\n\n" + block, 1) if marker in s else s + "\n" + marker + "\n\n" + block
        doc.write_text(s)
    print(text)


if __name__ == "__main__":
    main()
