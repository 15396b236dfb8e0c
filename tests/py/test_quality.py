"""Force closure and quality against an independent reference written here from docs/conventions.md
section 2 on scipy.spatial.ConvexHull (qhull), on the three YCB test meshes sampled with
trimesh (inward normals = -face normals)."""
from pathlib import Path

import numpy as np
import pytest
import scipy.spatial
import trimesh

import grasp_tool as gt

from conftest import YCB
MESHES = ["048_hammer", "043_phillips_screwdriver", "044_flat_screwdriver"]
REL_TOL = 1e-9  # docs/conventions.md: b > tol with tol relative to the largest wrench norm


# ---- the reference: docs/conventions.md in numpy + scipy -----------------------------------

def ref_tangent_basis(n):
    axis = int(np.argmin(np.abs(n)))  # argmin returns the lowest index on ties
    e = np.zeros(3)
    e[axis] = 1.0
    t1 = e - e.dot(n) * n
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def ref_primitive_wrenches(points, normals, mu, m, rho, center, force=1.0):
    """(n m, 6): row i*m + j is w_ij = [f_ij; (p_i - c) x f_ij / rho]."""
    rows = []
    for p, n in zip(points, normals):
        t1, t2 = ref_tangent_basis(n)
        for j in range(m):
            theta = 2 * np.pi * j / m
            f = force * (n + mu * (np.cos(theta) * t1 + np.sin(theta) * t2))
            rows.append(np.concatenate([f, np.cross(p - center, f) / rho]))
    return np.array(rows)


def ref_gws_points(prim, n, m, gws):
    if gws == "L1":
        return prim
    # L-infinity (Ferrari-Canny; GraspIt!'s LInfGWS): every sum in which each contact adds
    # nothing (its zero force) or one of its edge wrenches, (m + 1)^n points.
    per = np.concatenate([np.zeros((n, 1, 6)), prim.reshape(n, m, 6)], axis=1)
    pts = per[0]
    for i in range(1, n):
        pts = (pts[:, None, :] + per[i][None, :, :]).reshape(-1, 6)
    return pts


def ref_quality(points, normals, mu, m, rho, center, gws):
    prim = ref_primitive_wrenches(points, normals, mu, m, rho, center)
    pts = ref_gws_points(prim, len(points), m, gws)
    scale = np.linalg.norm(pts, axis=1).max()
    if np.linalg.matrix_rank(pts, tol=1e-9 * np.linalg.svd(pts, compute_uv=False)[0]) < 6:
        return False, 0.0, scale
    try:
        hull = scipy.spatial.ConvexHull(pts)
    except scipy.spatial.QhullError:  # flat: not force closure
        return False, 0.0, scale
    b = -hull.equations[:, -1]  # scipy: a . x + offset <= 0 inside
    precision = np.linalg.norm(pts[hull.vertices], axis=1).max()
    fc = bool(b.min() > REL_TOL * scale)
    return fc, (float(b.min()) if fc else 0.0), float(precision)


@pytest.fixture(scope="module", params=MESHES)
def sample(request):
    mesh = trimesh.load(YCB / f"{request.param}.stl")
    points, faces = trimesh.sample.sample_surface(mesh, 1500, seed=3)
    normals = -mesh.face_normals[faces]
    # trimesh keeps the STL's float32 normals (unit to ~1e-8); make them unit to 1e-16 so that
    # f . n of a measured force equals its normal part to rounding.
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    center = mesh.center_mass
    rho = float(np.linalg.norm(mesh.vertices - center, axis=1).max())
    return request.param, np.asarray(points), np.asarray(normals), center, rho


# (n contacts, mu, gws, cone edges, grasps): >= 1000 grasps per mesh across the grid. The
# L-infinity sets have (m + 1)^n points, so they use fewer edges to keep qhull's time modest.
GRID = [(3, mu, "L1", 8, 240) for mu in (0.3, 0.5)] + \
       [(4, mu, "L1", 8, 120) for mu in (0.3, 0.5)] + \
       [(5, mu, "L1", 8, 80) for mu in (0.3, 0.5)] + \
       [(3, mu, "Linf", 4, 40) for mu in (0.3, 0.5)] + \
       [(4, mu, "Linf", 3, 20) for mu in (0.3, 0.5)] + \
       [(5, mu, "Linf", 3, 5) for mu in (0.3, 0.5)]


def test_grid_has_enough_grasps():
    assert sum(cell[-1] for cell in GRID) >= 1000


def test_against_scipy_reference(sample):
    name, points, normals, center, rho = sample
    rng = np.random.default_rng(MESHES.index(name))
    total = fc_total = 0
    for n, mu, gws, m, k in GRID:
        grasps = rng.integers(0, len(points), size=(k, n))
        res = gt.evaluate_grasps(points, normals, grasps, mu=mu, cone_edges=m, torque_scale=rho,
                                 center=center, gws=gws, threads=2)
        for r in range(k):
            fc, eps, prec = ref_quality(points[grasps[r]], normals[grasps[r]], mu, m, rho, center, gws)
            where = f"{name} n={n} mu={mu} {gws} grasp {r}"
            assert bool(res.force_closure[r]) == fc, where
            assert res.epsilon[r] == pytest.approx(eps, rel=1e-9, abs=1e-15), where
            assert res.precision[r] == pytest.approx(prec, rel=1e-9), where
            fc_total += fc
        total += k
    assert total >= 1000
    # Both outcomes must occur, or the comparison would be one-sided.
    assert 0 < fc_total < total


def test_grasp_quality_matches_reference_and_batch(sample):
    name, points, normals, center, rho = sample
    rng = np.random.default_rng(7)
    grasps = rng.integers(0, len(points), size=(300, 4))
    batch = gt.evaluate_grasps(points, normals, grasps, mu=0.5, torque_scale=rho, center=center)
    idx = np.flatnonzero(batch.force_closure)[:5]
    assert len(idx) > 0
    for r in idx:
        q = gt.grasp_quality(points[grasps[r]], normals[grasps[r]], mu=0.5, torque_scale=rho,
                             center=center, volume=True)
        assert q.force_closure and q.rank == 6
        # Without the volume: NaN there, the same force closure and epsilon (fast path).
        fast = gt.grasp_quality(points[grasps[r]], normals[grasps[r]], mu=0.5, torque_scale=rho,
                                center=center)
        assert np.isnan(fast.volume) and fast.force_closure and fast.rank == 6
        assert fast.epsilon == pytest.approx(q.epsilon, rel=1e-9)
        # grasp_quality builds the full hull (it reports the volume); the batch's fast path
        # finds the same minimum facet by the expanding polytope.
        assert q.epsilon == pytest.approx(batch.epsilon[r], rel=1e-9)
        # The weakest direction is a unit facet normal at distance epsilon: its support
        # value max_w a.w over the primitive wrenches equals epsilon.
        prim = ref_primitive_wrenches(points[grasps[r]], normals[grasps[r]], 0.5, 8, rho, center)
        a = np.asarray(q.weakest_direction)
        assert np.linalg.norm(a) == pytest.approx(1.0, rel=1e-12)
        assert (prim @ a).max() == pytest.approx(q.epsilon, rel=1e-9)
        hull = scipy.spatial.ConvexHull(prim)
        assert q.volume == pytest.approx(hull.volume, rel=1e-9)


def test_measured_forces_scale_the_wrench_space(sample):
    _, points, normals, center, rho = sample
    rng = np.random.default_rng(11)
    grasps = rng.integers(0, len(points), size=(400, 4))
    batch = gt.evaluate_grasps(points, normals, grasps, mu=0.5, torque_scale=rho, center=center)
    r = int(np.flatnonzero(batch.force_closure)[0])
    p, nrm = points[grasps[r]], normals[grasps[r]]
    # Scalar normal forces F: reference on the scaled cones.
    forces = np.array([0.5, 1.0, 2.0, 1.5])
    q = gt.grasp_quality(p, nrm, mu=0.5, forces=forces, torque_scale=rho, center=center)
    prim = np.vstack([ref_primitive_wrenches(p[i:i + 1], nrm[i:i + 1], 0.5, 8, rho, center, forces[i])
                      for i in range(4)])
    hull = scipy.spatial.ConvexHull(prim)
    b = -hull.equations[:, -1]
    assert q.force_closure == bool(b.min() > 0)
    if q.force_closure:
        assert q.epsilon == pytest.approx(b.min(), rel=1e-9)
    # 3-D force vectors inside the cone: same as their normal components as scalar forces.
    t = np.array([ref_tangent_basis(n)[0] for n in nrm])
    vec = forces[:, None] * (nrm + 0.3 * t)
    qv = gt.grasp_quality(p, nrm, mu=0.5, forces=vec, torque_scale=rho, center=center)
    assert not any(qv.slipping)
    assert qv.epsilon == pytest.approx(q.epsilon, rel=1e-12)
    # Outside the cone (tangential 0.6 > mu = 0.5): flagged.
    vec[2] = forces[2] * (nrm[2] + 0.6 * t[2])
    qs = gt.grasp_quality(p, nrm, mu=0.5, forces=vec, torque_scale=rho, center=center)
    assert list(qs.slipping) == [False, False, True, False]


def test_external_wrench_condition_two():
    # On a box: the grasp resists -w_ext inside the ball of radius epsilon and not past the
    # weakest facet (w_ext = -t eps a: fails for t > 1).
    mesh = trimesh.creation.box(extents=(0.1, 0.06, 0.04))
    points, faces = trimesh.sample.sample_surface(mesh, 600, seed=5)
    normals = -mesh.face_normals[faces]
    rho = float(np.linalg.norm(mesh.vertices, axis=1).max())
    rng = np.random.default_rng(2)
    grasps = rng.integers(0, 600, size=(200, 4))
    batch = gt.evaluate_grasps(points, normals, grasps, mu=0.5, torque_scale=rho)
    r = int(np.argmax(batch.epsilon))
    q = gt.grasp_quality(points[grasps[r]], normals[grasps[r]], mu=0.5, torque_scale=rho)
    a = np.asarray(q.weakest_direction)
    for t, ok in [(0.5, True), (0.98, True), (1.02, False)]:
        qe = gt.grasp_quality(points[grasps[r]], normals[grasps[r]], mu=0.5, torque_scale=rho,
                              external_wrench=-t * q.epsilon * a)
        assert qe.external_ok is ok, t
        assert qe.force_closure
    # Gravity at the centre: compare with the facet test on scipy's hull.
    prim = ref_primitive_wrenches(points[grasps[r]], normals[grasps[r]], 0.5, 8, rho, np.zeros(3))
    hull = scipy.spatial.ConvexHull(prim)
    for mass in (0.001, 0.005, 0.02, 0.1):
        g = gt.quality.gravity_wrench(mass, torque_scale=rho)
        qg = gt.grasp_quality(points[grasps[r]], normals[grasps[r]], mu=0.5, torque_scale=rho,
                              external_wrench=g)
        margin = (-hull.equations[:, -1] - hull.equations[:, :6] @ (-np.asarray(g))).min()
        assert qg.external_ok == bool(margin > REL_TOL * q.precision), mass
        assert qg.external_margin == pytest.approx(margin, rel=1e-9, abs=1e-15)


def test_value_function():
    assert gt.quality.value_function(0.05, 0.1, "power") == pytest.approx(0.5)
    assert gt.quality.value_function(0.2, 0.1, "precision") == pytest.approx(0.5)
    assert gt.quality.value_function(0.1, 0.1, "power") == 1.0
    assert gt.quality.value_function(0.0, 0.1, "power") == 0.0
    with pytest.raises(ValueError, match="q_optimum"):
        gt.quality.value_function(0.1, 0.0)
    with pytest.raises(ValueError, match="kind"):
        gt.quality.value_function(0.1, 0.2, "grip")
