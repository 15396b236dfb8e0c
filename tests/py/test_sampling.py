"""Surface samples: on the surface, inward unit normals (checked by trimesh's ray-based
containment), deterministic for a seed and independent of the thread count."""
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from grasp_tool import load_object

from conftest import YCB


def reference_mesh(obj, source):
    """The file's mesh read by trimesh, moved into the object frame."""
    mesh = trimesh.load(source, force="mesh")
    mesh.apply_translation(-obj.frame_origin)
    return mesh


@pytest.mark.parametrize("stem", ["043_phillips_screwdriver", "048_hammer"])
@pytest.mark.parametrize("even", [False, True])
def test_normals_point_inward_and_points_lie_on_the_surface(stem, even):
    path = YCB / f"{stem}.stl"
    obj = load_object(path, samples=500, seed=11, even=even)
    mesh = reference_mesh(obj, path)
    p, n = obj.samples.points, obj.samples.normals
    assert p.shape == (500, 3)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    # On the surface: trimesh's closest point is the point itself.
    _, dist, _ = trimesh.proximity.closest_point(mesh, p)
    assert dist.max() < 1e-9
    # Inward: a step of 0.1 mm along n enters the solid, a step against it leaves it.
    eps = 1e-4
    inside = mesh.contains(p + eps * n)
    outside = mesh.contains(p - eps * n)
    assert inside.mean() == 1.0, np.flatnonzero(~inside)
    assert outside.mean() == 0.0, np.flatnonzero(outside)
    # The normal is that of the face the point lies on (trimesh's normals point outward).
    np.testing.assert_allclose(n, -mesh.face_normals[obj.samples.faces], atol=1e-6)


def test_deterministic_for_a_seed():
    path = YCB / "048_hammer.stl"
    a = load_object(path, samples=300, seed=5)
    b = load_object(path, samples=300, seed=5)
    c = load_object(path, samples=300, seed=6)
    np.testing.assert_array_equal(a.samples.points, b.samples.points)
    np.testing.assert_array_equal(a.samples.normals, b.samples.normals)
    assert np.abs(a.samples.points - c.samples.points).max() > 1e-3
    # A prefix property: sample k depends only on (seed, k).
    d = load_object(path, samples=100, seed=5)
    np.testing.assert_array_equal(d.samples.points, a.samples.points[:100])


def test_independent_of_the_thread_count():
    code = ("import hashlib, sys, grasp_tool; o = grasp_tool.load_object(sys.argv[1], "
            "samples=60000, seed=9); e = grasp_tool.load_object(sys.argv[1], samples=1500, "
            "seed=9, even=True); print(hashlib.sha256(o.samples.points.tobytes() + "
            "e.samples.points.tobytes()).hexdigest())")
    digests = set()
    for threads in ("1", "2", "4"):
        env = dict(os.environ, OMP_NUM_THREADS=threads)
        run = subprocess.run([sys.executable, "-c", code, str(YCB / "048_hammer.stl")],
                             env=env, capture_output=True, text=True, timeout=120, check=True)
        digests.add(run.stdout.strip())
    assert len(digests) == 1


def test_density_follows_area():
    # A box whose face pairs have areas in ratio 6 : 3 : 2.
    box = trimesh.creation.box(extents=(0.3, 0.2, 0.1))
    obj = load_object(box, samples=60000, seed=1)
    axis = np.argmax(np.abs(obj.samples.normals), axis=1)
    counts = np.bincount(axis, minlength=3)
    areas = np.array([0.2 * 0.1, 0.3 * 0.1, 0.3 * 0.2])  # faces normal to x, y, z
    p = areas / areas.sum()
    sd = np.sqrt(60000 * p * (1 - p))
    assert np.all(np.abs(counts - 60000 * p) < 5 * sd), (counts, 60000 * p)


def test_even_samples_are_evenly_spaced():
    from scipy.spatial import cKDTree

    path = YCB / "044_flat_screwdriver.stl"
    rnd = load_object(path, samples=1000, seed=2)
    even = load_object(path, samples=1000, seed=2, even=True)
    assert even.samples.points.shape == (1000, 3)
    d_rnd = cKDTree(rnd.samples.points).query(rnd.samples.points, k=2)[0][:, 1]
    d_even = cKDTree(even.samples.points).query(even.samples.points, k=2)[0][:, 1]
    # Blue noise: no clumps (nearest neighbours far more uniform than i.i.d. points).
    assert d_even.min() > 5 * d_rnd.min()
    assert d_even.std() / d_even.mean() < 0.5 * d_rnd.std() / d_rnd.mean()


def test_zero_samples():
    obj = load_object(YCB / "048_hammer.stl", samples=0)
    assert obj.samples.points.shape == (0, 3) and obj.samples.normals.shape == (0, 3)
