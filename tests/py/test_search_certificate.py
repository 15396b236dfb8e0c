"""optimize(..., certify=True): the certified optimum equals a brute force over every triple
(built-in objects and YCB scans, 40-80 samples, several mu), the best triple's epsilon agrees
with scipy's qhull, a time limit gives an incomplete certificate with a true bound, result.json
records it, and problems the certificate does not cover are refused."""
import itertools
import json

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import grasp_tool as gt
from conftest import YCB
from test_quality import ref_primitive_wrenches  # the independent scipy reference


def brute_force(obj, mu):
    k = len(obj.samples.points)
    grasps = np.array(list(itertools.combinations(range(k), 3)), dtype=np.int32)
    r = gt.evaluate_grasps(obj.samples.points, obj.samples.normals, grasps, mu=mu,
                           torque_scale=obj.radius, method="full_hull")
    eps = np.where(np.asarray(r.force_closure), np.asarray(r.epsilon), 0.0)
    return float(eps.max()), grasps[int(eps.argmax())]


def qhull_epsilon(obj, idx, mu, edges=8):
    """Epsilon of the L1 GWS of contacts idx from scipy's qhull (min facet distance)."""
    w = ref_primitive_wrenches(obj.samples.points[idx], obj.samples.normals[idx], mu, edges,
                               obj.radius, obj.center_of_mass)
    hull = ConvexHull(w, qhull_options="Qt")
    return float(-hull.equations[:, -1].max())


CASES = [("hammer", 60, 0.5), ("screwdriver", 50, 0.3), ("tweezers", 40, 0.8),
         (YCB / "048_hammer.stl", 80, 0.3), (YCB / "044_flat_screwdriver.stl", 60, 0.5)]


@pytest.mark.parametrize("name,samples,mu", CASES)
def test_certified_optimum_equals_the_brute_force(name, samples, mu):
    obj = gt.load_object(name, samples=samples, seed=0)
    best, idx = brute_force(obj, mu)
    assert best > 0
    # A weak search (the paper's GA with no generations): the certificate does the work.
    res = gt.optimize(obj, contacts=3, mu=mu, strategy="paper", budget=20, seed=3, threads=2,
                      certify=True)
    c = res.certificate
    assert c.complete and c.anchors_done == c.anchors == samples
    assert res.best.quality == pytest.approx(best, rel=1e-12)
    assert c.upper_bound == res.best.quality and c.gap == 0.0
    assert qhull_epsilon(obj, res.best.indices, mu) == pytest.approx(best, rel=1e-9)
    # Every triple would be samples^3 / 6 evaluations; the bounds leave far fewer.
    assert c.evaluations < 0.5 * samples * (samples - 1) * (samples - 2) / 6


def test_time_limit_gives_an_incomplete_certificate_with_a_true_bound():
    obj = gt.load_object(YCB / "048_hammer.stl", samples=600, seed=0)
    res = gt.optimize(obj, mu=0.5, budget=200, threads=2, certify=True, certify_seconds=1e-4)
    c = res.certificate
    assert not c.complete and c.anchors_done < c.anchors
    assert c.upper_bound >= res.best.quality and 0 < c.gap <= 1
    full = gt.optimize(obj, mu=0.5, budget=200, threads=2, certify=True)
    assert full.certificate.complete and full.certificate.gap == 0
    assert res.best.quality <= full.best.quality <= c.upper_bound


def test_refuses_what_it_does_not_cover():
    obj = gt.load_object("hammer", samples=40, seed=0)
    for kwargs, word in [({"contacts": 4}, "contacts=4"), ({"grasp": "precision"}, "precision"),
                         ({"gws": "Linf"}, "Linf"), ({"grasp": "both"}, "both")]:
        with pytest.raises(ValueError, match="certify"):
            gt.optimize(obj, certify=True, budget=50, **kwargs)
    with pytest.raises(ValueError, match="certify_seconds"):
        gt.optimize(obj, certify=True, certify_seconds=0, budget=50)
    with pytest.raises(ValueError, match="certify"):
        gt.optimize(obj, certify="yes", budget=50)
    assert gt.optimize(obj, budget=50).certificate is None


def test_cli_records_the_certificate(tmp_path):
    from click.testing import CliRunner
    from grasp_tool.cli import main

    out = tmp_path / "r"
    r = CliRunner().invoke(main, ["optimize", "--object", "hammer", "--samples", "60", "--budget", "100",
                                  "--certify", "--no-visuals", "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "result.json").read_text())
    assert doc["parameters"]["certify"] is True
    c = doc["results"][0]["certificate"]
    assert c["complete"] is True and c["gap"] == 0.0
    assert c["upper_bound"] == pytest.approx(doc["results"][0]["quality"]["value"])
    r = CliRunner().invoke(main, ["optimize", "--object", "hammer", "--samples", "60", "--contacts", "4",
                                  "--certify", "--no-visuals", "--out", str(tmp_path / "s"), "-q"])
    assert r.exit_code == 2 and "certify" in r.output
