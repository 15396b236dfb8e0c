"""Grasp matrix and ellipsoids against numpy (cross products, SVD)."""
import numpy as np
import pytest

import grasp_tool as gt


def test_grasp_matrix_matches_numpy_cross():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(4, 3))
    c = np.array([0.1, -0.2, 0.3])
    rho = 0.7
    G = gt.grasp_matrix(p, c, rho)
    assert G.shape == (6, 12)
    f = rng.normal(size=(4, 3))
    w = G @ f.reshape(-1)
    np.testing.assert_allclose(w[:3], f.sum(axis=0), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(w[3:], np.cross(p - c, f).sum(axis=0) / rho, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("q", [4, 9, 12])
def test_ellipsoids_match_numpy_svd(q):
    rng = np.random.default_rng(q)
    p = rng.normal(size=(3, 3))
    J = rng.normal(size=(9, q))
    e = gt.ellipsoids(p, torque_scale=0.5, center=(0, 0, 0), hand_jacobian=J, power=2.0)
    G = gt.grasp_matrix(p, (0, 0, 0), 0.5)
    H = G @ np.linalg.pinv(J.T)
    U, s, _ = np.linalg.svd(H, full_matrices=False)
    np.testing.assert_allclose(e.singular_values, s, rtol=1e-9)
    np.testing.assert_allclose(e.wrench_semi_axes, np.sqrt(2.0) * s, rtol=1e-9)
    r = int(np.sum(s > 1e-12 * s[0]))
    assert e.rank == r
    np.testing.assert_allclose(e.velocity_semi_axes[:r], np.sqrt(2.0) / s[:r], rtol=1e-9)
    # Axes equal up to sign (singular values are distinct for random H).
    for k in range(len(s)):
        assert abs(abs(e.axes[:, k] @ U[:, k]) - 1.0) < 1e-8
    if r == 6:
        assert e.min_singular_value == pytest.approx(s[5], rel=1e-9)
        assert e.isotropy == pytest.approx(s[5] / s[0], rel=1e-9)
        assert e.wrench_volume == pytest.approx(np.pi**3 / 6 * np.prod(np.sqrt(2.0) * s[:6]), rel=1e-9)
    else:
        assert e.wrench_volume == 0.0 and e.isotropy == 0.0


def test_ellipsoids_bad_arguments():
    with pytest.raises(ValueError, match="points"):
        gt.ellipsoids(np.zeros((2, 2)), torque_scale=1.0)
    with pytest.raises(ValueError, match="hand_jacobian"):
        gt.ellipsoids(np.eye(3), torque_scale=1.0, hand_jacobian=np.eye(4))
    with pytest.raises(ValueError, match="torque_scale"):
        gt.grasp_matrix(np.eye(3), (0, 0, 0), -1.0)
    with pytest.raises(ValueError, match="H"):
        gt.ellipsoids(H=np.eye(5))
