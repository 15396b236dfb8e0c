"""4-contact power seeding from a 3-contact search (issue 17, docs/search.md "Four-contact
seeding", off by default): the budgets with and without it, refused shares, and the seeded
result checked against an independent hull (scipy's qhull). The optimum itself is checked
against an exhaustive branch and bound in C++ (tests/cpp/test_search_four.cpp)."""
import pytest

from scipy.spatial import ConvexHull

import grasp_tool as gt
from conftest import YCB
from test_quality import ref_primitive_wrenches  # the independent scipy reference


def test_default_budget_and_triple_share():
    obj = gt.load_object("tweezers", samples=200, seed=0)
    on = gt.optimize(obj, contacts=4, mu=0.5, seed=1, threads=2, triple_share=0.4)
    assert 4000 < on.stats.evaluations <= 16000 + 400  # the budget of a 3-contact power search
    off = gt.optimize(obj, contacts=4, mu=0.5, seed=1, threads=2)  # off by default
    assert off.stats.evaluations <= 4000 + 100
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(ValueError, match="triple_share"):
            gt.optimize(obj, contacts=4, mu=0.5, triple_share=bad)


def test_seeded_result_matches_an_independent_hull():
    obj = gt.load_object(YCB / "048_hammer.stl", samples=300, seed=0)
    r = gt.optimize(obj, contacts=4, mu=0.3, seed=0, threads=2, triple_share=0.4, refine=False)
    assert r.found and len(set(r.best.indices.tolist())) == 4
    q = gt.evaluate_grasps(obj.samples.points, obj.samples.normals, r.best.indices[None, :], mu=0.3,
                           torque_scale=obj.radius, center=obj.center_of_mass)
    assert q.force_closure[0] and q.epsilon[0] == pytest.approx(r.best.quality, rel=1e-9)
    # The L1 GWS from independent wrenches: the hull of the contacts' primitive wrenches.
    w = ref_primitive_wrenches(obj.samples.points[r.best.indices], obj.samples.normals[r.best.indices],
                               0.3, 8, obj.radius, obj.center_of_mass)
    hull = ConvexHull(w, qhull_options="Qt")
    eps = -hull.equations[:, -1].max()  # distance of the origin to the nearest facet
    assert eps == pytest.approx(r.best.quality, rel=1e-6)
