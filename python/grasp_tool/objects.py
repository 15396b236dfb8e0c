"""Objects: meshes loaded through assimp, mass properties, surface samples, built-ins.

Frames (docs/conventions.md). Every array of a :class:`GraspObject` is in the *object frame*:
origin at the centre of mass of the solid (the area centroid of the surface when the mesh is
not closed), axes as in the file, metres. So ``center_of_mass`` is ``[0, 0, 0]``, the torque
arm of a contact at ``samples.points[k]`` is ``samples.points[k] - center_of_mass``, and
``frame_origin`` is where that origin lies in the file's own coordinates (after scaling to
metres): ``file_point = object_point + frame_origin``.
"""
from __future__ import annotations

import hashlib
import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Tuple, Union

import numpy as np

from . import _core
from .quality import MAX_THREADS

#: Most surface samples load_object draws (kMaxSamples of sampling.hpp).
MAX_SAMPLES = 10_000_000

#: Raised when a mesh cannot be loaded; a ValueError whose message names the file.
MeshError = _core.MeshError
MeshError.__doc__ = (
    "A mesh could not be loaded or is unusable; the message names the file and the problem. "
    "A subclass of ValueError."
)
MeshError.__module__ = "grasp_tool"

_log = logging.getLogger("grasp_tool.objects")

__all__ = ["MeshError", "GraspObject", "SurfaceSamples", "load_object", "builtin_objects",
           "surface_normals"]


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)  # arrays: compare fields explicitly
class SurfaceSamples:
    """Points on the surface with inward unit normals, in the object frame.

    Attributes:
        points: (K, 3) float64, metres.
        normals: (K, 3) float64 inward unit normals (pointing into the object).
        faces: (K,) int32 index of the face each point lies on.
    """

    points: np.ndarray
    normals: np.ndarray
    faces: np.ndarray

    def __len__(self) -> int:
        return len(self.points)


@dataclass(frozen=True, eq=False)
class GraspObject:
    """A loaded object, everything in the object frame (origin at the centre of mass).

    Attributes:
        name: file stem, built-in name, or ``"<arrays>"``.
        source: the file it came from (``None`` for built-ins and arrays).
        vertices: (nv, 3) float64, metres, object frame (welded, validated).
        faces: (nf, 3) int32, counter-clockwise seen from outside (outward normals).
        is_closed: every edge has exactly two consistently wound faces.
        volume: m^3 (an estimate for an open mesh: |signed volume|).
        area: m^2.
        density: kg/m^3 (uniform).
        mass: kg.
        center_of_mass: (3,) the zero vector: the object frame's origin.
        frame_origin: (3,) the centre of mass in the file's coordinates, metres.
        inertia: (3, 3) inertia tensor about the centre of mass, kg m^2, object axes.
        radius: max |v - c| over the vertices, metres: the default torque scale.
        samples: :class:`SurfaceSamples` with inward normals (for an open mesh, "inward" is
            the side its validated winding makes the inside).
        scale: metres per file unit that was applied.
        units: the unit applied ("m", "mm", ...; "" when a bare scale was given).
        sha256: hex digest of the file's bytes; for built-ins and arrays, of the generated
            vertex (float64) and face (int32) arrays.
        warnings: what validation found or fixed (open boundary, re-wound or removed faces,
            implausible size for the unit...). Also logged to the ``grasp_tool.objects`` logger.
        report: counts behind the warnings (welded vertices, removed faces, boundary edges...).
    """

    name: str
    source: Optional[Path]
    vertices: np.ndarray
    faces: np.ndarray
    is_closed: bool
    volume: float
    area: float
    density: float
    mass: float
    center_of_mass: np.ndarray
    frame_origin: np.ndarray
    inertia: np.ndarray
    radius: float
    samples: SurfaceSamples
    scale: float
    units: str
    sha256: str
    warnings: Tuple[str, ...]
    report: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"GraspObject(name={self.name!r}, vertices={len(self.vertices)}, "
            f"faces={len(self.faces)}, closed={self.is_closed}, mass={self.mass:.4g} kg, "
            f"radius={self.radius:.4g} m, samples={len(self.samples)}, "
            f"warnings={len(self.warnings)})"
        )


def builtin_objects() -> list:
    """Names of the built-in objects (generated, no file needed), e.g. ``["screwdriver", ...]``."""
    return [b["name"] for b in _core._builtin_objects()]


def builtin_object_info() -> list:
    """The built-ins with their descriptions (dimensions) and default masses (kg)."""
    return [dict(b) for b in _core._builtin_objects()]


def _number(value, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"load_object: {what} must be a number, got {value!r}")
    return float(value)


def _positive_or_zero(value, what: str) -> float:
    if value is None:
        return 0.0
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{what} must be finite and > 0, got {value!r}")
    return v


def _wrap(d: dict, source: Optional[Path], sha256: str) -> GraspObject:
    samples = SurfaceSamples(
        points=_frozen(d["sample_points"]),
        normals=_frozen(d["sample_normals"]),
        faces=_frozen(d["sample_faces"]),
    )
    obj = GraspObject(
        name=d["name"],
        source=source,
        vertices=_frozen(d["vertices"]),
        faces=_frozen(d["faces"]),
        is_closed=bool(d["is_closed"]),
        volume=float(d["volume"]),
        area=float(d["area"]),
        density=float(d["density"]),
        mass=float(d["mass"]),
        center_of_mass=_frozen(d["center_of_mass"]),
        frame_origin=_frozen(d["frame_origin"]),
        inertia=_frozen(d["inertia"]),
        radius=float(d["radius"]),
        samples=samples,
        scale=float(d["scale"]),
        units=str(d["units"]),
        sha256=sha256,
        warnings=tuple(d["warnings"]),
        report=dict(d["report"]),
    )
    for w in obj.warnings:
        _log.warning("%s: %s", obj.name, w)
    return obj


def _array_digest(d: dict) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(d["vertices"], dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(d["faces"], dtype=np.int32).tobytes())
    return h.hexdigest()


def load_object(
    path_or_name: Union[str, os.PathLike, "trimesh.Trimesh"],  # noqa: F821
    *,
    scale: Optional[float] = None,
    units: Optional[str] = None,
    samples: int = 2000,
    seed: int = 0,
    density: Optional[float] = None,
    mass: Optional[float] = None,
    even: bool = False,
    threads: Optional[int] = None,
) -> GraspObject:
    """Load an object: a mesh file, a built-in name, or a ``trimesh.Trimesh``.

    Args:
        path_or_name: a path (``str`` or ``pathlib.Path``) to any format assimp reads (OBJ,
            STL, PLY, OFF, glTF/GLB, DAE, 3MF, ...); a built-in name (see
            :func:`builtin_objects`), used when no file of that name exists; or any object
            with ``vertices`` (n, 3) and ``faces`` (m, 3) such as a ``trimesh.Trimesh`` (a
            ``trimesh.Scene`` is merged with its transforms first). Files are read by assimp
            in a child process, so a corrupt file raises MeshError instead of crashing.
        scale: metres per file unit (e.g. 0.001 for millimetres). At most one of scale/units.
        units: the file's unit: "m" (default), "cm", "mm", "in", "um", "ft". A size over 3 m
            or under 5 mm across adds a warning naming the unit the file looks like.
        samples: number K >= 0 of surface samples.
        seed: non-negative integer; the samples depend only on it (not on the thread count).
        density: kg/m^3 of the uniform solid (default 1000, water; built-ins default to the
            mass of a typical real tool instead). At most one of density/mass.
        mass: kg; the density follows from the volume.
        even: blue-noise samples (sample elimination, evenly spaced) instead of independent
            points by area.
        threads: OpenMP threads of the sampling (used from 50000 samples on); ``None``: all
            cores. The samples do not depend on it.

    Returns:
        A :class:`GraspObject`, every array in the object frame (origin at the centre of mass,
        file axes, metres): ``center_of_mass`` is zero and ``frame_origin`` is the centre of
        mass in the file's (scaled) coordinates.

    Raises:
        MeshError: (a ValueError) the file is missing, a directory, empty, of an unknown
            format, unreadable, has no triangles, non-finite coordinates or zero area.
        ValueError: bad arguments (both scale and units, an unknown unit, negative samples...).
    """
    # scale and units are checked and resolved once, in C++ (resolve_units).
    scale_f = None if scale is None else _number(scale, "scale")
    units_s = "" if units is None else str(units)
    if (isinstance(samples, bool) or not isinstance(samples, (int, np.integer))
            or not 0 <= samples <= MAX_SAMPLES):
        raise ValueError(f"load_object: samples must be an integer in [0, {MAX_SAMPLES}], got {samples!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
        raise ValueError(f"load_object: seed must be an integer in [0, 2**64), got {seed!r}")
    if density is not None and mass is not None:
        raise ValueError("load_object: give density or mass, not both")
    dens = _positive_or_zero(density, "density")
    mass_f = _positive_or_zero(mass, "mass")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer))
                                or not 1 <= threads <= MAX_THREADS):
        raise ValueError(f"load_object: threads must be an integer in [1, {MAX_THREADS}] or None, "
                         f"got {threads!r}")
    common = dict(samples=int(samples), seed=int(seed), density=dens, mass=mass_f, even=bool(even),
                  threads=0 if threads is None else int(threads))

    if (not hasattr(path_or_name, "vertices") and hasattr(path_or_name, "geometry")
            and hasattr(path_or_name, "to_mesh")):  # a trimesh.Scene: node transforms applied
        path_or_name = path_or_name.to_mesh()
    if hasattr(path_or_name, "vertices") and hasattr(path_or_name, "faces"):
        name = "<arrays>"
        meta = getattr(path_or_name, "metadata", None)
        if isinstance(meta, dict) and meta.get("file_name"):
            name = str(meta["file_name"])
        d = _core._object_from_arrays(
            np.asarray(path_or_name.vertices, dtype=np.float64),
            np.asarray(path_or_name.faces, dtype=np.int64),
            scale=scale_f, units=units_s, name=name, **common,
        )
        return _wrap(d, None, _array_digest(d))

    if isinstance(path_or_name, str) and not os.path.exists(path_or_name):
        key = path_or_name.strip().lower()
        if key in builtin_objects():
            if scale is not None or units is not None:
                raise ValueError(f"load_object: the built-in {key!r} is in metres; "
                                 "scale and units apply to files only")
            d = _core._builtin_object(key, **common)
            return _wrap(d, None, _array_digest(d))

    if not isinstance(path_or_name, (str, os.PathLike)):
        raise TypeError(
            "load_object: expected a path, a built-in name or a mesh with vertices and faces, "
            f"got {type(path_or_name).__name__}"
        )
    path = Path(os.fspath(path_or_name))
    spath = str(path)
    if isinstance(path_or_name, str) and not path.suffix and not path.exists():
        raise MeshError(f"{spath}: no such file, and not a built-in object "
                        f"(built-ins: {', '.join(builtin_objects())})")
    d = _core._load_object_file(spath, scale=scale_f, units=units_s, name=path.stem, **common)
    h = hashlib.sha256()
    with open(spath, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return _wrap(d, path.resolve(), h.hexdigest())


def surface_normals(obj: GraspObject, points) -> np.ndarray:
    """Inward unit normals at points on the surface of `obj` (object frame, metres).

    Each point takes the area-weighted normal of its nearest mesh vertex, oriented like its
    nearest surface sample (whose normal points inward). Used when a grasp file gives contact
    positions without normals.

    Args:
        obj: what :func:`load_object` returns (with samples).
        points: (n, 3) positions, metres, object frame.
    Returns:
        (n, 3) float64 unit normals pointing into the object.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    v = np.asarray(obj.vertices, float)
    f = np.asarray(obj.faces, np.int64)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = 2 x area
    vn = np.zeros_like(v)
    for k in range(3):
        np.add.at(vn, f[:, k], fn)
    sp, sn = np.asarray(obj.samples.points, float), np.asarray(obj.samples.normals, float)
    if len(sp) == 0:
        raise ValueError("surface_normals: the object has no surface samples to orient the normals")
    normals = []
    for q in p:
        n = vn[np.argmin(np.sum((v - q) ** 2, axis=1))]
        n = n / (np.linalg.norm(n) or 1.0)
        if n @ sn[np.argmin(np.sum((sp - q) ** 2, axis=1))] < 0:
            n = -n
        normals.append(n)
    return np.array(normals).reshape(-1, 3)


def _closest_on_triangles(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """(m, 3) closest points to the point `p` (3,) on the m triangles (a, b, c), each (m, 3):
    Ericson's region test (Real-Time Collision Detection, 5.1.5), vectorised over triangles."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = np.einsum("ij,ij->i", ab, ap), np.einsum("ij,ij->i", ac, ap)
    bp, cp = p - b, p - c
    d3, d4 = np.einsum("ij,ij->i", ab, bp), np.einsum("ij,ij->i", ac, bp)
    d5, d6 = np.einsum("ij,ij->i", ab, cp), np.einsum("ij,ij->i", ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        denom = va + vb + vc
        v_in, w_in = vb / denom, vc / denom
        t_ab = d1 / (d1 - d3)
        t_ac = d2 / (d2 - d6)
        t_bc = (d4 - d3) / ((d4 - d3) + (d5 - d6))
    # Inside the face, then the edge and vertex regions overwrite it where they apply.
    out = a + v_in[:, None] * ab + w_in[:, None] * ac
    regions = [
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b + t_bc[:, None] * (c - b)),
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a + t_ac[:, None] * ac),
        ((d6 >= 0) & (d5 <= d6), c),
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a + t_ab[:, None] * ab),
        ((d3 >= 0) & (d4 <= d3), b),
        ((d1 <= 0) & (d2 <= 0), a),
    ]
    for mask, q in regions:  # later entries win: Ericson's order of tests (A, B, AB, C, AC, BC)
        out = np.where(mask[:, None], q, out)
    return np.where(np.isfinite(out), out, a)  # a degenerate (zero-area) triangle: its first vertex


def surface_distance(obj: GraspObject, points) -> np.ndarray:
    """Distance (m) of each point to the surface of `obj` (the nearest point on any triangle).

    Args:
        obj: what :func:`load_object` returns.
        points: (n, 3) positions, metres, object frame.
    Returns:
        (n,) float64 distances, metres. Cost n x faces; meant for the few contacts of a grasp
        (a C++ nearest-point index would serve many points).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    v = np.asarray(obj.vertices, float)
    f = np.asarray(obj.faces, np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    out = np.empty(len(p))
    for i, q in enumerate(p):
        out[i] = np.sqrt(np.min(np.sum((_closest_on_triangles(q, a, b, c) - q) ** 2, axis=1)))
    return out
