"""What a program embedding grasp_tool gets without the command line: light imports, one thread
when it asks for one, grasp files read by the library, results that go back onto the mesh file."""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh

import grasp_tool as gt
from conftest import YCB

REPO = YCB.parents[2]


def run_python(code: str, **env) -> str:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("OMP_")}
    clean.update(OPENBLAS_NUM_THREADS="1", OMP_PROC_BIND="false", **env)  # numpy's BLAS: one thread
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, env=clean, timeout=300)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_import_loads_no_rendering_or_mesh_library():
    out = run_python("""
        import sys
        import grasp_tool, grasp_tool.cli, grasp_tool.visuals, grasp_tool.results
        print(sorted(m for m in ("vtk", "pyvista", "trimesh", "scipy", "jsonschema") if m in sys.modules))
    """)
    assert out.strip() == "[]"


THREADS = """
    import os, grasp_tool as gt
    def threads():
        return len(os.listdir("/proc/self/task"))
    n = {n}
    big = gt.load_object("hammer", samples=60000, seed=1, threads=n)  # parallel sampling from 50000
    after_sampling = threads()
    obj = gt.load_object("hammer", samples=600, seed=1, threads=n)
    gt.optimize(obj, budget=300, threads=n, seed=0)  # the kNN graph build and the search
    print(after_sampling, threads())
"""


@pytest.mark.skipif(not os.path.isdir("/proc/self/task") or (os.cpu_count() or 1) < 2,
                    reason="needs Linux /proc and two cores")
def test_one_thread_means_one_thread():
    # OpenMP starts its worker threads at the first parallel region and keeps them, so the
    # process's thread count tells whether any step ran on more than the calling thread.
    one = [int(x) for x in run_python(THREADS.format(n=1)).split()]
    assert one == [1, 1]
    two = [int(x) for x in run_python(THREADS.format(n=2)).split()]
    assert two[0] >= 2  # the check itself can see a second thread


def test_sampling_does_not_depend_on_threads():
    a = gt.load_object("hammer", samples=60000, seed=3, threads=1)
    b = gt.load_object("hammer", samples=60000, seed=3, threads=2)
    np.testing.assert_array_equal(a.samples.points, b.samples.points)
    with pytest.raises(ValueError, match="threads"):
        gt.load_object("hammer", samples=10, threads=0)


def test_read_grasps_of_a_grasp_file(tmp_path):
    f = tmp_path / "g.json"
    contacts = [{"position": [0.0, 0.0, 0.01 * k], "normal": [1.0, 0.0, 0.0], "force": 2.0} for k in range(3)]
    f.write_text(json.dumps({"format": "grasp-tool-grasp", "version": 1, "mu": 0.4,
                             "target": {"grasp": "precision", "quality": 0.5}, "contacts": contacts}))
    (spec,) = gt.read_grasps(f)
    assert spec.points.shape == (3, 3) and spec.points[2, 2] == pytest.approx(0.02)
    assert spec.normals.shape == (3, 3) and spec.forces.tolist() == [2.0, 2.0, 2.0]
    assert (spec.grasp, spec.mu, spec.target, spec.indices) == ("precision", 0.4, 0.5, None)
    for data, needle in [({"contacts": contacts, "targett": {}}, "unknown key 'targett'"),
                         ({"contacts": [{**contacts[0], "positon": [0, 0, 0]}] + contacts[1:]},
                          "contact 1: unknown key 'positon'"),
                         ({"contacts": contacts, "mu": True}, "mu"),
                         ({"contacts": contacts[:1]}, "2 to 16 contacts")]:
        f.write_text(json.dumps(data))
        with pytest.raises(ValueError, match=needle) as info:
            gt.read_grasps(f)
        assert str(f) in str(info.value)


@pytest.fixture(scope="module")
def hammer_in_mm(tmp_path_factory):
    """The YCB hammer written in millimetres with its origin far from the centre of mass."""
    mesh = trimesh.load(YCB / "048_hammer.stl", force="mesh")
    mesh.apply_translation([0.3, -0.2, 0.1])
    mesh.apply_scale(1000.0)
    path = tmp_path_factory.mktemp("mm") / "hammer_mm.stl"
    mesh.export(path)
    return path, mesh


def test_results_go_back_onto_the_mesh_file(hammer_in_mm, tmp_path):
    from grasp_tool import results as R

    path, mesh = hammer_in_mm
    obj = gt.load_object(path, units="mm", samples=400, seed=2)
    res = gt.optimize(obj, budget=400, seed=1)
    assert res.found
    entry = R.result_entry(obj, res, "power", 0.5, obj.radius)
    file_points = np.array([c["position_file"] for c in entry["contacts"]])
    # On the original file's surface (its own units, mm), to 1e-6 of the object's size.
    _, distance, _ = trimesh.proximity.closest_point(mesh, file_points)
    assert distance.max() < 1e-6 * mesh.extents.max()
    # The object-frame positions are not on it: the check can fail.
    _, d_obj, _ = trimesh.proximity.closest_point(mesh, np.asarray(res.best.points))
    assert d_obj.min() > 1.0


def test_result_json_round_trips_through_read_grasps(hammer_in_mm, tmp_path):
    from grasp_tool.cli import main

    path, _ = hammer_in_mm
    out = tmp_path / "run"
    with pytest.raises(SystemExit) as done:
        main(["optimize", "--mesh", str(path), "--units", "mm", "--samples", "300", "--budget", "300",
              "--no-visuals", "--out", str(out), "--quiet"])
    assert done.value.code == 0
    doc = json.loads((out / "result.json").read_text())
    assert doc["schema_version"] == 2
    (spec,) = gt.read_grasps(out / "result.json")
    row = doc["results"][0]
    np.testing.assert_allclose(spec.points, [c["position"] for c in row["contacts"]])
    if row.get("refinement", {}).get("refined"):  # mesh points (docs/search.md, "Surface refinement")
        assert spec.indices is None and all("index" not in c for c in row["contacts"])
    else:
        assert spec.indices.tolist() == [c["index"] for c in row["contacts"]]
    assert spec.target == row["quality"]["value"] and spec.object["sha256"] == doc["object"]["sha256"]
    # A version 1 file (no position_file, nor the results' f_max, min_spacing and warnings of
    # version 2) is still read.
    old = json.loads(json.dumps(doc))
    old["schema"], old["schema_version"] = "urn:grasp-tool:result-1", 1
    for r in old["results"]:
        for key in ("f_max", "min_spacing", "warnings"):
            del r[key]
        r.pop("refinement", None)  # (version 1 had no refinement)
        for c in r["contacts"]:
            del c["position_file"]
    (tmp_path / "old.json").write_text(json.dumps(old))
    (spec1,) = gt.read_grasps(tmp_path / "old.json")
    np.testing.assert_array_equal(spec1.points, spec.points)
    # An unknown key in a result.json names where it is.
    doc["results"][0]["contacts"][0]["positon"] = [0, 0, 0]
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="results/0/contacts/0"):
        gt.read_grasps(tmp_path / "bad.json")


def test_defaults_come_from_the_library():
    from grasp_tool import _core
    from grasp_tool.quality import DEFAULT_CONE_EDGES, DEFAULT_F_MAX

    o = _core.WrenchSpaceOptions()
    assert (DEFAULT_CONE_EDGES, DEFAULT_F_MAX) == (o.cone_edges, o.f_max)


def test_load_wrench_matches_gravity_wrench():
    c = np.array([0.01, -0.02, 0.03])
    w = gt.quality.load_wrench(load=[1, 2, 3, 0.4, 0.5, 0.6], mass=0.2, torque_scale=0.1, center=c)
    g = gt.gravity_wrench(0.2, point=c, center=c, torque_scale=0.1)
    np.testing.assert_allclose(w, np.array([1, 2, 3, 4, 5, 6]) + g)
    assert gt.quality.load_wrench(torque_scale=0.1) is None
