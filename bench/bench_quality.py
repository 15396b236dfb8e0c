"""Grasp evaluation benchmark (issue 3): force closure + epsilon of random grasps per second
on the YCB hammer (tests/data/ycb), 3/4/5 contacts, m = 8, mu = 0.5, L1 GWS; our fast path through
grasp_tool.evaluate_grasps with 1 and 2 threads, beside the scipy.spatial.ConvexHull
reference of tests/py/test_quality.py measured in the same run.

    .venv/bin/python bench/bench_quality.py [--quick] [--write docs/benchmarks.md]

Figures are medians over repeats of one evaluate_grasps call (k grasps): per-core rates from
the process CPU time (all threads), wall-time rates beside them. The machine is shared: read
ratios, not absolutes.
"""
from __future__ import annotations

import argparse
import datetime
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

ROOT = Path(__file__).resolve().parents[1]
YCB = ROOT / "tests" / "data" / "ycb"
sys.path.insert(0, str(ROOT / "tests" / "py"))
import grasp_tool as gt  # noqa: E402
from test_quality import ref_quality  # noqa: E402  (the independent scipy reference)
from bench_doc import write_block  # noqa: E402

BEGIN, END = "<!-- bench_quality:begin -->", "<!-- bench_quality:end -->"


def cpu_name():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def timed(fn, repeats):
    """Median wall time and median process CPU time (all threads) of fn()."""
    walls, cpus = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small counts (a smoke run)")
    ap.add_argument("--write", type=Path, help="replace the bench_quality block of this file")
    args = ap.parse_args(argv)

    mesh = trimesh.load(YCB / "048_hammer.stl")
    points, faces = trimesh.sample.sample_surface(mesh, 4096, seed=1)
    normals = -mesh.face_normals[faces]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    center = mesh.center_mass
    rho = float(np.linalg.norm(mesh.vertices - center, axis=1).max())
    mu, m = 0.5, 8
    k = 20000 if args.quick else 100000
    k_ref = 100 if args.quick else 400
    repeats = 3 if args.quick else 5
    rng = np.random.default_rng(2026)

    rows = []
    for n in (3, 4, 5):
        grasps = rng.integers(0, len(points), size=(k, n))
        kw = dict(mu=mu, cone_edges=m, torque_scale=rho, center=center)
        gt.evaluate_grasps(points, normals, grasps[:2000], threads=1, **kw)  # warm-up
        t1, c1, r1 = timed(lambda: gt.evaluate_grasps(points, normals, grasps, threads=1, **kw), repeats)
        t2, c2, r2 = timed(lambda: gt.evaluate_grasps(points, normals, grasps, threads=2, **kw), repeats)
        assert np.array_equal(r1.force_closure, r2.force_closure)
        assert r1.epsilon.tobytes() == r2.epsilon.tobytes()
        sub = grasps[:k_ref]
        t_ref, c_ref, ref = timed(lambda: [ref_quality(points[g], normals[g], mu, m, rho, center, "L1")
                                    for g in sub], 1)
        ref_fc = np.array([r[0] for r in ref])
        ref_eps = np.array([r[1] for r in ref])
        agree = bool(np.array_equal(ref_fc, r1.force_closure[:k_ref]) and
                     np.allclose(ref_eps, r1.epsilon[:k_ref], rtol=1e-9, atol=1e-15))
        s = r1.stats
        rows.append(dict(
            n=n, k=k, fc=float(r1.force_closure.mean()),
            one=k / c1, one_wall=k / t1, two_wall=k / t2, two_core=k / c2, ref=k_ref / c_ref,
            agree=agree, stats=s))
        print(f"n={n}: 1 thread {k / c1:,.0f}/s CPU ({k / t1:,.0f}/s wall), 2 threads "
              f"{k / t2:,.0f}/s wall ({k / c2:,.0f}/s per core CPU), scipy reference "
              f"{k_ref / c_ref:,.1f}/s CPU, ratio {c_ref / k_ref / (c1 / k):,.0f}x, "
              f"FC {r1.force_closure.mean():.1%}, "
              f"agree {agree}, stages {s}", flush=True)

    text = render(rows, k, k_ref, repeats, args.quick)
    if args.write:
        write_block(args.write, BEGIN, END, text, "## Grasp evaluation (issue 3)")
    print(text)
    return 0 if all(r["agree"] for r in rows) else 1


def render(rows, k, k_ref, repeats, quick):
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    try:
        gxx = subprocess.run(["c++", "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    except (OSError, IndexError):
        gxx = "unknown compiler"
    lines = [
        f"Measured {now} on {cpu_name()} ({os.cpu_count()} cores, shared with other jobs), "
        f"{gxx}, Release; numpy {np.__version__}, scipy {__import__('scipy').__version__}"
        f"{' (quick run)' if quick else ''}; load average at the end "
        f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}.",
        "",
        "Command (from the repository root): `.venv/bin/python bench/bench_quality.py "
        "--write docs/benchmarks.md`",
        "",
        f"Random grasps (uniform over 4096 area-weighted trimesh samples of `048_hammer.stl`, "
        f"inward normals, rho = object radius, c = centre of mass), mu = 0.5, m = 8, L1 GWS. Ours: "
        f"one `evaluate_grasps` call on {k:,} grasps (includes the Python call), median of "
        f"{repeats} runs. Rates per core divide by the process CPU time of all threads (it "
        f"leaves out time other jobs hold the cores); wall-time rates beside them. Reference: "
        f"the scipy ConvexHull implementation of `tests/py/test_quality.py` on the first "
        f"{k_ref} of them (one run, CPU time); \"agree\" checks force closure and epsilon "
        f"(1e-9) on those. Ratio = ours (1 thread) / reference, both CPU time.",
        "",
        "| contacts | FC | 1 thread /s per core | 1 thread /s wall | 2 threads /s per core | 2 threads /s wall | scipy ref /s | ours / ref | agree |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['n']} | {r['fc']:.1%} | {r['one']:,.0f} | {r['one_wall']:,.0f} | "
                     f"{r['two_core']:,.0f} | {r['two_wall']:,.0f} | {r['ref']:,.1f} | "
                     f"{r['one'] / r['ref']:,.0f}x | {'yes' if r['agree'] else 'NO'} |")
    lines += ["", "Fast-path decisions (fraction of the grasps of one run): rejected by the rank, "
              "the 3-D force and torque tests and the exact 6-D test (separation, or a "
              "supporting plane through the origin); decided by the expanding polytope "
              "(nearest facet); full-hull fallbacks.", "",
              "| contacts | rank < 6 | force test | torque test | exact 6-D test | nearest facet | full hull | FC |",
              "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        s = r["stats"]
        e = s["evaluated"]
        lines.append(f"| {r['n']} | {s['degenerate'] / e:.1%} | {s['rejected_force'] / e:.1%} | "
                     f"{s['rejected_torque'] / e:.1%} | {s['rejected_exact'] / e:.1%} | "
                     f"{s['nearest_facet'] / e:.1%} | {s['full_hull'] / e:.1%} | "
                     f"{s['force_closure'] / e:.1%} |")
    target = rows[0]["one"] >= 50000 and rows[0]["one"] / rows[0]["ref"] >= 50
    lines += ["", f"Target (issue 3: >= 50,000 3-contact grasps/s per core and >= 50x the reference): "
              f"{'met' if target else 'NOT met'} (1 thread: {rows[0]['one']:,.0f}/s per core, "
              f"{rows[0]['one'] / rows[0]['ref']:,.0f}x)."]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
