"""optimize(..., refine=True): the surface refinement never lowers the quality (built-in
objects and a YCB scan, power and precision), raises epsilon by a clear margin where the
sample's optimum is far below the surface's (300 samples of the YCB hammer; the
refined epsilon confirmed by scipy's qhull on the refined contacts' wrenches), keeps the
refined contacts on the mesh (trimesh's distance) and the constraints, and the CLI option and
result.json record it."""
import json

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import grasp_tool as gt
from conftest import YCB
from test_quality import ref_primitive_wrenches  # the independent scipy reference


def qhull_epsilon(obj, points, normals, mu, edges=8):
    w = ref_primitive_wrenches(np.asarray(points), np.asarray(normals), mu, edges, obj.radius,
                               obj.center_of_mass)
    return float(-ConvexHull(w, qhull_options="Qt").equations[:, -1].max())


def diagonal(obj):
    v = np.asarray(obj.vertices)
    return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))


def on_mesh_distance(obj, points):
    import trimesh

    mesh = trimesh.Trimesh(np.asarray(obj.vertices), np.asarray(obj.faces), process=False)
    _, dist, _ = trimesh.proximity.closest_point(mesh, np.asarray(points))
    return float(np.max(dist))


@pytest.mark.parametrize("name", ["screwdriver", "hammer", "tweezers", YCB / "048_hammer.stl"])
@pytest.mark.parametrize("grasp", ["power", "precision"])
def test_refinement_never_lowers_the_quality(name, grasp):
    obj = gt.load_object(name, samples=400, seed=0)
    plain = gt.optimize(obj, mu=0.5, grasp=grasp, budget=2000, threads=2, refine=False)
    res = gt.optimize(obj, mu=0.5, grasp=grasp, budget=2000, threads=2, refine=True)
    assert plain.refinement is None
    default = gt.optimize(obj, mu=0.5, grasp=grasp, budget=2000, threads=2)  # refine by default
    assert default.refinement is not None and default.best.quality == res.best.quality
    r = res.refinement
    assert r is not None and r.skipped is None and r.grasps >= 1
    # The search is the same; the refinement only replaces best when it beats it.
    assert r.unrefined.quality == plain.best.quality
    np.testing.assert_array_equal(r.unrefined.indices, plain.best.indices)
    assert res.best.force_closure
    if grasp == "power":
        assert res.best.quality >= plain.best.quality
    else:
        assert res.best.quality <= plain.best.quality
    assert res.best.refined == r.refined
    if r.refined:
        assert res.best.quality != plain.best.quality
        assert on_mesh_distance(obj, res.best.points) <= 1e-9 * diagonal(obj)
        np.testing.assert_allclose(np.linalg.norm(res.best.normals, axis=1), 1.0, atol=1e-12)
        np.testing.assert_allclose(res.best.forces, res.best.normals)  # f_max 1
        q = gt.grasp_quality(res.best.points, res.best.normals, mu=0.5, torque_scale=obj.radius)
        assert q.force_closure
        value = q.epsilon if grasp == "power" else q.precision
        assert value == pytest.approx(res.best.quality, rel=1e-9)


def test_refinement_raises_a_small_samples_optimum_confirmed_by_qhull():
    # 300 samples of the YCB hammer: the search's optimum over the sample (0.1246) is far below
    # the surface's (the refinement reaches 0.138; 2000 samples give 0.1384 unrefined).
    obj = gt.load_object(YCB / "048_hammer.stl", samples=300, seed=0)
    res = gt.optimize(obj, mu=0.5, threads=2, refine=True)
    r = res.refinement
    assert r.refined and res.best.refined
    before, after = r.unrefined.epsilon, res.best.epsilon
    assert after > 1.05 * before
    assert qhull_epsilon(obj, res.best.points, res.best.normals, 0.5) == pytest.approx(after, rel=1e-9)
    assert qhull_epsilon(obj, r.unrefined.points, r.unrefined.normals, 0.5) == pytest.approx(before, rel=1e-9)
    assert on_mesh_distance(obj, res.best.points) <= 1e-9 * diagonal(obj)
    # indices: each refined contact's nearest sample.
    d = np.linalg.norm(obj.samples.points[res.best.indices] - res.best.points, axis=1)
    all_d = np.linalg.norm(obj.samples.points[None, :, :] - res.best.points[:, None, :], axis=2).min(axis=1)
    np.testing.assert_allclose(d, all_d)


def test_refinement_keeps_the_constraints_and_skips_a_mask():
    obj = gt.load_object("hammer", samples=400, seed=0)
    aperture, spacing = 0.5 * obj.radius, 0.05 * obj.radius
    box = (np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 0.0]))
    res = gt.optimize(obj, mu=0.5, budget=2000, threads=2, refine=True,
                      constraints={"max_aperture": aperture, "min_spacing": spacing, "exclude": [box]})
    p = res.best.points
    d = np.linalg.norm(p[:, None] - p[None], axis=2)[np.triu_indices(3, 1)]
    assert d.max() <= aperture and d.min() >= spacing and np.all(p[:, 2] > 0)
    mask = np.zeros(len(obj.samples.points), dtype=bool)
    res = gt.optimize(obj, mu=0.5, budget=500, threads=2, refine=True, constraints={"exclude": mask})
    assert res.refinement.skipped and "mask" in res.refinement.skipped
    assert not res.best.refined
    with pytest.raises(ValueError, match="refine"):
        gt.optimize(obj, mu=0.5, budget=100, refine="yes")


def test_cli_records_the_refinement(tmp_path):
    from click.testing import CliRunner
    from grasp_tool.cli import main

    out = tmp_path / "r"
    r = CliRunner().invoke(main, ["optimize", "--object", "screwdriver", "--samples", "250", "--refine",
                                  "--no-visuals", "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    doc = json.loads((out / "result.json").read_text())
    assert doc["parameters"]["refine"] is True
    e = doc["results"][0]
    ref = e["refinement"]
    assert ref["refined"] is True and ref["skipped"] is None
    assert ref["unrefined_epsilon"] < e["quality"]["value"]
    assert all("index" not in c for c in e["contacts"])  # mesh points, not samples
    assert len(ref["nearest_samples"]) == 3 and len(ref["unrefined_indices"]) == 3
    # evaluate reads it back: the same grasp, the same epsilon.
    (spec,) = gt.read_grasps(out / "result.json")
    q = gt.grasp_quality(spec.points, spec.normals, mu=spec.mu, torque_scale=doc["object"]["radius"])
    assert q.epsilon == pytest.approx(e["quality"]["value"], rel=1e-6)
    r = CliRunner().invoke(main, ["evaluate", "--object", "screwdriver", "--samples", "250",
                                  "--grasp-file", str(out / "result.json")])
    assert r.exit_code == 0, r.output
    out2 = tmp_path / "s"
    r = CliRunner().invoke(main, ["optimize", "--object", "screwdriver", "--samples", "250", "--no-refine",
                                  "--no-visuals", "--out", str(out2), "-q"])
    assert r.exit_code == 0, r.output
    doc = json.loads((out2 / "result.json").read_text())
    assert doc["parameters"]["refine"] is False and "refinement" not in doc["results"][0]


def test_contact_regions_need_the_sample_grasp(tmp_path):
    from click.testing import CliRunner
    from grasp_tool.cli import main

    obj = gt.load_object(YCB / "048_hammer.stl", samples=300, seed=0)
    res = gt.optimize(obj, mu=0.5, budget=2000, threads=2)
    assert res.best.refined
    with pytest.raises(ValueError, match="refine=False"):
        gt.contact_regions(obj, res, fraction=0.5)
    r = CliRunner().invoke(main, ["optimize", "--object", "hammer", "--samples", "200", "--refine", "--regions",
                                  "0.5", "--no-visuals", "--out", str(tmp_path / "r"), "-q"])
    assert r.exit_code == 2 and "--refine" in r.output
