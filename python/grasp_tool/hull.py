"""Convex hulls (the C++ QuickHull) with scipy.spatial.ConvexHull-like results."""


def convex_hull(points):
    raise NotImplementedError("convex_hull: the QuickHull lands with issue 2")
