"""Quick-start demo (``python -m grasp_tool.demo``): hulls of two built-in examples.

A 6-D set shaped like a grasp wrench space (3 contacts on a sphere x 8 friction-cone edges,
docs/conventions.md) and a 3-D point cloud, each with a short summary. A later issue
replaces this with ``grasp-tool optimize``.
"""
from __future__ import annotations

import time

import numpy as np

from .hull import convex_hull


def grasp_wrenches(contacts: int = 3, edges: int = 8, mu: float = 0.5, seed: int = 5) -> np.ndarray:
    """(contacts * edges, 6) primitive wrenches of contacts on the unit sphere (rho = 1)."""
    rng = np.random.default_rng(seed)
    rows = []
    for _ in range(contacts):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        n = -p  # inward normal
        e = np.eye(3)[np.argmin(np.abs(n))]
        t1 = e - e.dot(n) * n
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        for j in range(edges):
            th = 2.0 * np.pi * j / edges
            f = n + mu * (np.cos(th) * t1 + np.sin(th) * t2)
            rows.append(np.concatenate([f, np.cross(p, f)]))
    return np.array(rows)


def summary(name: str, points: np.ndarray, repeats: int = 20) -> str:
    hull = convex_hull(points)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        convex_hull(points)
        times.append(time.perf_counter() - t0)
    return (f"{name}: {points.shape[0]} points in {points.shape[1]}-D, rank {hull.rank}, "
            f"{len(hull.vertices)} vertices, {len(hull.simplices)} facets, "
            f"volume {hull.volume:.6g}, {1e6 * np.median(times):.0f} us (median of {repeats}, "
            f"from Python)")


def main() -> None:
    wrenches = grasp_wrenches()
    print(summary("grasp wrench set (3 contacts x 8 edges)", wrenches))
    hull = convex_hull(wrenches)
    print(f"  force closure (origin strictly inside: every offset > tolerance): {bool((hull.offsets > hull.tolerance).all())}, "
          f"min offset {hull.offsets.min():.4g}")
    cloud = np.random.default_rng(1).normal(size=(2000, 3))
    print(summary("3-D point cloud (2000 Gaussian points)", cloud))


if __name__ == "__main__":
    main()
