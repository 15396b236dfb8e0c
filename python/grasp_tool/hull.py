"""Convex hulls (the C++ QuickHull) with scipy.spatial.ConvexHull-like results."""
from __future__ import annotations

import math

import numpy as np

from . import _core

__all__ = ["convex_hull", "ConvexHull"]


class ConvexHull:
    """Result of :func:`convex_hull`; attribute meanings follow scipy.spatial.ConvexHull.

    Attributes:
        points: (N, d) the input points.
        vertices: (V,) int, indices of the hull vertices (extreme points); for d = 2 in
            counterclockwise order, otherwise ascending.
        simplices: (F, d) int, vertex indices of each simplicial facet, consistently
            oriented (det[normal, v1 - v0, ..., v_{d-1} - v0] > 0).
        normals: (F, d) unit outward normals ``a``.
        offsets: (F,) ``b`` with ``a . x <= b + tolerance`` for every input point.
        equations: (F, d + 1) ``[normals, -offsets]`` (scipy's ``a . x + c <= 0``).
        neighbors: (F, d) int, ``neighbors[f, j]`` is the facet opposite vertex j of facet f.
        rank: dimension of the affine hull of the points (< d: no facets, volume 0).
        volume: d-volume of the hull (computed on first access unless convex_hull was asked
            for it: sum over the facets of |det[v_1 - c, ..., v_d - c]| / d!, c the mean vertex).
        tolerance: absolute tolerance used (relative_tolerance times the largest |coordinate|).
        affine_basis: (rank, d) orthonormal basis of the affine hull, one vector a row.
        affine_origin: (d,) a point of the affine hull (the first input point).
    """

    def __init__(self, points: np.ndarray, raw: dict, volume: bool = True):
        self.points = points
        self.rank = int(raw["rank"])
        self._volume = float(raw["volume"]) if volume else None
        self.tolerance = float(raw["tolerance"])
        self.simplices = raw["simplices"]
        self.normals = raw["normals"]
        self.offsets = raw["offsets"]
        self.neighbors = raw["neighbors"]
        self.affine_basis = raw["affine_basis"]
        self.affine_origin = raw["affine_origin"]
        vertices = raw["vertices"]
        if points.shape[1] == 2 and self.rank == 2:
            vertices = _counterclockwise(self.simplices)
        self.vertices = vertices

    @property
    def equations(self) -> np.ndarray:
        return np.hstack([self.normals, -self.offsets[:, None]])

    @property
    def volume(self) -> float:
        if self._volume is None:  # cones from an interior point over the simplicial facets
            if self.rank < self.points.shape[1] or len(self.simplices) == 0:
                self._volume = 0.0
            else:
                c = self.points[self.vertices].mean(axis=0)
                cones = np.abs(np.linalg.det(self.points[self.simplices] - c)).sum()
                self._volume = float(cones / math.factorial(self.points.shape[1]))
        return self._volume

    @property
    def ndim(self) -> int:
        return self.points.shape[1]

    def __repr__(self) -> str:
        return (f"ConvexHull(points={self.points.shape[0]}, d={self.ndim}, rank={self.rank}, "
                f"vertices={len(self.vertices)}, facets={len(self.simplices)}, "
                f"volume={self.volume:.6g})")


def _counterclockwise(edges: np.ndarray) -> np.ndarray:
    # Edges are oriented counterclockwise (v0 -> v1); walk them from the smallest vertex.
    following = {int(a): int(b) for a, b in edges}
    start = min(following)
    order = [start]
    v = following[start]
    while v != start:
        order.append(v)
        v = following[v]
    return np.asarray(order, dtype=edges.dtype)


def convex_hull(points, *, relative_tolerance: float = 1e-10, neighbors: bool = True,
                volume: bool = False) -> ConvexHull:
    """Convex hull of the rows of ``points`` by our d-dimensional QuickHull.

    Args:
        points: (N, d) array-like of floats, d = 2..8, N >= 1, finite.
        relative_tolerance: points within ``relative_tolerance * max|coordinate|`` of the hull
            count as inside (coplanar points, duplicates, near-degenerate sets); see docs/hull.md.
        neighbors: compute ``neighbors``.
        volume: compute ``volume`` in the hull (one determinant per facet); otherwise it is
            computed from the facets on first access of ``.volume``.

    Raises:
        ValueError: points not an (N, d) array with d = 2..8 and N >= 1, or not finite.
    """
    try:
        p = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"convex_hull: points must be an (N, d) array of floats ({e})") from None
    if p.ndim != 2:
        raise ValueError(f"convex_hull: points must be an (N, d) array, got shape {p.shape}")
    n, d = p.shape
    if not 2 <= d <= 8:
        raise ValueError(f"convex_hull: points must be (N, d) with d = 2..8, got shape {p.shape}")
    if n == 0:
        raise ValueError(f"convex_hull: no points (shape {p.shape})")
    finite = np.isfinite(p)
    if not finite.all():
        i, j = np.argwhere(~finite)[0]
        what = "NaN" if np.isnan(p[i, j]) else "infinite"
        raise ValueError(f"convex_hull: points[{i}, {j}] is {what}; every coordinate must be finite")
    p = np.ascontiguousarray(p)
    return ConvexHull(p, _core._convex_hull(p, relative_tolerance, neighbors, bool(volume)), bool(volume))
