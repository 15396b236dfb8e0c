"""Where a person grasps without help: the simulated operator's prior (docs/study.md, "The
no-help prior").

A person does not search for the optimum; they use a habitual grasp of the object's shape:

- the hand closes across the object's smallest dimension (Feix et al. 2014: subjects grasped
  the smallest dimension of the object in 94% of the grasps) on a part narrow enough for the
  hand (96% of grasp locations were 7 cm wide or less);
- **power** (a wrap, palm opposition): the hand wraps the handle, the longest part along the
  long principal axis whose cross-section fits the hand and is at least half as wide as most
  such parts are (the screwdriver's handle, not its shaft; the hammer's handle, not its
  head), centred on the handle; the thumb opposes the other fingers, which close from
  straight opposite and spread along the axis over `span` (with point contacts, fingers
  turned around the axis away from opposition, as in a wrap with the palm, lose force closure:
  turned by +-20 degrees no grasp holds at mu 0.3, by +-30 degrees none at mu 0.5, because the
  two fingers then make a couple about the thumb's direction that only friction opposes);
- **precision** (a pinch, pad opposition): the fingertips pinch across the smallest dimension
  with the grasp axis through the centre of mass (the torque rule of precision grips, Klein et
  al. 2020; Kleinholdermann et al. 2013), the fingers opposing the thumb `pinch` apart along
  the long axis;
- each finger touches where it lands while closing: the first hit on the mesh of a ray along
  its closing direction (a ray that passes through a gap, as between the tweezers' prongs, or
  lands on a side the finger does not face, is moved sideways until it hits a face turned
  towards the finger). The thumb closes towards the long axis; the other fingers squeeze
  against it along its contact normal, from the other side.

Placement noise moves the hand, not each fingertip across the closing direction: the hand is
rolled about the long axis by an arc of sigma on the surface and each finger slides along the
axis by sigma, and the fingers still close in opposition (a squeezing hand lets the object
settle between its fingers), which is why a habitual grasp stays force closure under noise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["Prior", "HandSite", "hand_site", "natural_grasp", "ray_hits"]


@dataclass(frozen=True)
class Prior:
    """The prior's parameters (m). `span` and `pinch` were tuned on the screwdriver only
    (docs/study.md); `max_width` is Feix et al.'s 7 cm.

    span: power: distance along the long axis between the outermost fingers opposing the thumb.
    pinch: precision: distance along the long axis between the outermost fingers opposing the thumb.
    max_width: widest cross-section a hand closes around (m).
    """

    span: float = 0.035
    pinch: float = 0.02
    max_width: float = 0.07

    def __post_init__(self):
        for name in ("span", "pinch", "max_width"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"prior {name}: expected a finite number >= 0 (m), got {v!r}")
        if self.max_width <= 0:
            raise ValueError(f"prior max_width: expected > 0 (m), got {self.max_width!r}")


@dataclass(frozen=True)
class HandSite:
    """Where the hand is centred, in the object frame (m).

    centre: (3,) point on the long axis the thumb closes towards.
    axis: (3,) unit long principal axis; thin: (3,) unit smallest principal axis (the thumb's
        closing side at roll 0); side: axis x thin.
    lo, hi: the grasped part's extent along the axis, relative to centre (fingers stay inside).
    half_width: half the grasped part's width (m): an arc of sigma on it is a roll of
        sigma / half_width radians.
    reach: a distance from the axis beyond the whole object (where the rays start).
    """

    centre: np.ndarray
    axis: np.ndarray
    thin: np.ndarray
    side: np.ndarray
    lo: float
    hi: float
    half_width: float
    reach: float


def _longest_run(mask: np.ndarray) -> tuple:
    """(first, last) index of the longest run of True in mask; None when there is none."""
    best, start = None, None
    for i, m in enumerate(list(mask) + [False]):
        if m and start is None:
            start = i
        elif not m and start is not None:
            if best is None or i - start > best[1] - best[0] + 1:
                best = (start, i - 1)
            start = None
    return best


def hand_site(obj, grasp: str, prior: Prior = Prior(), bin_width: float = 0.005) -> HandSite:
    """The power grasp's handle or the precision grasp's pinch site (see the module).

    The object is cut into slices `bin_width` long along its long principal axis (PCA of the
    surface samples); a slice's width is its larger extent across the axis.
    """
    if grasp not in ("power", "precision"):
        raise ValueError(f"grasp: expected 'power' or 'precision', got {grasp!r}")
    pts = np.asarray(obj.samples.points, float)
    mean = pts.mean(axis=0)
    _, _, vt = np.linalg.svd(pts - mean, full_matrices=False)
    axis, thin = vt[0], vt[2]
    side = np.cross(axis, thin)
    rel = pts - mean
    s, u, v = rel @ axis, rel @ side, rel @ thin
    nbins = max(1, int(math.ceil((s.max() - s.min()) / bin_width)))
    edges = np.linspace(s.min(), s.max(), nbins + 1)
    idx = np.clip(np.searchsorted(edges, s, side="right") - 1, 0, nbins - 1)
    width = np.zeros(nbins)
    for b in range(nbins):
        sel = idx == b
        if sel.any():
            width[b] = max(np.ptp(u[sel]), np.ptp(v[sel]))
    fits = (width > 0) & (width <= prior.max_width)
    if not fits.any():  # nothing fits a hand: take the whole object as the part
        fits = width > 0
    # Half the width most of the fitting length has (a quantile, not the maximum: the slice
    # where a handle joins a head is partly both and wider than either).
    handle = fits & (width >= 0.5 * np.quantile(width[fits], 0.9))
    first, last = _longest_run(handle)
    lo, hi = edges[first], edges[last + 1]
    if grasp == "power":
        at = 0.5 * (lo + hi)
    else:  # the pinch's axis through the centre of mass (the object frame's origin)
        at = float(np.clip((np.zeros(3) - mean) @ axis, s.min(), s.max()))
        lo, hi = s.min(), s.max()
    centre = mean + at * axis
    near = (edges[1:] >= at - prior.pinch) & (edges[:-1] <= at + prior.pinch) & (width > 0)
    near = near if near.any() else width > 0
    half = 0.5 * float(np.median(width[first:last + 1] if grasp == "power" else width[near]))
    reach = 2.0 * float(np.max(np.linalg.norm(rel - np.outer(s, axis), axis=1))) + 1e-3
    return HandSite(centre, axis, thin, side, float(lo - at), float(hi - at), max(half, 1e-4), reach)


def ray_hits(vertices: np.ndarray, faces: np.ndarray, origins: np.ndarray, direction: np.ndarray):
    """First triangle hit (Moller-Trumbore) by rays from each of `origins` (k, 3) along the
    unit `direction` (3,): (distance (k,), inf on a miss; face index (k,), -1 on a miss)."""
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    t0 = origins[:, None, :] - a[None, :, :]  # (k, faces, 3)
    bu = np.einsum("kij,ij->ki", t0, p) * inv
    q = np.cross(t0, e1[None, :, :])
    bv = (q @ direction) * inv
    t = np.einsum("ij,kij->ki", e2, q) * inv
    hit = ok & (bu >= 0) & (bv >= 0) & (bu + bv <= 1) & (t > 0)
    t = np.where(hit, t, np.inf)
    face = t.argmin(axis=1)
    dist = t[np.arange(len(origins)), face]
    return dist, np.where(np.isfinite(dist), face, -1)


def natural_grasp(obj, fingers: int, grasp: str = "power", prior: Prior = Prior(), roll: float = 0.0,
                  slide=None, site: HandSite = None) -> np.ndarray:
    """(fingers, 3) contact points (object frame, m) of the habitual grasp: finger 0 the thumb.

    roll: radians the whole hand is turned about the long axis; slide: (fingers,) m each
    finger is moved along the axis (the placement noise; default none). `site` (from
    :func:`hand_site`) can be passed to skip recomputing it.
    """
    if not (isinstance(fingers, int) and fingers >= 2):
        raise ValueError(f"fingers: expected an integer >= 2, got {fingers!r}")
    if grasp not in ("power", "precision"):
        raise ValueError(f"grasp: expected 'power' or 'precision', got {grasp!r}")
    site = site or hand_site(obj, grasp, prior)
    others = fingers - 1
    spread = (prior.span if grasp == "power" else prior.pinch) / 2.0
    frac = [0.0] if others == 1 else [2.0 * k / (others - 1) - 1.0 for k in range(others)]
    along = np.array([0.0] + [spread * f for f in frac])
    if slide is not None:
        along = along + np.asarray(slide, float)
    margin = min(0.005, 0.25 * (site.hi - site.lo))  # a fingertip's half width inside the part's ends
    along = np.clip(along, site.lo + margin, site.hi - margin)
    verts, faces = np.asarray(obj.vertices, float), np.asarray(obj.faces)
    outward = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-300)
    # The thumb closes towards the axis from the roll angle.
    d0 = math.cos(roll) * site.thin + math.sin(roll) * site.side
    p0, f0 = _land(obj, verts, faces, outward, site.centre + along[0] * site.axis + site.reach * d0, d0,
                   np.cross(site.axis, d0), 0)
    # The other fingers squeeze against it: along the thumb's contact normal (without its axial
    # part), from the other side. A squeezing hand turns the object until its faces lie against
    # the pads, so the opposition holds whatever the roll.
    e = outward[f0] - (outward[f0] @ site.axis) * site.axis
    e = e / np.linalg.norm(e) if np.linalg.norm(e) > 0.5 else d0
    out = [p0]
    for i in range(1, fingers):
        start = p0 + (along[i] - along[0]) * site.axis - 2.0 * site.reach * e
        out.append(_land(obj, verts, faces, outward, start, -e, np.cross(site.axis, e), i)[0])
    return np.array(out)


def _land(obj, verts, faces, outward, start, d, lateral, finger):
    """Where a finger at `start` closing along -d (unit) first touches: straight first, then
    sideways along `lateral` in 0.5 mm steps (+ before -), because a ray through a gap (between
    the tweezers' prongs) or onto a side the finger does not face (outward normal more than 45
    degrees from d) is not where a fingertip's pad lands. Returns (point (3,), face index)."""
    shifts = np.concatenate([[0.0], np.repeat(np.arange(1, 201) * 5e-4, 2) * np.tile([1.0, -1.0], 200)])
    first_touch = None
    for tried in np.split(shifts, [1] + list(range(17, len(shifts), 16))):  # 16 rays at a time: bounded memory
        origins = start + np.outer(tried, lateral)
        t, f = ray_hits(verts, faces, origins, -d)
        good = np.flatnonzero((f >= 0) & (outward[np.maximum(f, 0)] @ d > math.cos(math.radians(45))))
        if len(good):
            k = good[0]  # the smallest shift
            return origins[k] - t[k] * d, int(f[k])
        if first_touch is None and (f >= 0).any():
            k = int(np.flatnonzero(f >= 0)[0])
            first_touch = (origins[k] - t[k] * d, int(f[k]))
    if first_touch is None:
        raise ValueError(f"{getattr(obj, 'name', 'object')}: finger {finger} touches nothing within 10 cm "
                         "of the hand's axis")
    return first_touch  # nothing faces the finger here (an end cap's rim): where it first touches
