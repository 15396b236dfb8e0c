"""Checks the command line makes on its input and output beyond the library's own: a grasp file
against the mesh it is evaluated on, whether a spacing constraint can be met at all, contacts
closer than a finger, and why a load is not held. Each returns a message or raises ValueError
with one that names the option to change; cli.py turns them into exit codes."""
from __future__ import annotations

import math

import numpy as np

#: The command line's default smallest contact distance of precision grasps, m: a finger's
#: width. The library's default stays 0 (the paper's unconstrained measure).
FINGER_WIDTH = 0.01
#: Default largest distance of a given contact from the mesh surface, m (`evaluate`).
SURFACE_TOLERANCE = 0.003


def _describe(sha, scale, units) -> str:
    parts = []
    if sha:
        parts.append(f"sha256 {str(sha)[:12]}")
    if scale is not None:
        parts.append(f"scale {float(scale):g}" + (f" ({units})" if units else ""))
    return ", ".join(parts) or "nothing recorded"


def mesh_mismatch(recorded: dict | None, obj, given: str) -> str | None:
    """A message when the grasp file's `object` section (sha256, scale) does not describe the
    loaded object `obj` (given as `given`, e.g. "--mesh x.stl"), else None. Only the fields the
    file records are compared."""
    if not isinstance(recorded, dict):
        return None
    sha, scale = recorded.get("sha256"), recorded.get("scale")
    wrong_sha = bool(sha) and sha != obj.sha256
    wrong_scale = (scale is not None and not wrong_sha
                   and not math.isclose(float(scale), float(obj.scale), rel_tol=1e-9))
    if not (wrong_sha or wrong_scale):
        return None
    name = recorded.get("name") or "?"
    return (f"the grasps were made on object {name!r} ({_describe(sha, scale, recorded.get('units'))}) "
            f"but {given} is {_describe(obj.sha256, obj.scale, obj.units or None)}; give that mesh"
            + (" with its --units/--scale" if wrong_scale else "")
            + ", or --allow-mesh-mismatch to evaluate anyway")


def far_contacts(distances, tolerance: float) -> str | None:
    """A message naming the first contact (1-based) farther than `tolerance` (m) from the
    surface, else None."""
    d = np.asarray(distances, dtype=float)
    bad = np.nonzero(d > tolerance)[0]
    if len(bad) == 0:
        return None
    k = int(bad[0])
    more = f" (and {len(bad) - 1} more)" if len(bad) > 1 else ""
    return (f"contact {k + 1} is {d[k] * 1000:.3g} mm from the mesh surface{more}, more than the "
            f"tolerance {tolerance * 1000:g} mm (--surface-tolerance)")


def spacing_bound(points, n: int) -> float:
    """An upper bound (m) on the smallest pairwise distance any n of `points` (K, 3) can have:
    twice the spacing of a farthest-point selection (every point lies within that spacing of its
    first n - 1 points, so two of any n points share one of those balls)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) < n:
        return 0.0
    chosen = [0]
    d = np.linalg.norm(p - p[0], axis=1)
    for _ in range(n - 1):
        k = int(np.argmax(d))
        chosen.append(k)
        d = np.minimum(d, np.linalg.norm(p - p[k], axis=1))
    spacing = min(float(np.linalg.norm(p[i] - p[j])) for i in chosen for j in chosen if i < j)
    return 2.0 * spacing


def check_spacing(points, n: int, min_spacing: float | None, max_aperture: float | None) -> None:
    """Raise ValueError when no n contacts among `points` can satisfy the constraints."""
    if max_aperture is not None and min_spacing and min_spacing > max_aperture:
        raise ValueError(f"--min-spacing {min_spacing:g} m is larger than --max-aperture {max_aperture:g} m: "
                         "no grasp can satisfy both")
    if not min_spacing:
        return
    bound = spacing_bound(points, n)
    if min_spacing > bound:
        raise ValueError(f"--min-spacing {min_spacing:g} m: no {n} contacts on this object can be that far "
                         f"apart (at most about {bound:.3g} m); give a smaller --min-spacing")


def close_contacts(points, width: float = FINGER_WIDTH) -> str | None:
    """A warning when two contacts are closer than `width` (m), naming them (1-based)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    pairs = [(float(np.linalg.norm(p[i] - p[j])), i, j) for i in range(len(p)) for j in range(i + 1, len(p))]
    if not pairs:
        return None
    d, i, j = min(pairs)
    if d >= width:
        return None
    return (f"contacts {i + 1} and {j + 1} are {d * 1000:.3g} mm apart, closer than a finger's width "
            f"({width * 1000:g} mm): a real gripper may not execute this grasp (see --min-spacing)")


def required_f_max(holds, f_max: float, limit: float = 1e6) -> float | None:
    """The smallest f_max (within 0.1%) for which `holds(f_max)` is true, given that it is false
    at `f_max` and monotone (the wrench space scales with f_max); None above `limit`."""
    lo, hi = f_max, 2.0 * f_max
    while not holds(hi):
        lo, hi = hi, 2.0 * hi
        if hi > limit:
            return None
    while hi - lo > 1e-3 * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if holds(mid) else (mid, hi)
    return hi


def load_explanation(force, f_max: float, n: int, mu: float, gws: str, needed: float | None,
                     measured: bool) -> str:
    """Why a force-closure grasp does not hold a load (condition 2): its force against the most
    the fingers can push, and the f_max that would hold it."""
    magnitude = float(np.linalg.norm(force))
    if measured:
        return (f"the grasp cannot resist the external load (condition 2): {magnitude:.3g} N with "
                "the measured contact forces of the grasp file")
    reach = f_max * math.sqrt(1.0 + mu * mu) * (n if gws == "Linf" else 1)
    how = ("each finger pushing at most --f-max" if gws == "Linf"
           else "the finger forces summing to at most --f-max")
    text = (f"the grasp cannot resist the external load (condition 2): its force is {magnitude:.3g} N, "
            f"the fingers can apply at most {reach:.3g} N ({how} {f_max:g} N, mu {mu:g})")
    if needed is not None:
        text += f"; --f-max {math.ceil(needed * 100) / 100:g} would hold it"
    return text


def mu_labels(mus) -> dict:
    """File-name labels of friction coefficients: `%g`, or the exact repr where two would print
    the same (0.3 and 0.30000000001)."""
    short = {m: f"{m:g}" for m in mus}
    counts = {}
    for label in short.values():
        counts[label] = counts.get(label, 0) + 1
    return {m: (label if counts[label] == 1 else repr(float(m))) for m, label in short.items()}
