"""Independent contact regions around a grasp (docs/regions.md).

``contact_regions(obj, grasp, fraction=0.5)`` returns, per finger, a connected set of surface
samples around its contact such that every choice of one sample per region is force closure
(and resists the external wrench, when one is set) with epsilon >= fraction x the grasp's
epsilon (power) or precision measure <= the grasp's measure / fraction (precision). The
guarantee is proved from the grasp's wrench-space hull (C++ ``contact_regions.hpp``), not
sampled. ``ContactRegions.locate(finger, point)`` says whether a fingertip is inside its region.
"""
from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass
from typing import List, Optional

import numpy as np

from . import _core
from .quality import _options
from .search import GRASP_TYPES, Constraints, Grasp, OptimizeResult, _boxes_or_mask, _external, _int, _samples

__all__ = ["contact_regions", "ContactRegions", "Region", "RegionLocation"]

METHODS = {"zones": _core.RegionMethod.Zones, "hausdorff": _core.RegionMethod.Hausdorff}


@dataclass
class Region:
    """One finger's region: ``samples`` (k,) sample indices (``samples[0]`` is the contact),
    ``parents`` (k,) the entry each was reached from over the kNN graph (-1 for the contact),
    ``points``/``normals`` (k, 3), ``area`` (m^2: k x the object's area per sample)."""

    finger: int
    contact: int
    samples: np.ndarray
    parents: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    area: float

    def __len__(self) -> int:
        return int(self.samples.shape[0])


@dataclass
class RegionLocation:
    """Where a point is relative to a region: ``inside`` (its nearest sample of the whole
    object is in the region, within ``max_distance``), ``nearest`` (the nearest region sample's index), ``distance``
    (m, to that sample)."""

    inside: bool
    nearest: int
    distance: float


@dataclass
class ContactRegions:
    """Result of :func:`contact_regions`.

    Every choice of one sample per region qualifies (force closure, condition 2 when
    ``external_wrench`` is set) with ``epsilon >= epsilon_floor``, ``precision <=
    precision_ceiling`` (inf for power) and, with a load, external margin >= ``external_floor``
    (all in N). ``epsilon``/``precision`` are the grasp's own (full hull)."""

    grasp: str
    mu: float
    fraction: float
    method: str
    indices: np.ndarray
    regions: List[Region]
    epsilon: float
    precision: float
    epsilon_floor: float
    precision_ceiling: float
    external_floor: float
    hull_vertices: int
    hull_facets: int
    seconds: float
    #: sqrt(area / K): the typical distance between neighbouring samples (m).
    spacing: float = 0.0
    _points: np.ndarray = None

    @property
    def areas(self) -> np.ndarray:
        """(n,) region areas, m^2."""
        return np.array([r.area for r in self.regions])

    def locate(self, finger: int, point, max_distance=None) -> RegionLocation:
        """Is ``point`` ((3,), object frame, m) inside finger ``finger``'s region? O(K).
        A point farther than ``max_distance`` (m; default twice ``spacing``) from every sample
        is off the surface, never inside."""
        finger = _int("finger", finger, 0, len(self.regions) - 1)
        limit = 2 * self.spacing if max_distance is None else max_distance
        if isinstance(limit, bool) or not isinstance(limit, numbers.Real) or not limit >= 0:
            raise ValueError(f"max_distance: expected a distance >= 0 (m) or None, got {max_distance!r}")
        p = np.asarray(point, dtype=float).reshape(-1)
        if p.shape != (3,):
            raise ValueError(f"point: expected 3 coordinates (m), got shape {np.shape(point)}")
        inside, nearest, distance = _core.locate_in_region(
            self._points.T, self.regions[finger].samples.tolist(), p, float(limit))
        return RegionLocation(bool(inside), int(nearest), float(distance))

    def inside(self, points, max_distance=None) -> np.ndarray:
        """(n,) bool: is fingertip i ((n, 3) ``points``, one per finger) inside region i?"""
        p = np.asarray(points, dtype=float)
        if p.shape != (len(self.regions), 3):
            raise ValueError(f"points: expected shape ({len(self.regions)}, 3), got {p.shape}")
        return np.array([self.locate(i, p[i], max_distance).inside for i in range(len(self.regions))])


def _fraction(value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (
            math.isfinite(value) and 0 < value <= 1):
        raise ValueError(f"fraction: expected a number in (0, 1], got {value!r}")
    return float(value)


def _grasp_spec(grasp, k):
    """(indices, mu, grasp type, gws, constraints, options dict) from the accepted forms."""
    if isinstance(grasp, OptimizeResult):
        if grasp.best is None:
            raise ValueError("grasp: the OptimizeResult found no force-closure grasp")
        if getattr(grasp.best, "refined", False):
            # Regions are sets of samples around sample contacts; a refined grasp's contacts
            # are points of the mesh (docs/search.md, "Surface refinement").
            raise ValueError("grasp: the result's grasp was refined on the mesh (its contacts are "
                             "not samples); contact regions need optimize(..., refine=False)")
        return (np.asarray(grasp.best.indices), grasp.mu, grasp.grasp, grasp.gws, grasp.constraints,
                grasp.wrench_options or {})
    if isinstance(grasp, Grasp):
        return np.asarray(grasp.indices), None, None, None, None, {}
    if isinstance(grasp, dict):  # a result.json entry
        rows = grasp.get("contacts")
        if not rows or not all(isinstance(r, dict) and "index" in r for r in rows):
            raise ValueError("grasp: expected a result.json entry with contacts holding 'index', got "
                             f"keys {sorted(grasp)}")
        if grasp.get("found") is False:
            raise ValueError("grasp: the result.json entry found no grasp")
        return np.asarray([r["index"] for r in rows]), grasp.get("mu"), grasp.get("grasp"), None, None, {}
    try:
        idx = np.asarray(grasp)
    except (TypeError, ValueError):
        idx = None
    if idx is None or idx.ndim != 1 or idx.size == 0 or not np.issubdtype(idx.dtype, np.integer):
        raise ValueError("grasp: expected an OptimizeResult, a Grasp, a result.json entry or "
                         f"a 1-D sequence of sample indices, got {grasp!r}")
    return idx, None, None, None, None, {}


def contact_regions(obj, grasp, *, fraction=0.5, mu=None, gws=None, grasp_type=None, method="zones",
                    cone_edges=None, f_max=None, torque_scale=None, external_wrench=None,
                    gravity=(0.0, 0.0, -9.81), neighbors=None, constraints=None,
                    relative_margin=1e-6) -> ContactRegions:
    """Independent contact regions of a grasp of ``obj`` (what ``load_object`` returns).

    grasp: what ``optimize`` returns (an OptimizeResult: its mu, type, GWS, options and
        constraints are used), its ``.best`` (a Grasp), a result.json ``results`` entry, or
        explicit sample indices (n,) into ``obj.samples``. For an entry or indices, ``obj``
        must hold the run's sample (the same ``samples`` and ``seed`` of ``load_object``).
    fraction: required share of the grasp's quality, in (0, 1].
    mu, gws, grasp_type ("power"/"precision"): override (or, for indices and a Grasp, give)
        what the grasp says; defaults mu 0.5, "L1", "power". Only the L1 GWS is supported
        (the proof is for it); "Linf" raises ValueError.
    method: "zones" (the hull's search zones, default) or "hausdorff" (the smaller baseline).
    cone_edges, f_max, torque_scale, external_wrench, gravity, neighbors: as for ``optimize``
        (an OptimizeResult supplies its own).
    constraints: excluded samples (``exclude`` of ``optimize``'s constraints) are never in a
        region; aperture and spacing limits are not applied to regions.
    Returns a :class:`ContactRegions`; raises ValueError for bad input or a grasp that does not
    qualify.
    """
    points, normals = _samples(obj)
    k = points.shape[0]
    idx, g_mu, g_type, g_gws, g_constraints, g_options = _grasp_spec(grasp, k)
    if idx.size < 2 or idx.size > 6:
        raise ValueError(f"grasp: expected 2..6 contacts, got {idx.size}")
    if np.any(idx < 0) or np.any(idx >= k):
        raise ValueError(f"grasp: expected sample indices in [0, {k}), got {idx.tolist()}")
    f = _fraction(fraction)
    mu = g_mu if mu is None else mu
    mu = 0.5 if mu is None else mu
    if isinstance(mu, bool) or not isinstance(mu, numbers.Real) or not (math.isfinite(mu) and mu >= 0):
        raise ValueError(f"mu: expected a friction coefficient >= 0, got {mu!r}")
    grasp_type = grasp_type or g_type or "power"
    if grasp_type not in GRASP_TYPES:
        raise ValueError(f"grasp_type: expected 'power' or 'precision', got {grasp_type!r}")
    gws = gws or g_gws or "L1"
    if gws != "L1":
        raise ValueError(f"gws: expected 'L1' (contact regions are proved for the L1 grasp wrench "
                         f"space only), got {gws!r}")
    if method not in METHODS:
        raise ValueError(f"method: expected 'zones' or 'hausdorff', got {method!r}")

    def pick(name, given, default):
        return given if given is not None else g_options.get(name, default)

    center = np.asarray(getattr(obj, "center_of_mass", np.zeros(3)), dtype=float).reshape(3)
    rho = pick("torque_scale", torque_scale, float(obj.radius))
    w_ext = pick("external_wrench", None if external_wrench is None else
                 _external(external_wrench, obj, center, float(rho), gravity), None)
    options = _options(cone_edges=pick("cone_edges", cone_edges, 8), f_max=pick("f_max", f_max, 1.0),
                       torque_scale=rho, center=center, gws="L1", external_wrench=w_ext)
    nb = _int("neighbors", pick("neighbors", neighbors, 12), 1)
    c = Constraints.from_value(constraints if constraints is not None else g_constraints)
    boxes, allowed = _boxes_or_mask(c.exclude, k)

    start = time.perf_counter()
    problem = _core.GraspProblem(np.ascontiguousarray(points.T), np.ascontiguousarray(normals.T),
                                 float(mu), options)
    raw = _core.contact_regions(
        problem, [int(i) for i in idx], _core.GraspType.Power if grasp_type == "power" else _core.GraspType.Precision,
        boxes, allowed, nb, f, METHODS[method], float(relative_margin))
    seconds = time.perf_counter() - start
    per_sample = float(obj.area) / k
    regions = []
    for i, (s, p) in enumerate(zip(raw["samples"], raw["parents"])):
        s = np.asarray(s, dtype=np.int64)
        regions.append(Region(finger=i, contact=int(idx[i]), samples=s, parents=np.asarray(p, dtype=np.int64),
                              points=points[s].copy(), normals=normals[s].copy(), area=per_sample * len(s)))
    return ContactRegions(grasp=grasp_type, mu=float(mu), fraction=f, method=method, indices=idx.astype(np.int64),
                          regions=regions, epsilon=raw["epsilon"], precision=raw["precision"],
                          epsilon_floor=raw["epsilon_floor"], precision_ceiling=raw["precision_ceiling"],
                          external_floor=raw["external_floor"], hull_vertices=raw["hull_vertices"],
                          hull_facets=raw["hull_facets"], seconds=seconds,
                          spacing=float(np.sqrt(obj.area / k)), _points=points)


def result_entry(cr: ContactRegions) -> dict:
    """The ``regions`` member of a result.json ``results`` entry (schema result-2.json)."""
    ceiling = cr.precision_ceiling
    return {
        "fraction": cr.fraction, "method": cr.method, "epsilon_floor": float(cr.epsilon_floor),
        "precision_ceiling": float(ceiling) if math.isfinite(ceiling) else None,
        "seconds": float(cr.seconds),
        "fingers": [{"contact": int(r.contact), "samples": [int(k) for k in r.samples], "area": float(r.area)}
                    for r in cr.regions],
    }
