"""Optimal grasp search: the Grasp Generation List, the paper's genetic algorithm and the default.

``optimize(obj, ...)`` searches the surface sample of an object (what ``load_object`` returns)
for the best force-closure grasp with ``contacts`` contacts, for each friction coefficient and
grasp type asked for. The search runs in C++ (``grasp_tool._core.optimize_grasp``) with the GIL
released; see docs/search.md for the strategies, determinism and budget semantics.

Arrays are numpy, points ``(n, 3)`` in metres in the object frame, normals inward unit.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from . import _core
from .quality import DEFAULT_CONE_EDGES, DEFAULT_F_MAX, MAX_THREADS, _options, _points, load_wrench

__all__ = ["optimize", "Constraints", "Grasp", "GraspTable", "SearchStats", "OptimizeResult",
           "Refinement"]

#: GGL rows refined, evaluations per row, restarts per row (docs/search.md, "Surface
#: refinement"; the C++ RefineOptions defaults).
REFINE_ROWS = 4
REFINE_EVALUATIONS = 1000
REFINE_RESTARTS = 0


def default_refine(strategy: str, certify: bool) -> bool:
    """optimize()'s ``refine`` when None: on for the default strategy (measured: better grasps
    at about 1-2% of a run's time, docs/search.md "Surface refinement"), off for the paper's
    GA (reproduced as published) and with ``certify`` (a proof over the sample)."""
    return strategy == "default" and not certify


GRASP_TYPES = ("power", "precision")
STRATEGIES = ("default", "paper")


@dataclass
class Constraints:
    """Gripper constraints every returned grasp respects.

    max_aperture: largest distance between two contacts (m), None for no limit.
    min_spacing: smallest distance between two contacts (m), 0 for any distinct samples.
    exclude: excluded regions, either a list of boxes ``(min_xyz, max_xyz)`` (or dicts with
        keys ``min`` and ``max``) in the object frame (m), or a boolean mask over the sample
        points, shape ``(K,)``, True = the sample may not be a contact.
    """

    max_aperture: Optional[float] = None
    min_spacing: float = 0.0
    exclude: object = None

    @classmethod
    def from_value(cls, value) -> "Constraints":
        """None, a Constraints, or a dict with the keys max_aperture, min_spacing, exclude."""
        if value is None:
            return cls()
        if isinstance(value, Constraints):
            return value
        if isinstance(value, dict):
            unknown = set(value) - {"max_aperture", "min_spacing", "exclude"}
            if unknown:
                raise ValueError(f"constraints: expected the keys max_aperture, min_spacing, exclude, "
                                 f"got unknown key(s) {sorted(unknown)}")
            return cls(**value)
        raise ValueError(f"constraints: expected None, a dict or a Constraints, got {type(value).__name__}")


@dataclass
class Grasp:
    """One grasp: ``indices`` (n,) into the sample, ``points``/``normals``/``forces`` (n, 3).

    ``forces`` are the planned contact forces ``f_max * normal`` (N, on the object).
    ``quality`` is epsilon for a power grasp, the precision measure for a precision grasp.
    """

    indices: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    forces: np.ndarray
    quality: float
    force_closure: bool
    epsilon: float
    precision: float
    rank: int
    weakest_direction: np.ndarray
    #: True when the contacts come from the surface refinement (``optimize(refine=True)``):
    #: points of the mesh with its normals, not samples; ``indices`` then holds each
    #: contact's nearest sample (for readers that need a sample row), not the contact itself.
    refined: bool = False


@dataclass
class GraspTable:
    """The Grasp Generation List, best first: ``indices`` (R, n), ``points``/``normals``/
    ``forces`` (R, n, 3), ``quality``/``epsilon``/``precision`` (R,), ``force_closure`` (R,)."""

    indices: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    forces: np.ndarray
    quality: np.ndarray
    epsilon: np.ndarray
    precision: np.ndarray
    force_closure: np.ndarray

    def __len__(self) -> int:
        return int(self.indices.shape[0])


@dataclass
class SearchStats:
    """Counters: ``evaluations`` (grasp evaluations, force closure or not; ``seed_evaluations``
    of them in the random phase: paper's initial population, default's seeding), ``force_closure``
    (of those, qualifying), ``pruned`` (candidates decided by a bound or a constraint without an
    evaluation), ``infeasible`` (paper: children violating a constraint), ``generations``
    (paper: generations run; default: rounds), ``children``, ``tasks``, ``threads``,
    ``seconds`` (wall), ``cancelled``, ``time_limited``."""

    evaluations: int
    seed_evaluations: int
    force_closure: int
    pruned: int
    infeasible: int
    generations: int
    children: int
    tasks: int
    threads: int
    seconds: float
    cancelled: bool
    time_limited: bool


@dataclass
class Certificate:
    """Proof of optimality over the sample (``optimize(..., certify=True)``; 3 contacts, power,
    L1): ``complete`` (the branch and bound over every sample as an anchor ran to its end),
    ``upper_bound`` (no qualifying grasp over the sample has epsilon above it), ``gap``
    (``(upper_bound - best epsilon) / upper_bound``, 0 when the returned grasp is proven optimal
    over the sample), ``anchors``/``anchors_done``, ``evaluations`` (the certificate's own, not in
    ``stats``), ``pairs`` (candidate pairs the bounds left to rank), ``improved`` (it found a
    better grasp than the search), ``seconds`` (its wall time)."""

    complete: bool
    upper_bound: float
    gap: float
    anchors: int
    anchors_done: int
    evaluations: int
    pairs: int
    improved: bool
    seconds: float


@dataclass
class Refinement:
    """The surface refinement of a result (``optimize(..., refine=True)``; docs/search.md,
    "Surface refinement"): ``refined`` (a refined grasp beat the search's best over the
    sample, and ``result.best`` is it), ``skipped`` (None, or why nothing was refined),
    ``unrefined`` (the search's best over the sample, a Grasp), ``grasps`` (GGL rows refined),
    ``row`` (the row the returned grasp started from, None when not refined), ``moves`` and
    ``evaluations`` (summed over the rows), ``seconds`` (wall time, not in ``stats``)."""

    refined: bool
    skipped: Optional[str]
    unrefined: Optional[Grasp]
    grasps: int = 0
    row: Optional[int] = None
    moves: int = 0
    evaluations: int = 0
    seconds: float = 0.0


@dataclass
class OptimizeResult:
    """Result for one (mu, grasp type): ``best`` (a Grasp, None when nothing qualified),
    ``ggl`` (GraspTable), ``stats`` (SearchStats), ``history`` (best quality per generation
    (paper) or step (default), NaN before the first force-closure grasp)."""

    best: Optional[Grasp]
    ggl: GraspTable
    stats: SearchStats
    history: np.ndarray
    mu: float
    grasp: str
    strategy: str
    contacts: int
    seed: int
    gws: str
    constraints: Constraints = field(default_factory=Constraints)
    #: What the search used (cone_edges, f_max, torque_scale, external_wrench, neighbors), so
    #: that contact_regions() evaluates the same wrench space.
    wrench_options: Optional[dict] = None
    certificate: Optional[Certificate] = None
    #: Set when refine was (None otherwise).
    refinement: Optional[Refinement] = None

    @property
    def found(self) -> bool:
        return self.best is not None


def _int(name, value, lo, hi=None):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < lo or (
            hi is not None and value > hi):
        rng = f"in {lo}..{hi}" if hi is not None else f">= {lo}"
        raise ValueError(f"{name}: expected an integer {rng}, got {value!r}")
    return int(value)


def _real(value):
    """float(value) for a real number; NaN for anything else (a string, a bool, an array), so
    that the caller's range check names the field."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return math.nan
    return float(value)


def _mus(mu):
    values = list(mu) if isinstance(mu, (list, tuple, np.ndarray)) else [mu]
    if not values:
        raise ValueError("mu: expected a friction coefficient >= 0 or a non-empty list, got []")
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v) or v < 0:
            raise ValueError(f"mu: expected finite friction coefficients >= 0, got {v!r}")
        out.append(float(v))
    return out


def _budget(budget):
    """(max_evaluations, max_seconds); 0 means the strategy's default / no limit."""
    if budget is None:
        return 0, 0.0
    if isinstance(budget, numbers.Integral) and not isinstance(budget, bool):
        if not 1 <= budget < 2**63:  # the C++ counter is int64
            raise ValueError(f"budget: expected a positive number of evaluations (< 2**63), got {budget!r}")
        return int(budget), 0.0
    if isinstance(budget, str) and budget.strip().lower().endswith("s"):
        try:
            return 0, _seconds(float(budget.strip()[:-1]), budget)
        except ValueError:
            pass
    if isinstance(budget, dict):
        unknown = set(budget) - {"evaluations", "seconds"}
        if not unknown and budget:
            ev = budget.get("evaluations")
            ev = 0 if ev is None else _int("budget['evaluations']", ev, 1, 2**63 - 1)
            sec = budget.get("seconds")
            return ev, 0.0 if sec is None else _seconds(sec, budget)
    raise ValueError("budget: expected None, an int number of evaluations, a string like '2s', or "
                     f"a dict with keys 'evaluations' and/or 'seconds', got {budget!r}")


def _seconds(value, original):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
            math.isfinite(value) and value > 0):
        raise ValueError(f"budget: expected a positive finite number of seconds, got {original!r}")
    return float(value)


def _boxes_or_mask(exclude, k):
    """(list of (min, max) boxes, allowed mask or None)."""
    if exclude is None:
        return [], None
    if isinstance(exclude, np.ndarray) and exclude.dtype == bool:
        if exclude.shape != (k,):
            raise ValueError(f"constraints['exclude']: expected a boolean mask of shape ({k},), "
                             f"got shape {exclude.shape}")
        return [], ~exclude
    boxes = []
    for i, box in enumerate(list(exclude)):
        if isinstance(box, dict):
            lo, hi = box.get("min"), box.get("max")
        else:
            try:
                lo, hi = box
            except (TypeError, ValueError):
                lo = hi = None
        try:
            lo = np.asarray(lo, dtype=float).reshape(3)
            hi = np.asarray(hi, dtype=float).reshape(3)
        except (TypeError, ValueError):
            raise ValueError(f"constraints['exclude'][{i}]: expected a box (min_xyz, max_xyz), "
                             f"got {box!r}") from None
        boxes.append((lo, hi))
    return boxes, None


def _samples(obj):
    samples = getattr(obj, "samples", None)
    if samples is None or not hasattr(samples, "points") or not hasattr(samples, "normals"):
        raise ValueError("obj: expected what load_object returns (with .samples.points and "
                         f".samples.normals), got {type(obj).__name__}")
    points = _points("obj.samples.points", samples.points)
    normals = _points("obj.samples.normals", samples.normals, n=points.shape[0])
    return points, normals


def _external(external_wrench, obj, center, rho, gravity):
    if external_wrench is None:
        return None
    if isinstance(external_wrench, str):
        if external_wrench != "gravity":
            raise ValueError(f"external_wrench: expected None, 'gravity' or 6 numbers, got {external_wrench!r}")
        mass = float(getattr(obj, "mass", float("nan")))
        if not (math.isfinite(mass) and mass >= 0):
            raise ValueError(f"external_wrench: 'gravity' needs obj.mass (kg), got {mass!r}")
        return load_wrench(mass=mass, torque_scale=rho, center=center, gravity=gravity)
    w = np.asarray(external_wrench, dtype=float).reshape(-1)
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise ValueError(f"external_wrench: expected 6 finite numbers [N; N m / torque_scale], got {external_wrench!r}")
    return w


def optimize(obj, *, contacts=3, mu=0.5, grasp="power", strategy="default", seed=0, budget=None,
             threads=None, constraints=None, gws="L1", progress: Optional[Callable] = None,
             f_max=DEFAULT_F_MAX, cone_edges=DEFAULT_CONE_EDGES, torque_scale=None, external_wrench=None,
             gravity=(0.0, 0.0, -9.81), ggl_size=None, neighbors=12, certify=False,
             certify_seconds=None, load_gws=None, precision_share=None, refine=None):
    """Search the optimal force-closure grasp of ``obj`` over its surface sample.

    Parameters
    ----------
    obj: what ``load_object`` returns (``.samples.points``/``.samples.normals`` (K, 3) in the
        object frame, ``.center_of_mass``, ``.radius``, ``.mass``).
    contacts: number of contacts n, 2..6 (two point contacts with friction are never force
        closure: their torques about the line through them vanish).
    mu: a friction coefficient or a list of them (each solved).
    grasp: "power" (maximise epsilon), "precision" (minimise the precision measure among
        force-closure grasps) or "both".
    strategy: "default" (parallel multi-start best-response search) or "paper" (the published
        genetic algorithm, sequential).
    seed: non-negative int; the same seed gives the same result for any thread count when the
        budget is in evaluations.
    budget: None (the strategy's default: paper runs its fixed schedule, default 16000
        evaluations for 3-contact power and precision and 4-contact power grasps under L1,
        4000 otherwise), an int
        (evaluations, deterministic), "2s" (seconds, not deterministic), or
        a dict ``{"evaluations": N, "seconds": S}`` (whichever ends first).
    threads: threads for the default strategy (None: all cores).
    constraints: None, a dict with keys ``max_aperture``, ``min_spacing``, ``exclude``, or a
        ``Constraints``.
    gws: "L1" (default: the sum of the normal forces is at most f_max) or "Linf" (each
        contact's normal force is between 0 and f_max; the Minkowski sum over contacts of
        conv({0} U cone edges)). Force closure is the same under both.
    progress: optional callback ``progress(done, total)`` called from the calling thread about
        every 50 ms and once at the end with ``done == total``; units are evaluations for the
        default strategy, generations for paper, milliseconds for a time budget alone. Return
        False to cancel (the best grasp found so far is returned, stats.cancelled is set); an
        exception raised in it (e.g. KeyboardInterrupt) cancels and propagates.
    f_max, cone_edges, torque_scale: wrench-space options (torque_scale defaults to obj.radius).
    external_wrench: None, 6 numbers (a load on the object), or "gravity" (obj.mass under
        ``gravity`` m/s^2 at the centre of mass): grasps must also resist it (condition 2).
    load_gws: the GWS condition 2 is judged on: None (the same as ``gws``), "L1" or "Linf"
        (each finger can push with f_max: the physical "can these fingers hold this load").
    ggl_size: rows of the returned GGL (None: paper's population, default 64).
    neighbors: k of the sample's kNN graph used by the default strategy's local moves.
    certify: after the search, prove the best grasp optimal over the sample (or improve it) by
        an exhaustive branch and bound (every sample as an anchor, pruning only by
        support-function bounds): ``result.certificate``. 3 contacts, power, L1 only.
    certify_seconds: None or a time limit (s) of the certificate; when reached it is
        incomplete and ``certificate.upper_bound`` is the bound reached so far.
    precision_share: precision grasps under L1, default strategy: share of the budget in [0, 1)
        for the seeding by power searches over the samples sorted by wrench norm (None: 0.6;
        0: off, the faster but weaker search before issue 17; docs/search.md).
    refine: True, False or None (the default: True for the default strategy, False for
        "paper" and with ``certify``). Refine the best grasps on the mesh after the search
        (docs/search.md, "Surface refinement"): the contacts of the GGL's best 4 rows move
        across the mesh's triangles (with its normals) while the quality improves, and the best
        refined grasp replaces ``best`` when it beats it (``best.refined``; ``best.indices`` are
        then the nearest samples; ``result.refinement`` records it with the unrefined grasp;
        ``ggl`` stays the sample's). Needs ``obj.vertices``/``obj.faces``; skipped (with the
        reason in ``result.refinement.skipped``) under a sample-mask constraint, which cannot be
        checked off the sample.

    Returns
    -------
    An OptimizeResult, or a list of them (mu outer, grasp type inner: power then precision)
    when ``mu`` is a list or ``grasp == "both"``.
    """
    points, normals = _samples(obj)
    k = points.shape[0]
    n = _int("contacts", contacts, 2, 6)
    mus = _mus(mu)
    if grasp not in GRASP_TYPES + ("both",):
        raise ValueError(f"grasp: expected 'power', 'precision' or 'both', got {grasp!r}")
    types = list(GRASP_TYPES) if grasp == "both" else [grasp]
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy: expected 'default' or 'paper', got {strategy!r}")
    seed = _int("seed", seed, 0, 2**64 - 1)
    max_evaluations, max_seconds = _budget(budget)
    nthreads = 0 if threads is None else _int("threads", threads, 1, MAX_THREADS)
    if progress is not None and not callable(progress):
        raise ValueError(f"progress: expected None or a callable progress(done, total), got {progress!r}")
    c = Constraints.from_value(constraints)
    max_aperture = math.inf if c.max_aperture is None else _real(c.max_aperture)
    if not (max_aperture > 0):
        raise ValueError(f"constraints['max_aperture']: expected a distance > 0 (m) or None, got {c.max_aperture!r}")
    min_spacing = 0.0 if c.min_spacing is None else _real(c.min_spacing)
    if not (math.isfinite(min_spacing) and min_spacing >= 0):
        raise ValueError(f"constraints['min_spacing']: expected a distance >= 0 (m), got {c.min_spacing!r}")
    boxes, allowed = _boxes_or_mask(c.exclude, k)
    ggl = 0 if ggl_size is None else _int("ggl_size", ggl_size, 1)
    neighbors = _int("neighbors", neighbors, 1)
    if not isinstance(certify, (bool, np.bool_)):
        raise ValueError(f"certify: expected True or False, got {certify!r}")
    if certify and (grasp != "power" or n != 3):
        raise ValueError("certify: the certificate covers 3-contact power grasps under the L1 GWS, "
                         f"got contacts={n}, grasp={grasp!r}")
    if refine is None:  # the default; an object without a mesh (arrays of samples only): off
        refine = default_refine(strategy, bool(certify)) and _has_mesh(obj)
    if not isinstance(refine, (bool, np.bool_)):
        raise ValueError(f"refine: expected None, True or False, got {refine!r}")
    index = _surface_index(obj) if refine else None
    cert_seconds = 0.0
    if certify_seconds is not None:
        cert_seconds = _real(certify_seconds)
        if not (math.isfinite(cert_seconds) and cert_seconds > 0):
            raise ValueError(f"certify_seconds: expected None or a positive number of seconds, "
                             f"got {certify_seconds!r}")

    center = np.asarray(getattr(obj, "center_of_mass", np.zeros(3)), dtype=float).reshape(3)
    rho = float(obj.radius) if torque_scale is None else torque_scale
    w_ext = None
    if external_wrench is not None:
        w_ext = _external(external_wrench, obj, center, float(rho), gravity)
    options = _options(cone_edges=cone_edges, f_max=f_max, torque_scale=rho, center=center, gws=gws,
                       external_wrench=w_ext, load_gws=load_gws)
    gws_label = "L1" if options.gws == _core.GwsType.L1 else "Linf"
    strat = _core.SearchStrategy.Paper if strategy == "paper" else _core.SearchStrategy.Default
    pts_c, nrm_c = np.ascontiguousarray(points.T), np.ascontiguousarray(normals.T)

    results = []
    for m in mus:
        problem = _core.GraspProblem(pts_c, nrm_c, m, options)
        for t in types:
            raw = _core.optimize_grasp(
                problem, n, _core.GraspType.Power if t == "power" else _core.GraspType.Precision,
                max_aperture, min_spacing, boxes, allowed, neighbors, strat, seed, max_evaluations,
                max_seconds, nthreads, ggl, certify=bool(certify), certify_seconds=cert_seconds,
                progress=progress,
                **({} if precision_share is None else {"precision_share": float(precision_share)}))
            results.append(_result(raw, points, normals, options.f_max, m, t, strategy, n, seed,
                                   gws_label, c))
            if refine:
                _refine(results[-1], index, problem, t, points, options.f_max, max_aperture, min_spacing, boxes,
                        allowed is not None, nthreads)
            results[-1].wrench_options = {"cone_edges": options.cone_edges, "f_max": options.f_max,
                                          "torque_scale": float(rho), "external_wrench": w_ext,
                                          "neighbors": neighbors}
    if len(results) == 1 and not isinstance(mu, (list, tuple, np.ndarray)) and grasp != "both":
        return results[0]
    return results


def _has_mesh(obj):
    return getattr(obj, "vertices", None) is not None and getattr(obj, "faces", None) is not None


def _surface_index(obj):
    v, f = getattr(obj, "vertices", None), getattr(obj, "faces", None)
    if v is None or f is None:
        raise ValueError("refine: needs the object's mesh (obj.vertices and obj.faces, what "
                         f"load_object returns), got {type(obj).__name__} without them")
    return _core.SurfaceIndex(np.ascontiguousarray(v, dtype=np.float64),
                              np.ascontiguousarray(f, dtype=np.int32))


def _refine(res, index, problem, grasp, points, f_max, max_aperture, min_spacing, boxes, masked, threads):
    """Refines res.best over the GGL's best rows on the mesh (in place: res.best, res.refinement)."""
    import time

    t0 = time.perf_counter()
    unrefined = res.best
    if unrefined is None:
        res.refinement = Refinement(refined=False, skipped="no grasp found", unrefined=None)
        return
    if masked:
        res.refinement = Refinement(refined=False, unrefined=unrefined,
                                    skipped="a sample-mask constraint (exclude as a mask) cannot be "
                                            "checked off the sample")
        return
    rows = np.nonzero(res.ggl.force_closure)[0][:REFINE_ROWS]
    if len(rows) == 0:
        p, q = unrefined.points[None], unrefined.normals[None]
    else:
        p, q = res.ggl.points[rows], res.ggl.normals[rows]
    size = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    out = _core.refine_grasps(index, problem,
                              _core.GraspType.Power if grasp == "power" else _core.GraspType.Precision,
                              np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(q, dtype=float),
                              max_aperture, min_spacing, boxes, size,
                              max_evaluations=REFINE_EVALUATIONS, restarts=REFINE_RESTARTS,
                              threads=threads)
    key = "epsilon" if grasp == "power" else "precision"
    best, best_row = unrefined.quality, None
    for r, g in enumerate(out):
        qd = g["quality"]
        if not (g["improved"] and qd["force_closure"] and qd["external_ok"]):
            continue
        v = float(qd[key])
        if (v > best * (1 + 1e-12)) if grasp == "power" else (v < best * (1 - 1e-12)):
            best, best_row = v, r
    res.refinement = Refinement(refined=best_row is not None, skipped=None, unrefined=unrefined,
                                grasps=len(out), row=None if best_row is None else (int(rows[best_row]) if len(rows) else 0),
                                moves=int(sum(g["moves"] for g in out)),
                                evaluations=int(sum(g["evaluations"] for g in out)))
    if best_row is not None:
        g = out[best_row]
        pts = np.asarray(g["points"], dtype=float)
        nrm = np.asarray(g["normals"], dtype=float)
        d2 = ((pts[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
        qd = g["quality"]
        res.best = Grasp(indices=np.argmin(d2, axis=1).astype(np.int64), points=pts, normals=nrm,
                         forces=f_max * nrm, quality=float(qd[key]), force_closure=bool(qd["force_closure"]),
                         epsilon=float(qd["epsilon"]), precision=float(qd["precision"]),
                         rank=int(qd["rank"]),
                         weakest_direction=np.asarray(qd["weakest_direction"], dtype=float),
                         refined=True)
    res.refinement.seconds = time.perf_counter() - t0


def _result(raw, points, normals, f_max, mu, grasp, strategy, n, seed, gws, constraints):
    quality_key = "epsilon" if grasp == "power" else "precision"
    best = None
    if raw["found"]:
        idx = np.asarray(raw["best_indices"], dtype=np.int64)
        q = raw["best_quality"]
        best = Grasp(indices=idx, points=points[idx].copy(), normals=normals[idx].copy(),
                     forces=f_max * normals[idx], quality=float(q[quality_key]),
                     force_closure=bool(q["force_closure"]), epsilon=float(q["epsilon"]),
                     precision=float(q["precision"]), rank=int(q["rank"]),
                     weakest_direction=np.asarray(q["weakest_direction"], dtype=float))
    gi = np.asarray(raw["ggl_indices"], dtype=np.int64).reshape(-1, n)
    ggl = GraspTable(indices=gi, points=points[gi], normals=normals[gi], forces=f_max * normals[gi],
                     quality=np.asarray(raw["ggl_" + quality_key], dtype=float),
                     epsilon=np.asarray(raw["ggl_epsilon"], dtype=float),
                     precision=np.asarray(raw["ggl_precision"], dtype=float),
                     force_closure=np.asarray(raw["ggl_force_closure"], dtype=bool))
    s = raw["stats"]
    stats = SearchStats(**{f: s[f] for f in SearchStats.__dataclass_fields__})
    cert = None
    if raw.get("certificate") is not None:
        cert = Certificate(**{f: raw["certificate"][f] for f in Certificate.__dataclass_fields__})
    return OptimizeResult(best=best, ggl=ggl, stats=stats, history=np.asarray(raw["history"], dtype=float),
                          mu=mu, grasp=grasp, strategy=strategy, contacts=n, seed=seed, gws=gws,
                          constraints=constraints, certificate=cert)
