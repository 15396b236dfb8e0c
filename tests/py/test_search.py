"""grasp_tool.optimize: results, constraints, determinism, the paper's schedule, errors."""
import itertools
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import grasp_tool as gt
from grasp_tool.search import Constraints

from conftest import YCB
HAMMER = YCB / "048_hammer.stl"


@pytest.fixture(scope="module")
def hammer():
    return gt.load_object(HAMMER, samples=2000, seed=0)


@pytest.fixture(scope="module")
def hammer_small():
    return gt.load_object(HAMMER, samples=400, seed=1)


def sphere(k=60, r=0.05):
    """A Fibonacci-lattice sample of a sphere centred at the origin (object frame)."""
    i = np.arange(k)
    z = 1 - (2 * i + 1) / k
    s = np.sqrt(1 - z * z)
    g = np.pi * (3 - np.sqrt(5))
    u = np.stack([s * np.cos(g * i), s * np.sin(g * i), z], axis=1)
    return SimpleNamespace(samples=SimpleNamespace(points=r * u, normals=-u),
                           center_of_mass=np.zeros(3), radius=r, mass=0.1)


def check_grasp(obj, res, *, mu, aperture=np.inf, spacing=0.0, excluded=None, boxes=()):
    """Re-evaluates every returned grasp with grasp_quality and checks the constraints here
    (a refined best, docs/search.md "Surface refinement", by its mesh points and normals)."""
    rows = [(res.best.indices, res.best.quality)] + list(zip(res.ggl.indices, res.ggl.quality))
    for k, (idx, quality) in enumerate(rows):
        assert len(set(idx.tolist())) == len(idx)
        refined = k == 0 and res.best.refined
        p = res.best.points if refined else obj.samples.points[idx]
        nrm = res.best.normals if refined else obj.samples.normals[idx]
        q = gt.grasp_quality(p, nrm, mu=mu, torque_scale=obj.radius, center=obj.center_of_mass)
        assert q.force_closure
        value = q.epsilon if res.grasp == "power" else q.precision
        assert value == pytest.approx(quality, rel=1e-9, abs=1e-12)
        d = np.linalg.norm(p[:, None] - p[None], axis=2)[np.triu_indices(len(idx), 1)]
        assert np.all(d <= aperture) and np.all(d >= spacing)
        if excluded is not None and not refined:
            assert not np.any(excluded[idx])
        for lo, hi in boxes:
            assert not np.any(np.all((p >= lo) & (p <= hi), axis=1))


def test_result_shape_and_arrays(hammer_small):
    res = gt.optimize(hammer_small, contacts=3, mu=0.5, budget=600, seed=2, refine=False)
    b = res.best
    assert b is not None and b.force_closure and res.found
    assert b.indices.shape == (3,) and b.points.shape == (3, 3) and b.normals.shape == (3, 3)
    np.testing.assert_array_equal(b.points, hammer_small.samples.points[b.indices])
    np.testing.assert_allclose(b.forces, 1.0 * b.normals)
    assert b.quality == b.epsilon > 0
    n = len(res.ggl)
    assert 1 <= n <= 64
    assert res.ggl.indices.shape == (n, 3) and res.ggl.points.shape == (n, 3, 3)
    assert np.all(np.diff(res.ggl.quality) <= 0)  # best first
    assert res.ggl.quality[0] == b.quality
    assert res.stats.evaluations >= res.stats.force_closure > 0
    assert res.stats.seconds > 0 and res.stats.threads >= 1
    assert res.history.ndim == 1 and res.history[-1] == b.quality
    check_grasp(hammer_small, res, mu=0.5)


def test_lists_of_mu_and_both_types(hammer_small):
    out = gt.optimize(hammer_small, mu=[0.3, 0.5], grasp="both", strategy="paper", seed=1)
    assert [(r.mu, r.grasp) for r in out] == [(0.3, "power"), (0.3, "precision"),
                                              (0.5, "power"), (0.5, "precision")]
    for r in out:
        check_grasp(hammer_small, r, mu=r.mu)
    # The precision measure is minimised: the found one is no larger than any GGL row.
    assert out[1].best.quality == out[1].ggl.quality.min()


def test_same_seed_same_result_for_one_and_two_threads(hammer_small):
    for grasp in ("power", "precision"):
        a = gt.optimize(hammer_small, grasp=grasp, budget=800, seed=4, threads=1)
        b = gt.optimize(hammer_small, grasp=grasp, budget=800, seed=4, threads=2)
        np.testing.assert_array_equal(a.best.indices, b.best.indices)
        assert a.best.quality == b.best.quality
        np.testing.assert_array_equal(a.ggl.indices, b.ggl.indices)
        np.testing.assert_array_equal(a.history, b.history)
        assert a.stats.evaluations == b.stats.evaluations
        assert b.stats.threads == 2


def test_paper_schedule(hammer_small):
    res = gt.optimize(hammer_small, strategy="paper", seed=3)
    s = res.stats
    assert s.generations == 40 and s.children == 80 and s.threads == 1
    assert s.evaluations == s.seed_evaluations + s.children - s.infeasible
    assert len(res.history) == 41 and len(res.ggl) == 6
    assert np.all(np.diff(res.history) >= 0)
    again = gt.optimize(hammer_small, strategy="paper", seed=3)
    np.testing.assert_array_equal(again.best.indices, res.best.indices)


def test_constraints_are_respected(hammer_small):
    pts = hammer_small.samples.points
    box = (pts.min(axis=0) - 1, np.array([np.inf, 0.0, np.inf]))  # excludes y <= 0
    box = (box[0], np.array([1.0, 0.0, 1.0]))
    excluded = np.all((pts >= box[0]) & (pts <= box[1]), axis=1)
    cons = {"max_aperture": 0.12, "min_spacing": 0.01, "exclude": [box]}
    for strategy in ("paper", "default"):
        for grasp in ("power", "precision"):
            res = gt.optimize(hammer_small, grasp=grasp, strategy=strategy, budget=600, seed=0,
                              constraints=cons)
            assert res.found
            check_grasp(hammer_small, res, mu=0.5, aperture=0.12, spacing=0.01, excluded=excluded,
                        boxes=[box])
    mask = np.zeros(len(pts), dtype=bool)
    mask[::2] = True
    res = gt.optimize(hammer_small, budget=500, constraints=Constraints(exclude=mask))
    check_grasp(hammer_small, res, mu=0.5, excluded=mask)


def test_external_wrench_condition_two(hammer_small):
    # The hammer weighs m g = 2.54 N. Under the L1 GWS the force part of W is a convex
    # combination of cone edges of length f_max sqrt(1 + mu^2): at most 1.12 N for f_max = 1,
    # so no grasp can hold it; with f_max = 5 some do, and they must satisfy condition 2.
    res = gt.optimize(hammer_small, budget=300, external_wrench="gravity")
    assert not res.found
    res = gt.optimize(hammer_small, budget=500, external_wrench="gravity", f_max=5.0)
    assert res.found
    w = gt.quality.gravity_wrench(hammer_small.mass, point=hammer_small.center_of_mass,
                                  center=hammer_small.center_of_mass, torque_scale=hammer_small.radius)
    for idx in res.ggl.indices:
        q = gt.grasp_quality(hammer_small.samples.points[idx], hammer_small.samples.normals[idx],
                             mu=0.5, f_max=5.0, torque_scale=hammer_small.radius, external_wrench=w)
        assert q.force_closure and q.external_ok


def exhaustive(obj, n, mu, grasp):
    """The oracle: every n-subset of the sample evaluated by grasp_quality's batch."""
    k = len(obj.samples.points)
    grasps = np.array(list(itertools.combinations(range(k), n)), dtype=np.int32)
    r = gt.evaluate_grasps(obj.samples.points, obj.samples.normals, grasps, mu=mu,
                           torque_scale=obj.radius)
    fc = np.asarray(r.force_closure)
    values = np.asarray(r.epsilon if grasp == "power" else r.precision)[fc]
    return values.max() if grasp == "power" else values.min()


def test_default_finds_the_exhaustive_optimum_on_a_sphere():
    # 36 lattice points, every triple (7140) evaluated: the default must find the maximum.
    obj = sphere(36)
    best = exhaustive(obj, 3, 0.5, "power")
    for seed in range(3):
        res = gt.optimize(obj, contacts=3, mu=0.5, budget=800, seed=seed)
        assert res.best.quality == pytest.approx(best, rel=1e-12)
    # Precision on a sphere: every primitive wrench has norm sqrt(1 + 2 mu^2) (see
    # tests/cpp/test_search.cpp), so that is the optimum.
    res = gt.optimize(obj, contacts=3, mu=0.5, grasp="precision", budget=300)
    assert res.best.quality == pytest.approx(np.sqrt(1 + 2 * 0.25), rel=1e-12)


def test_default_beats_paper_on_a_ycb_scan(hammer):
    paper = [gt.optimize(hammer, strategy="paper", seed=s).best.quality for s in range(10)]
    ours = [gt.optimize(hammer, seed=s, budget=1500).best.quality for s in range(10)]
    assert np.mean(ours) > np.mean(paper)
    assert np.std(ours) < np.std(paper)


def test_default_is_robust_where_seeds_used_to_get_stuck(hammer):
    # YCB hammer, power, mu 0.3: before the anchor sweep, seeds 6, 7 and 12 ended in other
    # basins (epsilon 9%, 69% and 29% below the others; docs/search.md). Every seed must now
    # come within 1% of a run with 2x the budget and another seed.
    long = gt.optimize(hammer, mu=0.3, seed=100, budget=32000, threads=2)
    for seed in (6, 7, 12):
        res = gt.optimize(hammer, mu=0.3, seed=seed, threads=2)
        check_grasp(hammer, res, mu=0.3)
        assert res.best.quality >= 0.99 * long.best.quality, seed


def test_progress_from_the_calling_thread_and_cancel(hammer_small):
    import threading

    calls = []
    main = threading.get_ident()
    res = gt.optimize(hammer_small, budget=600, progress=lambda d, t: calls.append((d, t, threading.get_ident())))
    assert calls and calls[-1][0] == calls[-1][1] == 600
    assert all(c[2] == main for c in calls)
    assert [c[0] for c in calls] == sorted(c[0] for c in calls)
    res = gt.optimize(hammer_small, budget=600, progress=lambda d, t: False)
    assert res.stats.cancelled and res.stats.evaluations < 600

    def boom(d, t):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        gt.optimize(hammer_small, budget=600, progress=boom)


def test_time_budget(hammer_small):
    res = gt.optimize(hammer_small, budget="0.3s", threads=2)
    assert res.found and res.stats.time_limited
    assert res.stats.seconds < 3.0
    res = gt.optimize(hammer_small, budget={"evaluations": 10**7, "seconds": 0.2})
    assert res.stats.time_limited


def test_dense_sample_stays_bounded():
    # 20000 samples, budget=50: the sweep used to run at least 256 anchor pair moves whatever
    # the budget, each testing up to all 2e8 pairs against its bounds (> 120 s measured before
    # the fix). Now it sweeps at most one anchor per sweep evaluation (15 here), and a pair
    # move tests at most 2e6 pairs and watches the clock (about 1.5 s here).
    dense = gt.load_object(HAMMER, samples=20000, seed=0)
    res = gt.optimize(dense, budget=50, threads=2)
    assert res.found and res.stats.evaluations <= 50 + 64
    assert res.stats.seconds < 20.0  # a hang guard, not a benchmark
    res = gt.optimize(dense, budget="1s", threads=2)
    assert res.found and res.stats.time_limited and res.stats.seconds < 20.0


@pytest.mark.parametrize("kwargs, name", [
    ({"contacts": 1}, "contacts"),
    ({"contacts": 7}, "contacts"),
    ({"mu": -0.1}, "mu"),
    ({"mu": []}, "mu"),
    ({"grasp": "pinch"}, "grasp"),
    ({"strategy": "fast"}, "strategy"),
    ({"seed": -1}, "seed"),
    ({"budget": 0}, "budget"),
    ({"budget": 1.5}, "budget"),
    ({"budget": "fast"}, "budget"),
    ({"budget": {"minutes": 1}}, "budget"),
    ({"threads": 0}, "threads"),
    ({"constraints": {"aperture": 0.1}}, "constraints"),
    ({"constraints": {"max_aperture": -1.0}}, "max_aperture"),
    ({"constraints": {"min_spacing": -1.0}}, "min_spacing"),
    ({"constraints": {"min_spacing": "1 cm"}}, "min_spacing"),
    ({"constraints": {"max_aperture": "wide"}}, "max_aperture"),
    ({"constraints": {"max_aperture": True}}, "max_aperture"),
    ({"constraints": {"exclude": np.zeros(5, dtype=bool)}}, "exclude"),
    ({"constraints": {"exclude": [(1, 2)]}}, "exclude"),
    ({"gws": "L2"}, "gws"),
    ({"progress": 3}, "progress"),
    ({"external_wrench": [1, 2]}, "external_wrench"),
])
def test_bad_arguments_name_the_argument(hammer_small, kwargs, name):
    with pytest.raises(ValueError, match=name):
        gt.optimize(hammer_small, **kwargs)


def test_bad_object():
    with pytest.raises(ValueError, match="obj"):
        gt.optimize(object())
