"""Thread speed-up of evaluate_grasps and optimize on the YCB hammer (tests/data/ycb) (1 vs 2 threads, wall time).

Run from the repository root: .venv/bin/python bench/bench_speedup.py
Measure on a quiet machine: the figures are wall-clock medians.
"""
import time, statistics, numpy as np, grasp_tool as gt
from pathlib import Path
obj = gt.load_object(str(Path(__file__).resolve().parents[1] / "tests/data/ycb/048_hammer.stl"), samples=2000, seed=0)
rng = np.random.default_rng(0)
g = rng.integers(0, 2000, size=(100000, 3)).astype(np.int32)
P, N = obj.samples.points, obj.samples.normals
for th in (1, 2):
    ts = []
    for _ in range(5):
        t = time.perf_counter(); gt.evaluate_grasps(P, N, g, mu=0.5, torque_scale=obj.radius, threads=th); ts.append(time.perf_counter() - t)
    print(f"evaluate_grasps 3 contacts threads={th}: {100000/statistics.median(ts):,.0f} grasps/s wall (median of 5)")
for th in (1, 2):
    ts = []
    for s in range(3):
        t = time.perf_counter(); r = gt.optimize(obj, contacts=3, mu=0.5, grasp="power", seed=s, threads=th); ts.append(time.perf_counter() - t)
    print(f"optimize hammer 3 contacts mu 0.5 threads={th}: median wall {statistics.median(ts):.2f} s, quality {r.best.quality:.5f}")
