"""Precision seeding (issue 17): under L1 the default precision search seeds from the
force-closure grasps of power searches over the samples sorted by wrench norm. On small samples
it reaches the brute-force optimum over every triple (each optimum confirmed force closure by
scipy's qhull, its measure recomputed from independent wrenches); on the YCB hammer at mu 0.1,
where the former default (random seeding, 4000 evaluations) met a few force-closure grasps or
none, every seed is within 0.5% of the best known; precision_share=0 restores the former search
and bad shares are refused."""
import itertools

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import grasp_tool as gt
from conftest import YCB
from test_quality import ref_primitive_wrenches  # the independent scipy reference


def brute_force(obj, mu):
    """Smallest precision measure over every force-closure triple, and the triple."""
    k = len(obj.samples.points)
    grasps = np.array(list(itertools.combinations(range(k), 3)), dtype=np.int32)
    r = gt.evaluate_grasps(obj.samples.points, obj.samples.normals, grasps, mu=mu,
                           torque_scale=obj.radius, method="full_hull")
    prec = np.where(np.asarray(r.force_closure), np.asarray(r.precision), np.inf)
    return float(prec.min()), grasps[int(prec.argmin())]


def reference(obj, idx, mu):
    """(force closure by qhull, precision = largest wrench norm) from independent wrenches."""
    w = ref_primitive_wrenches(obj.samples.points[idx], obj.samples.normals[idx], mu, 8,
                               obj.radius, obj.center_of_mass)
    hull = ConvexHull(w, qhull_options="Qt")
    return bool(np.all(hull.equations[:, -1] < -1e-12)), float(np.linalg.norm(w, axis=1).max())


@pytest.mark.parametrize("name,samples,mu", [("hammer", 60, 0.3), ("tweezers", 60, 0.5),
                                             ("044_flat_screwdriver", 60, 0.3)])
def test_default_precision_equals_the_brute_force_optimum(name, samples, mu):
    path = YCB / f"{name}.stl"
    obj = gt.load_object(path if path.exists() else name, samples=samples, seed=0)
    best, triple = brute_force(obj, mu)
    assert np.isfinite(best)
    fc, measure = reference(obj, triple, mu)
    assert fc and measure == pytest.approx(best, rel=1e-9)
    for seed in range(2):
        r = gt.optimize(obj, contacts=3, mu=mu, grasp="precision", seed=seed, threads=2, refine=False)
        assert r.best.quality == pytest.approx(best, rel=1e-12)
        fc, measure = reference(obj, r.best.indices, mu)
        assert fc and measure == pytest.approx(r.best.quality, rel=1e-9)


def test_ycb_hammer_at_mu_0_1_default_is_within_half_a_percent_of_the_best_known():
    # Force closure is rare here: the former default (random seeding, 4000 evaluations) met
    # 0-8 force-closure grasps per seed; seeds 0-4 gave 20.9% worse, none, 0%, 0.79% worse, none.
    obj = gt.load_object(YCB / "048_hammer.stl", samples=2000, seed=0)
    mu = 0.1
    runs = [gt.optimize(obj, contacts=3, mu=mu, grasp="precision", seed=seed, threads=2, refine=False)
            for seed in range(2)]
    long_former = gt.optimize(obj, contacts=3, mu=mu, grasp="precision", seed=100, threads=2, refine=False,
                              budget=40000, precision_share=0)
    assert all(r.found for r in runs) and long_former.found
    best = min([r.best.quality for r in runs] + [long_former.best.quality])
    for seed, r in enumerate(runs):
        assert r.stats.evaluations <= 16000 + 200
        assert r.best.quality <= 1.005 * best, f"seed {seed}: {r.best.quality} vs {best}"
        fc, measure = reference(obj, r.best.indices, mu)
        assert fc and measure == pytest.approx(r.best.quality, rel=1e-9)


def test_precision_share_zero_is_the_former_search_and_bad_shares_are_refused():
    obj = gt.load_object("hammer", samples=300, seed=0)
    off = gt.optimize(obj, contacts=3, mu=0.5, grasp="precision", seed=3, threads=2, precision_share=0)
    assert off.stats.evaluations <= 4000 + 50  # the former default budget
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(ValueError, match="precision_share"):
            gt.optimize(obj, contacts=3, mu=0.5, grasp="precision", precision_share=bad)
