"""L-infinity grasp evaluation benchmark (issue 21): evaluations per second for 3, 4, 5 contacts
under gws="Linf", of the current package and of a copy of the package built before the fix,
measured in the same run (interleaved), on the grasps of bench/bench_quality.py (YCB hammer,
4096 samples, mu = 0.5, m = 8), one thread, process CPU time.

    .venv/bin/python bench/bench_linf.py --before DIR [--write docs/benchmarks.md]

DIR holds a `grasp_tool` package (e.g. copied from .venv/lib/python3.*/site-packages of a build
of the code before the fix). The two measure different sets (the earlier one was wrong): the
figures say what the correct set costs, not a like-for-like speed-up.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
from bench_doc import write_block  # noqa: E402
BEGIN, END = "<!-- bench_linf:begin -->", "<!-- bench_linf:end -->"
COUNTS = {3: 2000, 4: 600, 5: 200}

CHILD = r"""
import json, sys, time
import numpy as np, trimesh
import grasp_tool as gt
mesh = trimesh.load(sys.argv[1])
points, faces = trimesh.sample.sample_surface(mesh, 4096, seed=1)
normals = -mesh.face_normals[faces]
normals /= np.linalg.norm(normals, axis=1, keepdims=True)
center = mesh.center_mass
rho = float(np.linalg.norm(mesh.vertices - center, axis=1).max())
n, k, repeats = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
grasps = np.random.default_rng(2026 + n).integers(0, len(points), size=(k, n))
kw = dict(mu=0.5, cone_edges=8, torque_scale=rho, center=center, gws="Linf", threads=1)
gt.evaluate_grasps(points, normals, grasps[:50], **kw)  # warm-up
cpus = []
for _ in range(repeats):
    c0 = time.process_time()
    r = gt.evaluate_grasps(points, normals, grasps, **kw)
    cpus.append(time.process_time() - c0)
print(json.dumps({"cpu": cpus, "fc": float(r.force_closure.mean()), "file": gt.__file__}))
"""


def measure(package_dir, n, k, repeats):
    env = dict(os.environ)
    if package_dir is not None:
        env["PYTHONPATH"] = str(package_dir)
    out = subprocess.run([sys.executable, "-c", CHILD, str(ROOT / "tests/data/ycb/048_hammer.stl"),
                          str(n), str(k), str(repeats)], env=env, cwd="/", check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", type=Path, required=True, help="folder with the earlier grasp_tool")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--write", type=Path, help="replace the bench_linf block of this file")
    args = ap.parse_args(argv)
    if not (args.before / "grasp_tool" / "__init__.py").is_file():
        print(f"--before: expected a folder holding grasp_tool/, got {args.before}", file=sys.stderr)
        return 2
    load0 = os.getloadavg()
    rows = []
    for n, k in COUNTS.items():
        before = measure(args.before, n, k, args.repeats)
        after = measure(None, n, k, args.repeats)
        assert str(args.before) in before["file"] and str(args.before) not in after["file"]
        rb, ra = k / statistics.median(before["cpu"]), k / statistics.median(after["cpu"])
        rows.append(dict(n=n, k=k, before=rb, after=ra, fc_before=before["fc"], fc_after=after["fc"]))
        print(f"n={n}: before {rb:,.0f}/s (FC {before['fc']:.1%}), after {ra:,.0f}/s "
              f"(FC {after['fc']:.1%}), after/before {ra / rb:.2f}", flush=True)
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"Measured {now} ({os.cpu_count()} cores shared with other jobs; load average "
        f"{load0[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end).",
        "",
        f"Command: `.venv/bin/python bench/bench_linf.py --before {args.before} --write docs/benchmarks.md` "
        "(the earlier package: a copy of the build of main before the fix).",
        "",
        "gws=\"Linf\", YCB hammer, 4096 samples, mu = 0.5, m = 8, one thread; evaluations per second "
        f"of one `evaluate_grasps` call (process CPU time, median of {args.repeats}), before and after "
        "in the same run. Before: the wrong set conv{sum_i w_ij_i} (m^n points); after: the "
        "Minkowski sum of conv({0} U cone edges) by its support function (force closure as L1).",
        "",
        "| contacts | grasps | before /s | FC before | after /s | FC after | after / before |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['n']} | {r['k']:,} | {r['before']:,.0f} | {r['fc_before']:.1%} | "
                     f"{r['after']:,.0f} | {r['fc_after']:.1%} | {r['after'] / r['before']:.2f} |")
    text = "\n".join(lines)
    if args.write:
        write_block(args.write, BEGIN, END, text, "## L-infinity grasp evaluation (issue 21)")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
