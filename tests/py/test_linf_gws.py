"""The L-infinity grasp wrench space (issue 21): the Minkowski sum over contacts of
conv({0} U {w_i1..w_im}) (Ferrari and Canny; GraspIt!'s LInfGWS), each contact's normal force
between 0 and f_max on its own. Checked against facts that do not depend on our code: force
closure does not depend on the norm, W_L1 is inside W_Linf which is inside n W_L1, and scipy's
qhull on the (m + 1)^n points of tests/py/test_quality.py's reference."""
import numpy as np
import pytest
import scipy.spatial
import trimesh

import grasp_tool as gt

from conftest import YCB
from test_quality import REL_TOL, ref_gws_points, ref_primitive_wrenches


def ycb(name, k, seed):
    mesh = trimesh.load(YCB / f"{name}.stl")
    points, faces = trimesh.sample.sample_surface(mesh, k, seed=seed)
    normals = -mesh.face_normals[faces]
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    center = mesh.center_mass
    rho = float(np.linalg.norm(mesh.vertices - center, axis=1).max())
    return np.asarray(points), normals, center, rho


def builtin(name):
    obj = gt.load_object(name, samples=600, seed=1)
    return (np.asarray(obj.samples.points), np.asarray(obj.samples.normals),
            np.asarray(obj.center_of_mass), float(obj.radius))


def cube(per_face=40, seed=0):
    """Samples on the faces of a unit cube (inward normals): grasps from one face are coplanar
    with equal normals, from opposite faces antipodal."""
    rng = np.random.default_rng(seed)
    points, normals = [], []
    for axis in range(3):
        for side in (-0.5, 0.5):
            p = rng.uniform(-0.5, 0.5, size=(per_face, 3))
            p[:, axis] = side
            nrm = np.zeros((per_face, 3))
            nrm[:, axis] = -np.sign(side)
            points.append(p)
            normals.append(nrm)
    return np.concatenate(points), np.concatenate(normals), np.zeros(3), float(np.sqrt(0.75))


OBJECTS = {
    "ycb_hammer": lambda: ycb("048_hammer", 1500, 3),
    "ycb_phillips": lambda: ycb("043_phillips_screwdriver", 1500, 4),
    "tweezers": lambda: builtin("tweezers"),
    "cube": cube,
}


def grasp_sets(k, n, count, rng):
    """Random grasps, plus degenerate ones: a duplicated contact, all contacts in one small
    neighbourhood of the index range (nearby samples), and on the cube whole faces."""
    random = rng.integers(0, k, size=(count, n))
    dup = rng.integers(0, k, size=(count // 4, n))
    dup[:, 1] = dup[:, 0]
    dup[: count // 8, 2] = dup[: count // 8, 0]  # three copies of one contact
    return np.concatenate([random, dup])


def cube_face_grasps(n, rng, per_face=40, count=200):
    """Coplanar grasps (one face, equal normals) and two-face grasps of the cube sample."""
    face = rng.integers(0, 6, size=count)
    one = face[:, None] * per_face + rng.integers(0, per_face, size=(count, n))
    opposite = (face // 2) * 2 + (1 - face % 2)
    two = one.copy()
    two[:, 1::2] = opposite[:, None] * per_face + rng.integers(0, per_face, size=(count, len(range(1, n, 2))))
    return np.concatenate([one, two])


@pytest.fixture(scope="module", params=sorted(OBJECTS))
def obj(request):
    return request.param, OBJECTS[request.param]()


def both(points, normals, grasps, center, rho, mu, m=8, **kw):
    kw = dict(mu=mu, cone_edges=m, torque_scale=rho, center=center, threads=2, **kw)
    return (gt.evaluate_grasps(points, normals, grasps, gws="L1", **kw),
            gt.evaluate_grasps(points, normals, grasps, gws="Linf", **kw))


def test_force_closure_is_the_same_under_l1_and_linf(obj):
    """The origin is interior to either set iff the primitive wrenches positively span R^6."""
    name, (points, normals, center, rho) = obj
    rng = np.random.default_rng(21)
    total = fc_total = 0
    for n in (3, 4, 5, 6):
        for mu in (0.0, 0.2, 0.5, 1.0):
            grasps = grasp_sets(len(points), n, 320, rng)
            if name == "cube":
                grasps = np.concatenate([grasps, cube_face_grasps(n, rng)])
            l1, linf = both(points, normals, grasps, center, rho, mu)
            bad = np.flatnonzero(l1.force_closure != linf.force_closure)
            assert bad.size == 0, (f"{name} n={n} mu={mu}: {bad.size} of {len(grasps)} grasps differ, "
                                   f"first {grasps[bad[0]].tolist()}")
            assert np.array_equal(l1.rank, linf.rank)
            # Not force closure: epsilon 0 under both.
            assert np.all(linf.epsilon[~linf.force_closure] == 0)
            total += len(grasps)
            fc_total += int(l1.force_closure.sum())
            if mu == 0.0:  # frictionless point contacts need at least 7
                assert not l1.force_closure.any(), f"{name} n={n}: frictionless force closure"
    assert total >= 6000
    assert 0.02 * total < fc_total < total, f"{name}: {fc_total} of {total} force closure"


def test_epsilon_and_precision_between_l1_and_n_times_l1(obj):
    """W_L1 is inside W_Linf (a contact alone is a point of the sum) and W_Linf inside n W_L1
    (when the origin is in W_L1): eps_L1 <= eps_Linf <= n eps_L1, the same for precision."""
    name, (points, normals, center, rho) = obj
    rng = np.random.default_rng(5)
    checked = 0
    for n in (3, 4, 5, 6):
        for mu in (0.3, 0.8):
            grasps = grasp_sets(len(points), n, 240, rng)
            l1, linf = both(points, normals, grasps, center, rho, mu)
            fc = l1.force_closure
            # A rare degenerate grasp of 5-6 contacts whose expanding polytope fails has its
            # L-infinity epsilon reported as not computed (NaN: its hull is too large to build,
            # docs/grasp_analysis.md); every other one meets the bounds.
            unknown = np.isnan(linf.epsilon) & fc
            assert unknown.sum() <= max(1, 0.15 * fc.sum()), f"{name} n={n} mu={mu}: {unknown.sum()} NaN"
            if n < 5:
                assert not unknown.any()
            fc = fc & ~unknown
            e1, ei = l1.epsilon[fc], linf.epsilon[fc]
            slack = 1e-12 * linf.precision[fc]
            assert np.all(e1 <= ei + slack), f"{name} n={n} mu={mu}: eps_Linf < eps_L1"
            assert np.all(ei <= n * e1 + slack), f"{name} n={n} mu={mu}: eps_Linf > n eps_L1"
            p1, pi = l1.precision[fc], linf.precision[fc]
            assert np.all(p1 <= pi * (1 + 1e-12)) and np.all(pi <= n * p1 * (1 + 1e-12))
            # The L-infinity figures are not the L1 ones (the comparison would be empty).
            if fc.sum():
                assert np.mean(ei / e1) > 1.05 and np.mean(pi / p1) > 1.05
            checked += int(fc.sum())
    assert checked >= 100


def brute_force(points, normals, mu, m, rho, center, external=None):
    """Epsilon, precision, volume (and the margin of -external) from scipy's hull of the
    (m + 1)^n L-infinity points."""
    prim = ref_primitive_wrenches(points, normals, mu, m, rho, center)
    pts = ref_gws_points(prim, len(points), m, "Linf")
    scale = np.linalg.norm(prim, axis=1).max()  # the wrench scale: largest primitive wrench
    hull = scipy.spatial.ConvexHull(pts)
    b = -hull.equations[:, -1]
    out = dict(scale=scale, epsilon=float(b.min()), volume=float(hull.volume),
               precision=float(np.linalg.norm(pts[hull.vertices], axis=1).max()))
    if external is not None:
        out["margin"] = float((b + hull.equations[:, :-1] @ external).min())
    return out


SMALL = [(2, 8), (3, 4), (3, 5), (4, 3), (5, 3)]  # (n, m): at most 1024 points


@pytest.mark.parametrize("n,m", SMALL)
def test_epsilon_and_precision_against_a_brute_force_hull(n, m):
    points, normals, center, rho = ycb("048_hammer", 1500, 3)
    rng = np.random.default_rng(100 * n + m)
    checked = 0
    for mu in (0.4, 0.8):
        grasps = rng.integers(0, len(points), size=(300 if n > 2 else 60, n))
        fast = gt.evaluate_grasps(points, normals, grasps, mu=mu, cone_edges=m, torque_scale=rho,
                                  center=center, gws="Linf", threads=2)
        rows = np.flatnonzero(fast.force_closure)[:12]
        # The full-hull method (the hull of the (m + 1)^n sums) on those grasps and a few others.
        rows_full = np.concatenate([rows, np.flatnonzero(~fast.force_closure)[:6]])
        full = gt.evaluate_grasps(points, normals, grasps[rows_full], mu=mu, cone_edges=m,
                                  torque_scale=rho, center=center, gws="Linf", threads=2,
                                  method="full_hull")
        assert np.array_equal(fast.force_closure[rows_full], full.force_closure)
        for t, r in enumerate(rows):
            g = grasps[r]
            ref = brute_force(points[g], normals[g], mu, m, rho, center)
            where = f"n={n} m={m} mu={mu} grasp {g.tolist()}"
            assert ref["epsilon"] > REL_TOL * ref["scale"], where
            for eps, prec in ((fast.epsilon[r], fast.precision[r]), (full.epsilon[t], full.precision[t])):
                assert abs(eps - ref["epsilon"]) <= 1e-9 * ref["scale"], where
                assert abs(prec - ref["precision"]) <= 1e-9 * ref["scale"], where
            checked += 1
        # Precision is reported for every grasp: check it on some that are not force closure.
        for r in np.flatnonzero(~fast.force_closure & (fast.rank == 6))[:5]:
            g = grasps[r]
            pts = ref_gws_points(ref_primitive_wrenches(points[g], normals[g], mu, m, rho, center), n, m, "Linf")
            assert abs(fast.precision[r] - np.linalg.norm(pts, axis=1).max()) <= 1e-9 * fast.precision[r]
    if n > 2:
        assert checked >= 10, f"only {checked} force-closure grasps checked"


def test_grasp_quality_volume_and_weakest_direction_against_the_brute_force_hull():
    points, normals, center, rho = ycb("043_phillips_screwdriver", 1500, 4)
    rng = np.random.default_rng(9)
    grasps = rng.integers(0, len(points), size=(300, 3))
    batch = gt.evaluate_grasps(points, normals, grasps, mu=0.6, cone_edges=5, torque_scale=rho,
                               center=center, gws="Linf")
    idx = np.flatnonzero(batch.force_closure)[:6]
    assert len(idx) >= 3
    for r in idx:
        g = grasps[r]
        q = gt.grasp_quality(points[g], normals[g], mu=0.6, cone_edges=5, torque_scale=rho,
                             center=center, gws="Linf", volume=True)  # the volume on request (issue 17)
        ref = brute_force(points[g], normals[g], 0.6, 5, rho, center)
        assert q.force_closure
        assert abs(q.epsilon - ref["epsilon"]) <= 1e-9 * ref["scale"]
        assert abs(q.precision - ref["precision"]) <= 1e-9 * ref["scale"]
        assert q.volume == pytest.approx(ref["volume"], rel=1e-9)
        # The weakest direction's support h(a) = sum_i max(0, max_j a . w_ij) is epsilon.
        prim = ref_primitive_wrenches(points[g], normals[g], 0.6, 5, rho, center)
        a = np.asarray(q.weakest_direction)
        h = np.maximum(0.0, (prim @ a).reshape(3, 5).max(axis=1)).sum()
        assert h == pytest.approx(q.epsilon, rel=1e-9)


@pytest.mark.parametrize("gws,load_gws", [("L1", "Linf"), ("Linf", "L1"), ("Linf", None)])
def test_condition_two_on_the_chosen_set_against_the_brute_force_hull(gws, load_gws):
    points, normals, center, rho = ycb("048_hammer", 1500, 3)
    m, mu = 4, 0.5
    rng = np.random.default_rng(31)
    grasps = rng.integers(0, len(points), size=(2000, 3))
    on_linf = (load_gws or gws) == "Linf"
    # The hammer is ~0.66 kg; a load the L1 set (one f_max = 1 N for all fingers) rarely holds.
    load = np.asarray(gt.gravity_wrench(0.02, point=center, center=center, torque_scale=rho))
    res = gt.evaluate_grasps(points, normals, grasps, mu=mu, cone_edges=m, torque_scale=rho,
                             center=center, gws=gws, external_wrench=load, load_gws=load_gws)
    fc = np.flatnonzero(res.force_closure)
    rows = np.concatenate([fc[:30], np.flatnonzero(~res.force_closure & (res.rank == 6))[:20]])
    checked = agree_ok = 0
    for r in rows:
        g = grasps[r]
        prim = ref_primitive_wrenches(points[g], normals[g], mu, m, rho, center)
        pts = ref_gws_points(prim, 3, m, "Linf" if on_linf else "L1")
        hull = scipy.spatial.ConvexHull(pts)
        margin = float((-hull.equations[:, -1] + hull.equations[:, :-1] @ load).min())
        scale = np.linalg.norm(pts, axis=1).max()
        assert bool(res.external_ok[r]) == (margin > REL_TOL * scale), f"grasp {g.tolist()}"
        if res.external_ok[r]:
            q = gt.grasp_quality(points[g], normals[g], mu=mu, cone_edges=m, torque_scale=rho,
                                 center=center, gws=gws, external_wrench=load, load_gws=load_gws)
            assert abs(q.external_margin - margin) <= 1e-9 * scale
            agree_ok += 1
        checked += 1
    assert checked >= 45 and agree_ok >= 3


def test_linf_holds_loads_that_l1_does_not():
    """L1 bounds the sum of the normal forces by f_max, L-infinity each contact's: a load held
    under L1 is held under L-infinity, and some held under L-infinity are not under L1."""
    points, normals, center, rho = ycb("048_hammer", 1500, 3)
    rng = np.random.default_rng(2)
    grasps = rng.integers(0, len(points), size=(2000, 4))
    load = np.asarray(gt.gravity_wrench(0.05, point=center, center=center, torque_scale=rho))
    kw = dict(mu=0.5, torque_scale=rho, center=center, external_wrench=load, threads=2)
    l1 = gt.evaluate_grasps(points, normals, grasps, gws="L1", **kw)
    mixed = gt.evaluate_grasps(points, normals, grasps, gws="L1", load_gws="Linf", **kw)
    assert np.array_equal(l1.force_closure, mixed.force_closure)
    assert np.array_equal(l1.epsilon, mixed.epsilon)  # condition 1 figures are the L1 ones
    assert not np.any(l1.external_ok & ~mixed.external_ok)
    assert np.sum(mixed.external_ok & ~l1.external_ok) > 0


def test_load_gws_is_checked():
    points, normals, center, rho = cube()
    with pytest.raises(ValueError, match="load_gws"):
        gt.evaluate_grasps(points, normals, np.zeros((1, 3), int), mu=0.5, torque_scale=rho,
                           external_wrench=np.zeros(6), load_gws="L2")
