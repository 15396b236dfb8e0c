"""Grasp wrench spaces, force closure, quality measures, Jacobians and ellipsoids.

Thin checked wrappers over the C++ core (``grasp_tool._core``). Conventions are those of
docs/conventions.md: inward unit normals, positions in metres (object frame), wrenches
``[force; torque / torque_scale]`` in newtons. Arrays of points are ``(n, 3)`` here and
``3 x n`` in C++.
"""
from __future__ import annotations

import math

import numpy as np

from . import _core

#: Most threads and friction-cone edges a call accepts (the C++ bounds, cpp/src/thread_count.hpp
#: and check.hpp): a million threads crashed OpenMP, 10^9 edges asked for 144 GB.
MAX_THREADS = 1024
MAX_CONE_EDGES = 1024

__all__ = [
    "grasp_quality",
    "evaluate_grasps",
    "grasp_matrix",
    "ellipsoids",
    "value_function",
    "gravity_wrench",
    "load_wrench",
]


#: The library's wrench-space defaults (C++ WrenchSpaceOptions), read once so that no caller
#: repeats them.
_DEFAULTS = _core.WrenchSpaceOptions()
DEFAULT_CONE_EDGES = int(_DEFAULTS.cone_edges)
DEFAULT_F_MAX = float(_DEFAULTS.f_max)


def _points(name, value, n=None):
    """(n, 3) finite float array, or ValueError naming the argument."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 1 and a.shape[0] == 3 and n in (None, 1):
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n) or a.shape[0] == 0:
        want = f"({n}, 3)" if n is not None else "(n, 3) with n >= 1"
        raise ValueError(f"{name}: expected an array of shape {want}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite values, got NaN or Inf at row "
                         f"{int(np.argwhere(~np.isfinite(a))[0, 0])}")
    return a


def _vector(name, value, size):
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.shape != (size,):
        raise ValueError(f"{name}: expected {size} values, got shape {np.shape(value)}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite values, got {a.tolist()}")
    return a


def _positive(name, value, allow_zero=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name}: expected a finite value {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return v


def _cone_edges(value):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not 3 <= value <= MAX_CONE_EDGES:
        raise ValueError(f"cone_edges: expected an integer in [3, {MAX_CONE_EDGES}], got {value!r}")
    return int(value)


def _gws(value):
    table = {"L1": _core.GwsType.L1, "LINF": _core.GwsType.LInfinity,
             "L-INFINITY": _core.GwsType.LInfinity, "LINFINITY": _core.GwsType.LInfinity}
    key = str(value).upper()
    if key not in table:
        raise ValueError(f"gws: expected 'L1' or 'Linf', got {value!r}")
    return table[key]


def _load_gws(value):
    """None (condition 2 on the GWS itself) or 'L1' / 'Linf'."""
    if value is None:
        return None
    try:
        return _gws(value)
    except ValueError:
        raise ValueError(f"load_gws: expected None, 'L1' or 'Linf', got {value!r}") from None


def _options(*, cone_edges, f_max, torque_scale, center, gws, external_wrench, load_gws=None):
    o = _core.WrenchSpaceOptions()
    o.cone_edges = _cone_edges(cone_edges)
    o.f_max = _positive("f_max", f_max)
    o.torque_scale = _positive("torque_scale", torque_scale)
    o.center = _vector("center", center, 3)
    o.gws = _gws(gws)
    if external_wrench is not None:
        o.has_external_wrench = True
        o.external_wrench = _vector("external_wrench", external_wrench, 6)
    o.load_gws = _load_gws(load_gws)
    return o


def grasp_quality(points, normals, *, mu, torque_scale, cone_edges=DEFAULT_CONE_EDGES, f_max=DEFAULT_F_MAX,
                  forces=None, center=(0.0, 0.0, 0.0), gws="L1", external_wrench=None, volume=False,
                  load_gws=None):
    """Force closure and quality of one grasp given by explicit contacts.

    points, normals: (n, 3) contact positions (m) and inward unit normals.
    mu: friction coefficient, a scalar or n values.
    forces: None (every contact pushes with f_max), n measured normal forces (N), or (n, 3)
        measured force vectors (N) -- then contacts outside their friction cone are flagged in
        ``.slipping``.
    gws: "L1" (the sum of the normal forces is at most f_max) or "Linf" (each contact's normal
        force is between 0 and f_max: the Minkowski sum over contacts of conv({0} U cone edges)).
        Force closure is the same under both; epsilon, precision and volume differ.
    external_wrench: 6-vector load to resist (condition 2), e.g. gravity_wrench(...).
    volume: also compute the 6-volume of the GWS (the full hull and one determinant per facet);
        otherwise ``.volume`` is NaN and, without an external wrench, epsilon comes from the
        fast path (agreeing with the full hull to 1e-12 of the wrench scale).
    load_gws: the GWS condition 2 is judged on: None (the same as ``gws``), "L1" (all fingers
        together hold the load with one f_max) or "Linf" (each finger pushes with up to f_max:
        "can these fingers hold this weight").
    Returns an object with ``force_closure, epsilon, precision, volume, rank, external_ok,
    external_margin, slipping, weakest_direction, normal_forces``.
    """
    p = _points("points", points)
    n = p.shape[0]
    nrm = _points("normals", normals, n)
    c = _core.Contacts()
    c.positions = p.T
    c.normals = nrm.T
    mu_arr = np.atleast_1d(np.asarray(mu, dtype=float))
    if mu_arr.ndim != 1 or mu_arr.shape[0] not in (1, n):
        raise ValueError(f"mu: expected a scalar or {n} values, got shape {np.shape(mu)}")
    if not np.all(np.isfinite(mu_arr)) or np.any(mu_arr < 0):
        raise ValueError(f"mu: expected finite values >= 0, got {mu_arr.tolist()}")
    c.mu = mu_arr
    if forces is not None:
        f = np.asarray(forces, dtype=float)
        if f.shape == (n,):
            if not np.all(np.isfinite(f)) or np.any(f < 0):
                raise ValueError(f"forces: expected finite normal forces >= 0, got {f.tolist()}")
            c.normal_forces = f
        elif f.shape == (n, 3):
            c.force_vectors = _points("forces", f, n).T
        else:
            raise ValueError(f"forces: expected shape ({n},) or ({n}, 3), got {f.shape}")
    opts = _options(cone_edges=cone_edges, f_max=f_max, torque_scale=torque_scale,
                    center=center, gws=gws, external_wrench=external_wrench, load_gws=load_gws)
    if not isinstance(volume, (bool, np.bool_)):
        raise ValueError(f"volume: expected True or False, got {volume!r}")
    return _core.evaluate_contacts(c, opts, bool(volume))


class GraspBatch:
    """Results of evaluate_grasps: arrays of length k."""

    def __init__(self, force_closure, epsilon, precision, rank, external_ok, stage, stats):
        self.force_closure = force_closure
        self.epsilon = epsilon
        self.precision = precision
        self.rank = rank
        self.external_ok = external_ok
        self.stage = stage
        self.stats = stats

    def __len__(self):
        return len(self.epsilon)


def evaluate_grasps(points, normals, grasps, *, mu, torque_scale, cone_edges=DEFAULT_CONE_EDGES, f_max=DEFAULT_F_MAX,
                    center=(0.0, 0.0, 0.0), gws="L1", external_wrench=None, threads=None,
                    method="fast", load_gws=None):
    """Evaluate k grasps given as a (k, n) int array of indices into ``points``.

    Parallel across grasps (OpenMP, ``threads`` threads, default all); the results do not
    depend on the thread count. Returns arrays ``.force_closure`` (k,), ``.epsilon`` (k,),
    ``.precision`` (k,), ``.rank``, ``.external_ok``, ``.stage`` and the fast-path counters
    ``.stats`` (a dict). ``gws``, ``external_wrench`` and ``load_gws`` as in grasp_quality.
    """
    p = _points("points", points)
    nrm = _points("normals", normals, p.shape[0])
    g = np.asarray(grasps)
    if g.ndim != 2 or g.shape[1] == 0 or (g.size and not np.issubdtype(g.dtype, np.integer)):
        raise ValueError(f"grasps: expected a (k, n) integer array with n >= 1, got shape "
                         f"{g.shape} and dtype {g.dtype}")
    if g.size and (g.min() < 0 or g.max() >= p.shape[0]):
        raise ValueError(f"grasps: expected indices in [0, {p.shape[0]}), got values in "
                         f"[{g.min()}, {g.max()}]")
    mu = _positive("mu", mu, allow_zero=True)
    if threads is None:
        threads = 0
    elif (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
          or not 1 <= threads <= MAX_THREADS):
        raise ValueError(f"threads: expected None or an integer in [1, {MAX_THREADS}], got {threads!r}")
    if method not in ("fast", "full_hull"):
        raise ValueError(f"method: expected 'fast' or 'full_hull', got {method!r}")
    opts = _options(cone_edges=cone_edges, f_max=f_max, torque_scale=torque_scale,
                    center=center, gws=gws, external_wrench=external_wrench, load_gws=load_gws)
    problem = _core.GraspProblem(p.T, nrm.T, mu, opts)
    out = _core.evaluate_grasps_arrays(problem, np.ascontiguousarray(g, dtype=np.int32),
                                       int(threads), method == "full_hull")
    return GraspBatch(**out)


def grasp_matrix(points, center=(0.0, 0.0, 0.0), torque_scale=1.0):
    """Grasp matrix G (6, 3n): blocks [I; [p_i - c]x / torque_scale] (docs/conventions.md)."""
    p = _points("points", points)
    return _core.grasp_matrix(p.T, _vector("center", center, 3),
                              _positive("torque_scale", torque_scale))


def ellipsoids(points=None, *, torque_scale=1.0, center=(0.0, 0.0, 0.0), hand_jacobian=None,
               H=None, power=1.0):
    """Wrench and velocity ellipsoids of H = G J_h^{-T} (pseudo-inverse when not square).

    Give either contact ``points`` (n, 3) (with ``torque_scale``, ``center`` and optionally a
    (3n, q) ``hand_jacobian``; default point fingers, J_h = I) or ``H`` (6, q) directly.
    Returns singular values, axes (6, r), wrench and velocity semi-axes, rank, minimum singular
    value, wrench-ellipsoid volume and isotropy index.
    """
    if (points is None) == (H is None):
        raise ValueError("ellipsoids: expected exactly one of points and H, got "
                         f"{'both' if points is not None else 'neither'}")
    if H is None:
        G = grasp_matrix(points, center, torque_scale)
        if hand_jacobian is None:
            H = G
        else:
            J = np.asarray(hand_jacobian, dtype=float)
            if J.ndim != 2 or J.shape[0] != G.shape[1]:
                raise ValueError(f"hand_jacobian: expected shape ({G.shape[1]}, q), got {J.shape}")
            H = _core.hand_object_jacobian(G, J)
    H = np.asarray(H, dtype=float)
    if H.ndim != 2 or H.shape[0] != 6 or H.shape[1] == 0:
        raise ValueError(f"H: expected shape (6, q) with q >= 1, got {H.shape}")
    return _core.ellipsoids(H, _positive("power", power))


def value_function(q_operator, q_optimum, kind="power"):
    """Operator's grasp against the optimum: power Q_op / Q_opt, precision Q_opt / Q_op.

    1 matches the optimum, > 1 beats it; 0 when the operator's grasp does not qualify.
    """
    kinds = {"power": _core.QualityType.Power, "precision": _core.QualityType.Precision}
    if kind not in kinds:
        raise ValueError(f"kind: expected 'power' or 'precision', got {kind!r}")
    return _core.value_function(float(q_operator), float(q_optimum), kinds[kind])


def load_wrench(*, load=None, mass=None, torque_scale, center=(0.0, 0.0, 0.0),
                gravity=(0.0, 0.0, -9.81)):
    """The external wrench to resist (condition 2) in the library's convention
    [force (N); torque / torque_scale (N)], from a physical load and/or an object's weight.

    load: None or 6 numbers [force (N); torque (N m) about ``center``], object frame.
    mass: None or kg: the object's weight under ``gravity`` (m/s^2) acting at ``center``.
    Returns a (6,) array, or None when neither is given.
    """
    if load is None and mass is None:
        return None
    rho = _positive("torque_scale", torque_scale)
    c = _vector("center", center, 3)
    w = np.zeros(6)
    if load is not None:
        f = _vector("load", load, 6)
        w += np.concatenate([f[:3], f[3:] / rho])
    if mass is not None:
        w += np.asarray(gravity_wrench(mass, gravity, point=c, center=c, torque_scale=rho),
                        dtype=float).reshape(6)
    return w


def gravity_wrench(mass, gravity=(0.0, 0.0, -9.81), *, point=(0.0, 0.0, 0.0),
                   center=(0.0, 0.0, 0.0), torque_scale):
    """External wrench of gravity on ``mass`` (kg) acting at ``point``: [m g; (p - c) x m g / rho]."""
    return _core.gravity_wrench(_positive("mass", mass, allow_zero=True),
                                _vector("gravity", gravity, 3), _vector("point", point, 3),
                                _vector("center", center, 3),
                                _positive("torque_scale", torque_scale))
