"""grasp_tool.convex_hull against scipy.spatial.ConvexHull (qhull) and closed forms."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial import ConvexHull as ScipyHull, cKDTree

import grasp_tool
from grasp_tool import convex_hull


def point_set(P, indices):
    return {tuple(P[i]) for i in indices}


def distinct_planes(equations, eps=1e-8):
    planes = []
    for e in equations:
        e = e / np.linalg.norm(e[:-1])
        if not any(np.max(np.abs(e - q)) <= eps for q in planes):
            planes.append(e)
    return planes


def same_planes(a, b, eps=1e-8):
    """Every hyperplane (row) of a is within eps of one of b, and conversely."""
    da, _ = cKDTree(b).query(a, p=np.inf)
    db, _ = cKDTree(a).query(b, p=np.inf)
    return da.max() <= eps and db.max() <= eps


def expect_matches_scipy(P):
    ours = convex_hull(P)
    ref = ScipyHull(P)
    assert ours.rank == P.shape[1]
    assert point_set(P, ours.vertices) == point_set(P, ref.vertices)
    assert ours.volume == pytest.approx(ref.volume, rel=1e-9)
    # Same facet hyperplanes (qhull's facets are merged, ours simplicial): unit normals and
    # offsets relative to the scale.
    scale = np.abs(P).max()
    ours_planes = np.hstack([ours.normals, ours.offsets[:, None] / scale])
    ref_n = np.linalg.norm(ref.equations[:, :-1], axis=1)[:, None]
    ref_planes = np.hstack([ref.equations[:, :-1], -ref.equations[:, -1:] / scale]) / ref_n
    assert same_planes(ours_planes, ref_planes)
    # Every point inside every facet (within the tolerance), vertices on their facets.
    assert (P @ ours.normals.T - ours.offsets).max() <= ours.tolerance
    for f, s in enumerate(ours.simplices):
        assert np.abs(P[s] @ ours.normals[f] - ours.offsets[f]).max() <= ours.tolerance
    return ours


# Random points (floats, or small integers for many coplanar points and duplicates) plus a
# fixed simplex's worth of spread, so that the set is full-dimensional.
@st.composite
def full_dimensional_sets(draw):
    d = draw(st.integers(2, 5))
    n = draw(st.integers(1, 40))
    if draw(st.booleans()):
        extra = draw(arrays(np.float64, (n, d), elements=st.floats(-1, 1, width=32)))
    else:
        extra = draw(arrays(np.int64, (n, d), elements=st.integers(-3, 3))).astype(np.float64)
    simplex = np.vstack([np.zeros(d), 4.0 * np.eye(d)]) - 1.0
    P = np.vstack([extra, simplex])
    return P[draw(st.permutations(range(len(P))))]


@settings(max_examples=150, deadline=None, derandomize=True)
@given(full_dimensional_sets())
def test_matches_scipy_on_generated_sets(P):
    expect_matches_scipy(P)


def test_matches_scipy_on_random_sets():
    rng = np.random.default_rng(1)
    for d in range(2, 7):
        for n in (d + 1, 20, 100):
            expect_matches_scipy(rng.normal(size=(n, d)))


def test_grasp_wrench_like_set():
    rng = np.random.default_rng(2)
    rows = []
    for _ in range(4):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        n = -p
        e = np.eye(3)[np.argmin(np.abs(n))]
        t1 = e - e.dot(n) * n
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        for j in range(8):
            th = 2 * np.pi * j / 8
            f = n + 0.5 * (np.cos(th) * t1 + np.sin(th) * t2)
            rows.append(np.concatenate([f, np.cross(p, f)]))
    expect_matches_scipy(np.array(rows))


@pytest.mark.parametrize("d", range(2, 8))
def test_closed_form_volumes(d):
    cube = np.array(np.meshgrid(*[[0.0, 2.0]] * d)).reshape(d, -1).T - 1.0
    assert convex_hull(cube).volume == pytest.approx(2.0**d, rel=1e-12)
    simplex = np.vstack([np.zeros(d), np.eye(d)])
    assert convex_hull(simplex).volume == pytest.approx(1 / math.factorial(d), rel=1e-12)
    cross = np.vstack([np.eye(d), -np.eye(d)])
    h = convex_hull(cross)
    assert h.volume == pytest.approx(2.0**d / math.factorial(d), rel=1e-12)
    assert len(h.simplices) == 2**d


def test_grid_has_only_corner_vertices():
    g = np.linspace(0.0, 1.0, 5)
    P = np.array(np.meshgrid(g, g, g)).reshape(3, -1).T
    h = convex_hull(P)
    corners = {tuple(c) for c in P if all(v in (0.0, 1.0) for v in c)}
    assert point_set(P, h.vertices) == corners
    assert h.volume == pytest.approx(1.0, rel=1e-12)
    assert len(distinct_planes(h.equations)) == 6


def test_result_fields_like_scipy():
    rng = np.random.default_rng(3)
    P = rng.normal(size=(50, 4))
    h = convex_hull(P)
    F = len(h.simplices)
    assert h.simplices.shape == (F, 4) and h.normals.shape == (F, 4)
    assert h.offsets.shape == (F,) and h.neighbors.shape == (F, 4)
    assert h.equations.shape == (F, 5)
    np.testing.assert_array_equal(h.equations[:, :4], h.normals)
    np.testing.assert_array_equal(h.equations[:, 4], -h.offsets)
    np.testing.assert_allclose(np.linalg.norm(h.normals, axis=1), 1.0, rtol=1e-12)
    # neighbors[f, j] is opposite vertex j: shares the other d - 1 vertices, not vertex j.
    for f in range(F):
        for j in range(4):
            g = h.neighbors[f, j]
            assert h.simplices[f, j] not in h.simplices[g]
            assert len(set(h.simplices[f]) & set(h.simplices[g])) == 3
    assert h.tolerance == pytest.approx(1e-10 * np.abs(P).max())
    assert np.issubdtype(h.vertices.dtype, np.integer)


def test_2d_vertices_counterclockwise_like_scipy():
    rng = np.random.default_rng(4)
    P = rng.normal(size=(40, 2))
    ours, ref = list(convex_hull(P).vertices), list(ScipyHull(P).vertices)
    k = ref.index(ours[0])
    assert ours == ref[k:] + ref[:k]


def test_lower_dimensional_input():
    rng = np.random.default_rng(5)
    # A plane in 3-D: rank 2, no facets, the vertices of the hull within the plane.
    Y = rng.normal(size=(30, 2))
    B = np.linalg.qr(rng.normal(size=(3, 2)))[0]
    P = Y @ B.T + [1.0, 2.0, 3.0]
    h = convex_hull(P)
    assert h.rank == 2 and h.volume == 0.0 and len(h.simplices) == 0
    assert h.affine_basis.shape == (2, 3)
    np.testing.assert_allclose(h.affine_basis @ h.affine_basis.T, np.eye(2), atol=1e-12)
    assert set(h.vertices) == set(ScipyHull(Y).vertices)
    with pytest.raises(Exception):
        ScipyHull(P)  # qhull calls this input degenerate
    # Duplicates of one point: rank 0.
    h = convex_hull(np.ones((5, 4)))
    assert h.rank == 0 and list(h.vertices) == [0]
    # Collinear: rank 1, the two ends.
    t = np.array([0.3, -2.0, 5.0, 1.0])
    h = convex_hull(np.outer(t, [1.0, 2.0, -1.0]))
    assert h.rank == 1 and sorted(h.vertices) == [1, 2]


@pytest.mark.parametrize(
    "points, message",
    [
        (np.zeros(5), r"\(N, d\) array, got shape \(5,\)"),
        (np.zeros((5, 1)), r"d = 2..8, got shape \(5, 1\)"),
        (np.zeros((20, 9)), r"d = 2..8, got shape \(20, 9\)"),
        (np.zeros((0, 3)), r"no points"),
        ([[0.0, 1.0], [2.0, float("nan")]], r"points\[1, 1\] is NaN"),
        ([[0.0, 1.0], [float("inf"), 0.0]], r"points\[1, 0\] is infinite"),
        ([["a", "b"]], r"array of floats"),
    ],
)
def test_bad_input_raises_value_error(points, message):
    with pytest.raises(ValueError, match=message):
        convex_hull(points)


def test_core_checks_input_too():
    with pytest.raises(ValueError, match="column 1"):
        grasp_tool._core._convex_hull(np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 0.0]]))


def test_volume_on_access_equals_the_volume_computed_in_the_hull():
    # convex_hull() leaves the volume to the first access of .volume (issue 17); it must agree
    # with the hull's own computation, in 6-D GWS-like sets and in 3-D.
    rng = np.random.default_rng(17)
    for d, n in [(6, 24), (6, 40), (3, 50), (2, 20)]:
        P = rng.normal(size=(n, d))
        lazy, eager = convex_hull(P), convex_hull(P, volume=True)
        assert lazy._volume is None
        assert lazy.volume == pytest.approx(eager.volume, rel=1e-12)
        assert lazy.equations.shape == (len(lazy.simplices), d + 1)
