"""grasp_tool.contact_regions: the guarantee checked against scipy's qhull on wrenches built here
from the conventions (not the library's), the accepted grasp forms, connectivity over the kNN
graph, nesting, the membership test and the errors."""
import json

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import grasp_tool as gt
from conftest import YCB


def primitive_wrenches(points, normals, mu, rho, m=8):
    """(n m, 6) primitive wrenches of docs/conventions.md (F = 1, centre at the origin)."""
    rows = []
    for p, n in zip(points, normals):
        e = np.eye(3)[int(np.argmin(np.abs(n)))]  # argmin takes the lowest index on ties
        t1 = e - e.dot(n) * n
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(n, t1)
        for j in range(m):
            th = 2 * np.pi * j / m
            f = n + mu * (np.cos(th) * t1 + np.sin(th) * t2)
            rows.append(np.concatenate([f, np.cross(p, f) / rho]))
    return np.array(rows)


def qhull_quality(obj, idx, mu):
    """(epsilon, precision) by scipy's qhull: epsilon = min distance of the origin to a facet."""
    w = primitive_wrenches(obj.samples.points[idx], obj.samples.normals[idx], mu, obj.radius)
    hull = ConvexHull(w)
    eps = -np.max(hull.equations[:, -1])  # equations: n . x + d <= 0, unit n
    return eps, np.max(np.linalg.norm(w, axis=1))


@pytest.fixture(scope="module")
def hammer():
    return gt.load_object("hammer")


@pytest.fixture(scope="module")
def hammer_power(hammer):
    """The hammer's power optimum at mu 0.5 (one search shared by the tests)."""
    return gt.optimize(hammer, mu=0.5, seed=1, budget=3000, threads=2, refine=False)


@pytest.fixture(scope="module")
def scan():
    return gt.load_object(YCB / "043_phillips_screwdriver.stl")


@pytest.mark.parametrize("which,grasp,mu", [("hammer", "power", 0.5), ("hammer", "precision", 0.3),
                                            ("scan", "power", 0.3), ("scan", "precision", 0.5)])
def test_random_choices_meet_the_guarantee_by_qhull(which, grasp, mu, request):
    obj = request.getfixturevalue(which)
    # A precision optimum sits at the edge of force closure, so its regions are often just the
    # contacts; the power optimum ranked as a precision grasp has room and tests the ceiling.
    res = gt.optimize(obj, mu=mu, grasp="power", seed=2, budget=3000, threads=2, refine=False)
    cr = gt.contact_regions(obj, res, fraction=0.5, grasp_type=grasp)
    assert cr.grasp == grasp and cr.mu == mu
    assert [r.contact for r in cr.regions] == list(res.best.indices)
    assert sum(len(r) for r in cr.regions) > 6, [len(r) for r in cr.regions]
    rng = np.random.default_rng(0)
    choices = [cr.indices] + [np.array([rng.choice(r.samples) for r in cr.regions]) for _ in range(300)]
    for idx in choices:
        eps, prec = qhull_quality(obj, idx, mu)
        scale = cr.precision
        assert eps > 1e-9 * scale, f"{idx} not force closure"
        if grasp == "power":
            assert eps >= cr.epsilon_floor - 1e-9 * scale, (idx, eps, cr.epsilon_floor)
            assert cr.epsilon_floor == pytest.approx(0.5 * cr.epsilon, rel=1e-12)
        else:
            assert prec <= cr.precision_ceiling + 1e-12, (idx, prec, cr.precision_ceiling)
            assert cr.precision_ceiling == pytest.approx(2 * cr.precision, rel=1e-12)


def test_precision_optimum_regions_meet_the_guarantee(scan):
    res = gt.optimize(scan, mu=0.5, grasp="precision", seed=1, budget=3000, threads=2, refine=False)
    cr = gt.contact_regions(scan, res, fraction=0.8)
    rng = np.random.default_rng(1)
    for _ in range(100):
        idx = np.array([rng.choice(r.samples) for r in cr.regions])
        eps, prec = qhull_quality(scan, idx, 0.5)
        assert eps > 1e-9 * prec and prec <= cr.precision_ceiling + 1e-12


def test_regions_are_connected_nested_and_have_areas(hammer, hammer_power):
    res = hammer_power
    wide = gt.contact_regions(hammer, res, fraction=0.5)
    narrow = gt.contact_regions(hammer, res, fraction=0.8)
    pts = hammer.samples.points
    k = len(pts)
    for w, n in zip(wide.regions, narrow.regions):
        assert set(n.samples) <= set(w.samples)
        assert w.area == pytest.approx(len(w) * hammer.area / k)
        assert w.samples[0] == w.contact and w.parents[0] == -1
        for e in range(1, len(w)):
            parent = w.samples[w.parents[e]]
            d = np.linalg.norm(pts - pts[parent], axis=1)
            d[parent] = np.inf
            kth = np.sort(d)[11]  # 12 neighbours
            assert np.linalg.norm(pts[w.samples[e]] - pts[parent]) <= kth + 1e-15
        np.testing.assert_array_equal(w.points, pts[w.samples])
    assert np.all(wide.areas >= narrow.areas)
    assert wide.areas.sum() > narrow.areas.sum()


def test_hausdorff_baseline_is_inside_the_zones(hammer, hammer_power):
    res = hammer_power
    zones = gt.contact_regions(hammer, res, fraction=0.5)
    hd = gt.contact_regions(hammer, res, fraction=0.5, method="hausdorff")
    for z, h in zip(zones.regions, hd.regions):
        assert set(h.samples) <= set(z.samples)


def test_the_accepted_grasp_forms_agree(hammer, tmp_path):
    res = gt.optimize(hammer, mu=0.3, grasp="power", seed=1, budget=3000, threads=2, refine=False)
    ref = gt.contact_regions(hammer, res, fraction=0.6)
    entry = json.loads(json.dumps({"grasp": "power", "mu": 0.3, "found": True,
                                   "contacts": [{"index": int(i)} for i in res.best.indices]}))
    forms = [gt.contact_regions(hammer, res.best, fraction=0.6, mu=0.3),
             gt.contact_regions(hammer, entry, fraction=0.6),
             gt.contact_regions(hammer, list(res.best.indices), fraction=0.6, mu=0.3)]
    for f in forms:
        assert [list(r.samples) for r in f.regions] == [list(r.samples) for r in ref.regions]
        assert f.epsilon_floor == ref.epsilon_floor


def test_locate_and_inside(hammer, hammer_power):
    res = hammer_power
    cr = gt.contact_regions(hammer, res, fraction=0.5)
    pts = hammer.samples.points
    for i, r in enumerate(cr.regions):
        loc = cr.locate(i, pts[r.contact])
        assert loc.inside and loc.nearest == r.contact and loc.distance == 0.0
        far = pts[r.contact] + np.array([1.0, 0.0, 0.0])
        loc = cr.locate(i, far)
        d = np.linalg.norm(pts[r.samples] - far, axis=1)
        assert not loc.inside and loc.distance == pytest.approx(d.min()) and loc.nearest == r.samples[np.argmin(d)]
    assert cr.inside(pts[cr.indices]).all()
    assert not cr.inside(pts[cr.indices[::-1]]).all()  # fingers swapped: 0 and 2 are elsewhere
    with pytest.raises(ValueError, match="finger"):
        cr.locate(3, pts[0])
    with pytest.raises(ValueError, match="point"):
        cr.locate(0, [0.0, 1.0])
    with pytest.raises(ValueError, match="points"):
        cr.inside(pts[:2])


def test_bad_input_is_rejected(hammer, hammer_power):
    res = hammer_power
    for bad in (0, -1, 1.5, float("nan"), "0.5", True):
        with pytest.raises(ValueError, match="fraction"):
            gt.contact_regions(hammer, res, fraction=bad)
    with pytest.raises(ValueError, match="gws"):
        gt.contact_regions(hammer, res, gws="Linf")
    with pytest.raises(ValueError, match="method"):
        gt.contact_regions(hammer, res, method="exact")
    with pytest.raises(ValueError, match="grasp_type"):
        gt.contact_regions(hammer, res, grasp_type="pinch")
    with pytest.raises(ValueError, match="indices"):
        gt.contact_regions(hammer, [0, 0, 0])  # one point: not force closure
    with pytest.raises(ValueError, match="grasp"):
        gt.contact_regions(hammer, [0, 1, 10**6])
    with pytest.raises(ValueError, match="grasp"):
        gt.contact_regions(hammer, "hammer")
    with pytest.raises(ValueError, match="grasp"):
        gt.contact_regions(hammer, {"grasp": "power", "contacts": [{"position": [0, 0, 0]}]})
    with pytest.raises(ValueError, match="obj"):
        gt.contact_regions(None, res)


def test_optimize_regions_writes_result_png_glb_and_viewer(tmp_path):
    from click.testing import CliRunner
    from PIL import Image
    import trimesh

    from grasp_tool import cli, results

    out = tmp_path / "run"
    r = CliRunner().invoke(cli.main, ["optimize", "--object", "screwdriver", "--regions", "0.5", "--budget", "3000",
                                      "--seed", "1", "--threads", "2", "--out", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "result.json").read_text())
    results.validate(doc)
    assert doc["parameters"]["regions"] == 0.5
    entry = doc["results"][0]
    reg = entry["regions"]
    assert reg["fraction"] == 0.5 and reg["precision_ceiling"] is None
    assert [f["contact"] for f in reg["fingers"]] == [c["index"] for c in entry["contacts"]]
    assert all(f["samples"][0] == f["contact"] for f in reg["fingers"])
    # The same regions as the API's from the result.json entry (the same sample: --seed 1).
    api = gt.contact_regions(gt.load_object("screwdriver", seed=1), entry, fraction=0.5)
    assert [f["samples"] for f in reg["fingers"]] == [list(x.samples) for x in api.regions]
    # Region parts in the GLB and the viewer; region-coloured (green-dominant) pixels in a PNG,
    # which nothing else in the picture has (grey object, red, amber, blue).
    glb = trimesh.load(out / entry["visuals"]["glb"], force="scene")
    assert {"region_1", "region_2", "region_3"} <= set(glb.geometry)  # 1-based, like contact_k
    assert "region_1" in (out / "viewer.html").read_text()
    green = 0
    for image in entry["visuals"]["images"]:
        img = np.asarray(Image.open(out / image["path"]).convert("RGB")).astype(int)
        body = img[: int(0.8 * img.shape[0])]  # above the legend strip
        green += int(np.sum((body[..., 1] > body[..., 0] + 40) & (body[..., 1] > body[..., 2] + 20)))
    assert green > 20
    assert "Contact regions" in (out / "report.html").read_text()


def test_optimize_regions_rejects_linf_and_bad_fractions(tmp_path):
    from click.testing import CliRunner

    from grasp_tool import cli

    for args in (["--regions", "0.5", "--gws", "Linf"], ["--regions", "0"], ["--regions", "1.5"]):
        r = CliRunner().invoke(cli.main, ["optimize", "--object", "hammer", "--out", str(tmp_path / "x"),
                                          "--quiet", *args])
        assert r.exit_code == 2, (args, r.output)
        assert not (tmp_path / "x" / "result.json").exists()


def test_assist_suggestions_say_whether_each_finger_is_in_its_region(hammer, hammer_power):
    cr = gt.contact_regions(hammer, hammer_power, fraction=0.5)
    session = gt.AssistSession(hammer, hammer_power, regions=cr)
    target = np.array(session.target_points)
    frame = session.update(target, [1.0, 1.0, 1.0])
    assert [s.in_region for s in frame.suggestions] == [True, True, True]
    # Finger 1 on the sample farthest from every region: outside, the others still inside.
    pts = hammer.samples.points
    far = pts[np.argmax(np.min(np.linalg.norm(pts[:, None] - target[None], axis=2), axis=1))]
    moved = target.copy()
    moved[0] = far
    frame = session.update(moved, [1.0, 1.0, 1.0])
    outside = [i for i, s in enumerate(frame.suggestions) if s.in_region is False]
    assert outside == [0] and sum(s.in_region is True for s in frame.suggestions) == 2
    assert frame.to_dict()["suggestions"][0]["in_region"] is False
    # Without regions the field is None; regions of another grasp are refused.
    plain = gt.AssistSession(hammer, hammer_power).update(target, [1.0, 1.0, 1.0])
    assert all(s.in_region is None for s in plain.suggestions)
    other = gt.optimize(hammer, budget=300, seed=5, grasp="precision", refine=False)
    with pytest.raises(ValueError, match="regions"):
        gt.AssistSession(hammer, hammer_power, regions=gt.contact_regions(hammer, other, fraction=0.5))
