"""Live assistance: score an operator's grasp frame by frame against a target grasp.

``session = AssistSession(obj, target, grasp="power", mu=0.5)`` is built once (mesh index,
workspaces: milliseconds); ``frame = session.update(points, forces, pose=None, t=None)``
runs in C++ (``grasp_tool._core.AssistSession``, assist.hpp) and never raises: a bad frame
gives an :class:`AssistFrame` whose ``error`` names the problem. See docs/assist.md for the
fields, their units and frames.

Arrays are numpy: ``points`` (n, 3) fingertip positions (m), ``forces`` (n,) normal forces
from pressure sensors or (n, 3) force vectors (N, applied by the fingers on the object),
both in the object frame, or in the world frame when a pose of the mesh file's frame is
given (``[x, y, z, qx, qy, qz, qw]`` or ``{"position": [...], "quaternion": [...]}``).
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Optional

import numpy as np

from . import _core
from . import safe_json

__all__ = ["AssistSession", "AssistFrame", "Suggestion", "pose_vector"]

GRASP_TYPES = ("power", "precision")


@dataclass
class Suggestion:
    """Advice for one finger (object frame): ``target_index`` (-1: none), ``displacement``
    and ``surface_displacement`` (3,) m, ``direction`` (3,) unit tangent, ``step`` m,
    ``predicted_gain`` / ``checked_gain`` N, ``force_change`` / ``force_gain`` N."""

    target_index: int
    displacement: np.ndarray
    surface_displacement: np.ndarray
    direction: np.ndarray
    step: float
    predicted_gain: float
    checked_gain: float
    force_change: float
    force_gain: float
    #: With contact regions (``AssistSession(..., regions=)``): is the finger inside the region
    #: of its assigned target contact (issue 20)? None without regions or without a target.
    in_region: Optional[bool] = None


_SUGGESTION_FIELDS = tuple(f.name for f in fields(Suggestion))


@dataclass
class AssistFrame:
    """One frame's result; the fields of docs/assist.md (``error`` non-empty: rejected)."""

    error: str
    reason: str
    t: float
    fingers: int
    contacts: int
    force_closure: bool
    external_ok: bool
    epsilon: float
    precision: float
    quality: float
    value: float
    weakest_direction: np.ndarray
    placement_force_closure: bool
    placement_external_ok: bool
    placement_epsilon: float
    placement_precision: float
    placement_quality: float
    placement_value: float
    placement_weakest_direction: np.ndarray
    target_quality: float
    in_contact: np.ndarray
    slipping: np.ndarray
    distance: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    normal_forces: np.ndarray
    suggestions: list

    @classmethod
    def _from_raw(cls, raw: dict) -> "AssistFrame":
        n = len(raw["target_index"])
        suggestions = [Suggestion(int(raw["target_index"][i]), raw["displacement"][i],
                                  raw["surface_displacement"][i], raw["direction"][i],
                                  float(raw["step"][i]), float(raw["predicted_gain"][i]),
                                  float(raw["checked_gain"][i]), float(raw["force_change"][i]),
                                  float(raw["force_gain"][i])) for i in range(n)]
        kw = {f.name: raw[f.name] for f in fields(cls) if f.name != "suggestions"}
        return cls(**kw, suggestions=suggestions)

    def to_dict(self) -> dict:
        """JSON-ready: arrays as lists, NaN and infinities as None, suggestions as dicts."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            out[f.name] = [{k: _json(getattr(s, k)) for k in _SUGGESTION_FIELDS} for s in v] \
                if f.name == "suggestions" else _json(v)
        return out


def _json(v):
    if isinstance(v, np.ndarray):
        return [_json(x) for x in v.tolist()]
    if isinstance(v, list):
        return [_json(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def pose_vector(pose) -> Optional[np.ndarray]:
    """None, 7 numbers ``[x, y, z, qx, qy, qz, qw]`` or a dict with ``position`` (3) and
    ``quaternion`` (4, scalar last) as a (7,) array; anything else gives an empty array
    (which the session rejects with an error naming the pose)."""
    if pose is None:
        return None
    try:
        if isinstance(pose, dict):
            if set(pose) != {"position", "quaternion"}:
                return np.zeros(0)
            return np.concatenate([np.asarray(pose["position"], float).reshape(3),
                                   np.asarray(pose["quaternion"], float).reshape(4)])
        return np.asarray(pose, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return np.zeros(0)


def _read_result_json(path) -> dict:
    """The parsed result.json of ``optimize`` (its rows are checked by _target; a file already
    read with grasp_tool.read_grasps can be passed as its GraspSpec instead)."""
    try:
        data = safe_json.loads(Path(path).read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"target {path}: not valid JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise ValueError(f"target {path}: expected a result.json object, got {type(data).__name__}")
    return data


def _pick(rows, grasp, mu, what):
    """The one row matching grasp and mu (each None: any, if that leaves one)."""
    match = [r for r in rows if (grasp is None or r["grasp"] == grasp)
             and (mu is None or abs(r["mu"] - mu) <= 1e-12 * max(1.0, abs(mu)))]
    have = ", ".join(f"{r['grasp']} at mu {r['mu']:g}" for r in rows) or "none"
    if not match:
        raise ValueError(f"target: {what} has no force-closure result"
                         + (f" for grasp {grasp!r}" if grasp else "")
                         + (f" at mu {mu:g}" if mu is not None else "") + f" (it has: {have})")
    if len(match) > 1:
        raise ValueError(f"target: {what} has several results ({have}): choose with grasp= and mu=")
    return match[0]


def _target(target, obj, grasp, mu) -> dict:
    """Target contacts (n, 3) and the parameters the target carries (None when it does not)."""
    out = {"points": None, "grasp": None, "mu": None, "f_max": None, "torque_scale": None,
           "cone_edges": None, "source": "contacts"}
    if isinstance(target, (str, Path)):
        data = _read_result_json(target)
        out["source"] = str(target)
        target = data
    if isinstance(target, dict):
        if "results" not in target:
            raise ValueError("target: expected a result.json document (with 'results'), "
                             f"got a dict with keys {sorted(target)[:8]}")
        sha = (target.get("object") or {}).get("sha256")
        if sha and getattr(obj, "sha256", None) and sha != obj.sha256:
            raise ValueError(f"target: the result is for object {target['object'].get('name')!r} "
                             f"(sha256 {sha[:12]}...), not this one ({obj.sha256[:12]}...)")
        rows = [r for r in target["results"] if r.get("found")]
        row = _pick(rows, grasp, mu, "the result.json")
        params = target.get("parameters", {})
        out.update(points=np.array([c["position"] for c in row["contacts"]], dtype=float),
                   grasp=row["grasp"], mu=float(row["mu"]), f_max=params.get("f_max"),
                   torque_scale=params.get("torque_scale") or (target.get("object") or {}).get("torque_scale"),
                   cone_edges=params.get("cone_edges"))
        return out
    if isinstance(target, (list, tuple)) and target and hasattr(target[0], "best"):
        rows = [{"grasp": r.grasp, "mu": r.mu, "r": r} for r in target if r.found]
        target = _pick(rows, grasp, mu, "the optimize results")["r"]
    if hasattr(target, "best") and hasattr(target, "grasp"):  # an OptimizeResult
        if target.best is None:
            raise ValueError("target: the optimize result found no force-closure grasp")
        best = target.best
        out.update(points=np.asarray(best.points, float), grasp=target.grasp, mu=float(target.mu),
                   f_max=float(np.linalg.norm(np.asarray(best.forces, float)[0])))
        return out
    from .results import GraspSpec

    if isinstance(target, GraspSpec):  # what grasp_tool.read_grasps returns
        out.update(points=np.asarray(target.points, float), grasp=target.grasp, mu=target.mu,
                   source=target.source)
        return out
    if hasattr(target, "points") and hasattr(target, "indices"):  # a Grasp
        target = target.points
    try:
        points = np.asarray(target, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError("target: expected an optimize result, a result.json (path or parsed) or "
                         f"(n, 3) contact positions, got {type(target).__name__}") from exc
    if points.ndim != 2 or points.shape[1] != 3:
        raise ValueError(f"target: expected (n, 3) contact positions (m), got shape {points.shape}")
    out["points"] = points
    return out


class AssistSession:
    """A live-assistance session for one object and one target grasp.

    Parameters
    ----------
    obj: what ``load_object`` returns (mesh, radius, frame_origin in the object frame).
    target: an ``optimize`` result (or a list of them), a result.json (path or parsed dict), a
        ``GraspSpec`` of ``read_grasps``,
        or explicit target contact positions (n, 3) in the object frame (m).
    grasp: "power" or "precision" (default: the target's, else "power"); with several
        results in the target, which one to take.
    mu: friction coefficient (default: the target's, else 0.5); selects the result too.
    f_max, torque_scale, cone_edges: the wrench space of the target (default: the target's,
        else 1 N, obj.radius, 8).
    external_wrench: None or 6 numbers [N; N m / torque_scale], the load of condition 2.
    contact_tolerance: a fingertip farther than this from the mesh is not in contact (m).
    step: length of the checked step along the improvement direction (m).
    fingers: fingers per frame (default: the target's contact count).
    pose: the pose of the mesh file's frame in the world, set once (see :meth:`set_pose`).
    regions: the target's contact regions (``grasp_tool.contact_regions`` of the same grasp): each
        suggestion then says whether its finger is inside the region of its assigned target
        contact (``in_region``), and the live view draws the regions.
    """

    def __init__(self, obj, target, grasp=None, mu=None, *, f_max=None, torque_scale=None,
                 cone_edges=None, external_wrench=None, contact_tolerance=0.003, step=0.002,
                 fingers=None, pose=None, regions=None):
        if grasp is not None and grasp not in GRASP_TYPES:
            raise ValueError(f"grasp: expected 'power' or 'precision', got {grasp!r}")
        if not hasattr(obj, "vertices") or not hasattr(obj, "faces"):
            raise ValueError(f"obj: expected what load_object returns, got {type(obj).__name__}")
        t = _target(target, obj, grasp, mu)
        self.grasp = grasp or t["grasp"] or "power"
        self.mu = float(mu if mu is not None else t["mu"] if t["mu"] is not None else 0.5)
        self.f_max = float(f_max if f_max is not None else t["f_max"] or 1.0)
        self.torque_scale = float(torque_scale if torque_scale is not None else t["torque_scale"] or obj.radius)
        self.cone_edges = int(cone_edges if cone_edges is not None else t["cone_edges"] or 8)
        self.external_wrench = None if external_wrench is None else np.asarray(external_wrench, float).reshape(-1)
        self.contact_tolerance = float(contact_tolerance)
        self.step = float(step)
        self.target_source = t["source"]
        self.target_contacts = np.array(t["points"], dtype=float)  # as given, before projection
        self.object_name = getattr(obj, "name", None)
        self.object = obj  # drawn by the live view
        self._views = []
        self._core = _core.AssistSession(
            np.asarray(obj.vertices, float), np.asarray(obj.faces, np.int32), t["points"],
            self.grasp, self.mu, self.cone_edges, self.f_max, self.torque_scale,
            self.external_wrench, self.contact_tolerance, self.step, int(fingers or 0),
            np.asarray(getattr(obj, "frame_origin", np.zeros(3)), float))
        if pose is not None:
            self.set_pose(pose)
        self.regions, self._region_of_target = None, None
        if regions is not None:
            self._set_regions(regions)

    def _set_regions(self, regions) -> None:
        """Contact regions of this target (what grasp_tool.contact_regions returns for it):
        region k belongs to the target contact nearest its contact sample."""
        from .regions import ContactRegions

        if not isinstance(regions, ContactRegions):
            raise ValueError(f"regions: expected what grasp_tool.contact_regions returns, got "
                             f"{type(regions).__name__}")
        contacts = np.array([r.points[0] for r in regions.regions], dtype=float)
        targets = np.asarray(self.target_points, float)
        if len(contacts) != len(targets):
            raise ValueError(f"regions: {len(contacts)} regions for a target of {len(targets)} contacts")
        d = np.linalg.norm(targets[:, None, :] - contacts[None, :, :], axis=2)
        of_target = d.argmin(axis=1)
        if len(set(of_target.tolist())) != len(targets) or d.min(axis=1).max() > self.contact_tolerance:
            raise ValueError("regions: their contacts are not this session's target contacts "
                             f"(largest distance {d.min(axis=1).max():.4g} m)")
        self.regions, self._region_of_target = regions, of_target

    @property
    def fingers(self) -> int:
        return self._core.fingers

    @property
    def target_points(self) -> np.ndarray:
        """(n, 3) target contacts on the mesh (object frame, m)."""
        return self._core.target_points

    @property
    def target_normals(self) -> np.ndarray:
        return self._core.target_normals

    @property
    def target_quality(self) -> float:
        """The target's quality at f_max (epsilon or precision, N): the value's reference."""
        return self._core.target_quality

    def set_pose(self, pose) -> None:
        """Set (or clear with None) the pose used by frames without their own; raises
        ValueError for a pose that is not 7 finite numbers with a non-zero quaternion."""
        v = pose_vector(pose)
        if v is not None and v.shape != (7,):
            raise ValueError(f"pose: expected [x, y, z, qx, qy, qz, qw] or {{'position', 'quaternion'}}, got {pose!r}")
        self._core.set_pose(v)

    def update(self, points, forces, pose=None, t=None) -> AssistFrame:
        """Score one frame (see the class and docs/assist.md); never raises."""
        frame = AssistFrame._from_raw(self.update_raw(points, forces, pose, t))
        if self.regions is not None and not frame.error:
            for i, s in enumerate(frame.suggestions):
                if s.target_index >= 0:
                    region = int(self._region_of_target[s.target_index])
                    s.in_region = bool(frame.in_contact[i]) and self.regions.locate(region, frame.points[i]).inside
        for view in self._views:
            view.publish(frame)  # hands a reference over; never waits for a page
        return frame

    def serve_view(self, *, host="127.0.0.1", port=0, rate=None, title=None):
        """Serve a live view of this session in the browser (see :mod:`grasp_tool.live_view`):
        every later :meth:`update` is shown there. Returns the :class:`LiveView` (its ``url``,
        ``close()``). Binds 127.0.0.1 unless `host` is given (another host warns)."""
        from .live_view import DEFAULT_RATE, LiveView

        view = LiveView(self, host=host, port=port, rate=DEFAULT_RATE if rate is None else rate,
                        title=title or f"grasp-tool live view: {self.object_name or 'object'}")
        self._views.append(view)
        return view

    def update_raw(self, points, forces, pose=None, t=None) -> dict:
        """Same as update(), as the dict of numpy arrays the C++ session returns."""
        return self._core.update(points, forces, pose_vector(pose), t)

    def parameters(self) -> dict:
        """The session's parameters (the log header's)."""
        return {"grasp": self.grasp, "mu": self.mu, "f_max": self.f_max, "torque_scale": self.torque_scale,
                "cone_edges": self.cone_edges, "fingers": self.fingers,
                "contact_tolerance": self.contact_tolerance, "step": self.step,
                "external_wrench": None if self.external_wrench is None else self.external_wrench.tolist()}
