"""Primitive wrenches against numpy (docs/conventions.md formulas), argument checking, batch behaviour."""
import numpy as np
import pytest

import grasp_tool as gt
from grasp_tool import _core


def numpy_wrenches(p, n, mu, m, rho, c, F):
    out = []
    for pi, ni, Fi in zip(p, n, F):
        axis = int(np.argmin(np.abs(ni)))
        e = np.eye(3)[axis]
        t1 = e - e.dot(ni) * ni
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(ni, t1)
        for j in range(m):
            th = 2 * np.pi * j / m
            f = Fi * (ni + mu * (np.cos(th) * t1 + np.sin(th) * t2))
            out.append(np.concatenate([f, np.cross(pi - c, f) / rho]))
    return np.array(out).T


def random_contacts(rng, n):
    p = rng.normal(size=(n, 3))
    nrm = rng.normal(size=(n, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    return p, nrm


def test_primitive_wrenches_match_numpy():
    rng = np.random.default_rng(4)
    p, n = random_contacts(rng, 5)
    c = np.array([0.1, 0.2, -0.1])
    F = rng.uniform(0.5, 2.0, size=5)
    w = _core.primitive_wrenches(p.T, n.T, np.array([0.4]), F, 7, 0.3, c)
    np.testing.assert_allclose(w, numpy_wrenches(p, n, 0.4, 7, 0.3, c, F), rtol=1e-13, atol=1e-13)


def test_tangent_basis_ties_take_the_lowest_axis():
    t1, t2 = _core.tangent_basis(np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(t1, [1, 0, 0])
    np.testing.assert_allclose(t2, [0, 1, 0])
    t1, _ = _core.tangent_basis(np.array([0.6, 0.0, 0.8]))
    np.testing.assert_allclose(t1, [0, 1, 0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(mu=-0.1), "mu"),
    (dict(cone_edges=2), "cone_edges"),
    (dict(torque_scale=0.0), "torque_scale"),
    (dict(center=(0, 0)), "center"),
    (dict(gws="L2"), "gws"),
    (dict(f_max=float("nan")), "f_max"),
    (dict(external_wrench=[1, 2, 3]), "external_wrench"),
])
def test_grasp_quality_bad_arguments(kwargs, match):
    rng = np.random.default_rng(0)
    p, n = random_contacts(rng, 3)
    args = dict(mu=0.5, torque_scale=1.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        gt.grasp_quality(p, n, **args)


def test_bad_points_and_normals():
    rng = np.random.default_rng(0)
    p, n = random_contacts(rng, 3)
    with pytest.raises(ValueError, match=r"normals.*\(3, 3\).*\(2, 3\)"):
        gt.grasp_quality(p, n[:2], mu=0.5, torque_scale=1.0)
    with pytest.raises(ValueError, match="normals: expected unit vectors"):
        gt.grasp_quality(p, 2 * n, mu=0.5, torque_scale=1.0)
    z = n.copy()
    z[1] = 0
    with pytest.raises(ValueError, match="normals"):
        gt.grasp_quality(p, z, mu=0.5, torque_scale=1.0)
    q = p.copy()
    q[2, 1] = np.nan
    with pytest.raises(ValueError, match="points.*NaN"):
        gt.grasp_quality(q, n, mu=0.5, torque_scale=1.0)
    with pytest.raises(ValueError, match="forces"):
        gt.grasp_quality(p, n, mu=0.5, torque_scale=1.0, forces=[1, 2])
    with pytest.raises(ValueError, match="forces"):
        gt.grasp_quality(p, n, mu=0.5, torque_scale=1.0, forces=[1, -2, 1])
    with pytest.raises(ValueError, match="mu"):
        gt.grasp_quality(p, n, mu=[0.5, 0.2], torque_scale=1.0)


def test_evaluate_grasps_bad_arguments():
    rng = np.random.default_rng(1)
    p, n = random_contacts(rng, 10)
    with pytest.raises(ValueError, match=r"grasps: expected indices in \[0, 10\)"):
        gt.evaluate_grasps(p, n, [[0, 1, 10]], mu=0.5, torque_scale=1.0)
    with pytest.raises(ValueError, match="grasps"):
        gt.evaluate_grasps(p, n, [0, 1, 2], mu=0.5, torque_scale=1.0)
    with pytest.raises(ValueError, match="grasps"):
        gt.evaluate_grasps(p, n, [[0.5, 1, 2]], mu=0.5, torque_scale=1.0)
    with pytest.raises(ValueError, match="threads"):
        gt.evaluate_grasps(p, n, [[0, 1, 2]], mu=0.5, torque_scale=1.0, threads=0)


def test_batch_thread_independence_and_fast_equals_full():
    # Contacts on a sphere of radius 1 with friction: a mix of force-closure grasps and not.
    rng = np.random.default_rng(2)
    d = rng.normal(size=(400, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    grasps = rng.integers(0, 400, size=(1500, 4))
    kw = dict(mu=0.5, torque_scale=1.0)
    one = gt.evaluate_grasps(d, -d, grasps, threads=1, **kw)
    two = gt.evaluate_grasps(d, -d, grasps, threads=2, **kw)
    full = gt.evaluate_grasps(d, -d, grasps, threads=2, method="full_hull", **kw)
    assert 0 < one.force_closure.sum() < len(grasps)
    np.testing.assert_array_equal(one.force_closure, two.force_closure)
    assert one.epsilon.tobytes() == two.epsilon.tobytes()  # bit-identical across thread counts
    assert one.precision.tobytes() == two.precision.tobytes()
    # The fast path against the full hull: same decisions, epsilon to 1e-12 of the scale.
    np.testing.assert_array_equal(one.force_closure, full.force_closure)
    np.testing.assert_allclose(one.epsilon, full.epsilon, rtol=1e-9, atol=1e-12 * one.precision.max())
    assert one.precision.tobytes() == full.precision.tobytes()
    assert one.stats["evaluated"] == len(grasps)
    assert full.stats["full_hull"] == len(grasps) - full.stats["degenerate"]


def test_empty_batch_and_single_contact():
    rng = np.random.default_rng(3)
    p, n = random_contacts(rng, 5)
    r = gt.evaluate_grasps(p, n, np.zeros((0, 3), dtype=int), mu=0.5, torque_scale=1.0)
    assert len(r) == 0
    q = gt.grasp_quality(p[:1], n[:1], mu=0.5, torque_scale=1.0)
    assert not q.force_closure and q.rank == 3 and q.epsilon == 0.0
