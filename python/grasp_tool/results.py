"""Results of a run: the versioned `result.json` (schema in `schema/result-2.json`; version 1
files are still read) and safe writes.

Files are written atomically (a temporary file in the same folder, then `os.replace`), so a
reader never sees half a file. Nothing already in an output folder is replaced unless the caller
says so (`force`): :func:`check_output` checks every planned name before any work is done.
"""
from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import os
import tempfile
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Optional

import numpy as np

from . import safe_json

SCHEMA_VERSION = 2
SCHEMA_ID = f"urn:grasp-tool:result-{SCHEMA_VERSION}"
#: Schemas this version reads (it writes only the newest).
READABLE_SCHEMAS = {f"urn:grasp-tool:result-{v}": v for v in (1, 2)}
#: How each grasp type ranks its quality (docs/conventions.md).
METRICS = {
    "power": {"metric": "epsilon", "better": "larger"},
    "precision": {"metric": "precision", "better": "smaller"},
}


class OutputExistsError(FileExistsError):
    """The output folder already holds files this run would write (and `force` was not given)."""


def load_schema(version: int = SCHEMA_VERSION) -> dict:
    """The JSON Schema of `result.json` version `version`, as shipped in the package."""
    text = resources.files("grasp_tool").joinpath("schema", f"result-{version}.json").read_text("utf-8")
    return json.loads(text)


def validate(result: dict) -> None:
    """Raise `jsonschema.ValidationError` unless `result` follows the shipped schema of its
    version (the newest when it names none this version reads)."""
    import jsonschema

    version = READABLE_SCHEMAS.get(result.get("schema") if isinstance(result, dict) else None,
                                   SCHEMA_VERSION)
    jsonschema.validate(result, load_schema(version), cls=jsonschema.Draft202012Validator)


def sha256_file(path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def write_bytes_atomic(path, data: bytes, *, overwrite: bool = True) -> Path:
    """Write `data` to `path` through a temporary file in the same folder and `os.replace`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not overwrite and path.exists():
        raise OutputExistsError(f"{path}: already exists (use --force to replace it)")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp's 0600 would hide reports from others
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_text_atomic(path, text: str, **kwargs) -> Path:
    return write_bytes_atomic(path, text.encode("utf-8"), **kwargs)


def to_json(result: dict) -> str:
    return json.dumps(result, indent=2, allow_nan=False) + "\n"


def check_output(out, names, force: bool) -> Path:
    """Check, without touching anything, that the folder `out` can take the files `names`
    (relative paths); the writes create it.

    Raises OutputExistsError naming the files already there, unless `force`; NotADirectoryError
    when `out` (or a parent) is a file.
    """
    out = Path(out)
    for parent in [out, *out.parents]:
        if parent.exists() and not parent.is_dir():
            raise NotADirectoryError(f"--out {out}: {parent} is a file, expected a folder")
    clashes = [n for n in names if (out / n).exists()]
    if clashes and not force:
        shown = ", ".join(clashes[:3]) + (f" and {len(clashes) - 3} more" if len(clashes) > 3 else "")
        raise OutputExistsError(f"--out {out}: already holds {shown}; use --force to replace")
    return out


# ---------------------------------------------------------------------------------------------
# Building the result dict from the API's objects


def number(x):
    """A JSON number: a Python float, or None for NaN and infinities (JSON has neither)."""
    x = float(x)
    return x if math.isfinite(x) else None


def vector(a) -> list:
    return [number(v) for v in np.asarray(a, dtype=float).ravel()]


def matrix(a) -> list:
    a = np.asarray(a, dtype=float)
    return [vector(row) for row in a.reshape(a.shape[0], -1)]


def _get(obj, *names, default=None):
    """The first attribute (or key) of `obj` among `names` that exists."""
    for name in names:
        if isinstance(obj, dict) and name in obj:
            return obj[name]
        if hasattr(obj, name):
            return getattr(obj, name)
    return default


def force_vectors(forces, normals) -> np.ndarray:
    """(n, 3) force vectors from (n, 3) vectors or (n,) normal-force magnitudes along normals."""
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    f = np.asarray(forces, dtype=float)
    if f.shape == (len(normals),):
        return f[:, None] * normals
    return f.reshape(len(normals), 3)


def contacts(points, normals, forces=None, indices=None, file_points=None) -> list[dict]:
    """The `contacts` rows: object-frame position, inward normal, optional sample index, force
    vector and position in the mesh file's coordinates (`position_file`)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    rows = []
    fv = None if forces is None else force_vectors(forces, normals)
    for i in range(len(points)):
        row = {"position": vector(points[i]), "normal": vector(normals[i])}
        if file_points is not None:
            row["position_file"] = vector(np.asarray(file_points, dtype=float).reshape(-1, 3)[i])
        if indices is not None:
            row["index"] = int(np.asarray(indices).ravel()[i])
        if fv is not None:
            row["force"] = vector(fv[i])
        rows.append(row)
    return rows


def quality(grasp: str, value, force_closure: bool) -> dict:
    return {**METRICS[grasp], "value": None if value is None else number(value),
            "force_closure": bool(force_closure)}


def ggl_rows(ggl, top: int) -> list[dict]:
    """The first `top` rows of a Grasp Generation List (sample indices and quality per row)."""
    if ggl is None:
        return []
    indices = _get(ggl, "indices")
    values = _get(ggl, "quality", "qualities")
    if indices is None or values is None or len(np.asarray(values)) == 0:
        return []
    values = np.asarray(values, dtype=float).ravel()
    indices = np.asarray(indices)
    if len(values) == 0:
        return []
    indices = indices.reshape(len(values), -1)
    return [{"indices": [int(i) for i in indices[k]], "quality": number(values[k])}
            for k in range(min(top, len(indices)))]


def stats(s) -> dict:
    """Search counters: evaluations, force-closure grasps among them, seconds, and what else
    the search reports (pruned, generations, threads, whether a time limit or a cancel ended it)."""
    out = {
        "evaluations": int(_get(s, "evaluations", default=0)),
        "force_closure": int(_get(s, "force_closure", default=0)),
        "seconds": number(_get(s, "seconds", default=0.0)),
    }
    for key in ("pruned", "generations", "threads"):
        if _get(s, key) is not None:
            out[key] = int(_get(s, key))
    for key in ("time_limited", "cancelled"):
        if _get(s, key) is not None:
            out[key] = bool(_get(s, key))
    return out


def certificate(c) -> dict:
    """The certificate of optimality over the sample (optimize(..., certify=True))."""
    return {"complete": bool(c.complete), "upper_bound": number(c.upper_bound), "gap": number(c.gap),
            "anchors": int(c.anchors), "anchors_done": int(c.anchors_done),
            "evaluations": int(c.evaluations), "improved": bool(c.improved), "seconds": number(c.seconds)}


def measures(best) -> dict | None:
    """Both quality measures, the GWS rank and the weakest direction of a found grasp."""
    if best is None:
        return None
    out = {}
    for key in ("epsilon", "precision"):
        if _get(best, key) is not None:
            out[key] = number(_get(best, key))
    if _get(best, "rank") is not None:
        out["rank"] = int(best.rank)
    if _get(best, "weakest_direction") is not None:
        out["weakest_direction"] = vector(best.weakest_direction)
    return out


def object_entry(obj, *, name: str, file=None, scale=None, units=None) -> dict:
    """The `object` section: where it came from and its mass properties (object frame).

    `sha256` is the file's (for a built-in: load_object's digest of its generated arrays);
    `scale` and `units` are what load_object applied when it says so, else what was asked.
    """
    sha = _get(obj, "sha256")
    if file is not None and not sha:
        sha = sha256_file(file)
    applied_scale = _get(obj, "scale", default=scale)
    applied_units = _get(obj, "units", default=units) or None
    entry = {
        "name": name,
        "file": None if file is None else str(file),
        "sha256": sha or None,
        "builtin": file is None,
        "scale": None if applied_scale is None else number(applied_scale),
        "units": applied_units,
        "vertices": int(len(obj.vertices)),
        "faces": int(len(obj.faces)),
        "center_of_mass": vector(obj.center_of_mass),
        "radius": number(obj.radius),
        "is_closed": bool(_get(obj, "is_closed", default=True)),
        "warnings": [str(w) for w in (_get(obj, "warnings", default=()) or ())],
    }
    for key in ("mass", "volume"):
        if _get(obj, key) is not None:
            entry[key] = number(_get(obj, key))
    if _get(obj, "frame_origin") is not None:
        entry["frame_origin"] = vector(obj.frame_origin)
    samples = _get(obj, "samples")
    if samples is not None:
        entry["samples"] = int(len(samples.points))
    return entry


def document(*, object_: dict, parameters: dict, results: list[dict], files: dict, version: str) -> dict:
    """The whole `result.json` document."""
    return {
        "schema": SCHEMA_ID,
        "schema_version": SCHEMA_VERSION,
        "tool": {"name": "grasp-tool", "version": str(version)},
        "created": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "units": {"length": "m", "force": "N", "torque": "N m",
                  "wrench": "force N; torque divided by the torque scale rho (m): N"},
        "frame": {"origin": "center_of_mass", "axes": "mesh file axes (scaled)",
                  "normals": "inward (into the object)"},
        "object": object_,
        "parameters": parameters,
        "results": results,
        "files": files,
    }


def jacobian(points, center, rho) -> dict:
    """The `jacobian` section: grasp-matrix measures of the point-finger hand."""
    from .quality import ellipsoids

    e = ellipsoids(points, center=center, torque_scale=rho)
    return {
        "singular_values": vector(e.singular_values),
        "min_singular_value": number(e.min_singular_value),
        "volume": number(e.wrench_volume),
        "isotropy": number(e.isotropy),
        "rank": int(e.rank),
    }


def file_positions(obj, points) -> np.ndarray:
    """(n, 3) object-frame points (m) in the mesh file's own coordinates and units:
    ``(p + frame_origin) / scale`` (the object frame keeps the file's axes)."""
    origin = np.asarray(_get(obj, "frame_origin", default=np.zeros(3)), dtype=float).reshape(3)
    scale = float(_get(obj, "scale", default=1.0) or 1.0)
    return (np.asarray(points, dtype=float).reshape(-1, 3) + origin) / scale


def refinement(r, grasp: str, best) -> dict:
    """The `refinement` member of a result entry (``optimize(refine=True)``)."""
    u = r.unrefined
    out = {"refined": bool(r.refined), "skipped": r.skipped,
           "unrefined_quality": None if u is None else number(u.quality),
           "unrefined_epsilon": None if u is None else number(u.epsilon),
           "grasps": int(r.grasps), "row": None if r.row is None else int(r.row),
           "moves": int(r.moves), "evaluations": int(r.evaluations), "seconds": number(r.seconds)}
    if u is not None:
        out["unrefined_indices"] = [int(i) for i in np.asarray(u.indices).ravel()]
    if r.refined and best is not None:
        out["nearest_samples"] = [int(i) for i in np.asarray(best.indices).ravel()]
    return out


def result_entry(obj, res, grasp: str, mu: float, rho: float) -> dict:
    """One element of `results` in result.json from an ``optimize()`` result."""
    best = getattr(res, "best", None)
    found = best is not None and bool(getattr(best, "force_closure", False))
    history = getattr(res, "history", None)
    entry = {
        "grasp": grasp, "mu": float(mu), "found": found,
        "quality": quality(grasp, getattr(best, "quality", None) if found else None, found),
        "measures": measures(best) if found else None,
        "contacts": [], "jacobian": None,
        "ggl": ggl_rows(getattr(res, "ggl", None), top=10),
        "stats": stats(getattr(res, "stats", {})),
        "history": [number(q) for q in (history if history is not None else [])],
        "visuals": {"images": [], "glb": None},
    }
    if getattr(res, "certificate", None) is not None:
        entry["certificate"] = certificate(res.certificate)
    if getattr(res, "refinement", None) is not None:
        entry["refinement"] = refinement(res.refinement, grasp, best)
    if found:
        # Refined contacts are points of the mesh, not samples: no sample index.
        entry["contacts"] = contacts(best.points, best.normals, best.forces,
                                     None if getattr(best, "refined", False) else best.indices,
                                     file_points=file_positions(obj, best.points))
        entry["jacobian"] = jacobian(best.points, obj.center_of_mass, rho)
    return entry


# ---------------------------------------------------------------------------------------------
# Reading grasps back: result.json of `optimize`, or a hand-written grasp file

#: The `format` name of a hand-written grasp file (see docs/cli.md).
GRASP_FORMAT = "grasp-tool-grasp"
_GRASP_FILE_KEYS = {"format", "version", "mu", "target", "contacts", "object"}
_CONTACT_KEYS = {"position", "normal", "force", "index", "position_file"}


class GraspFileError(ValueError):
    """A grasp or result file that cannot be read; the message names the file and the field."""


@dataclass(frozen=True, eq=False)
class GraspSpec:
    """One grasp read from a file, in what :func:`grasp_tool.grasp_quality` and the assist
    session take.

    Attributes:
        points: (n, 3) contact positions, metres, object frame.
        normals: (n, 3) inward unit normals, or None (look them up on the mesh:
            :func:`grasp_tool.objects.surface_normals`).
        forces: None, (n,) normal forces or (n, 3) force vectors, newtons.
        indices: (n,) surface-sample indices (result.json) or None.
        grasp: "power", "precision" or None (not said).
        mu: friction coefficient or None (not said).
        target: the optimal quality to compare with (value function), or None.
        object: the file's `object` section (name, sha256, scale, units...) or None.
        source: the file it came from.
        f_max: the planning normal force per contact the result was found with (N), or None.
    """

    points: np.ndarray
    normals: Optional[np.ndarray]
    forces: Optional[np.ndarray]
    indices: Optional[np.ndarray]
    grasp: Optional[str]
    mu: Optional[float]
    target: Optional[float]
    object: Optional[dict]
    source: str
    f_max: Optional[float] = None


def read_grasps(path, *, grasp: Optional[str] = None, mu: Optional[float] = None) -> list:
    """Grasps from a ``result.json`` of ``optimize`` (its force-closure results, filtered by
    `grasp` and `mu` when given) or a hand-written grasp file (``{"contacts": [{"position":
    [x, y, z], "normal": [...], "force": f or [fx, fy, fz]}, ...], "mu": ..., "target":
    {"grasp": ..., "quality": ...}}``; see docs/cli.md).

    Returns:
        A non-empty list of :class:`GraspSpec`.

    Raises:
        GraspFileError (a ValueError) naming the file and the problem: not JSON, an unknown
        key, a missing or malformed field, no matching result.
    """
    where = str(path)
    try:
        data = safe_json.loads(Path(path).read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GraspFileError(f"{where}: not valid JSON ({' '.join(str(exc).split())})") from None
    if not isinstance(data, dict):
        raise GraspFileError(f"{where}: expected a JSON object, got {type(data).__name__}")
    if str(data.get("schema", "")).startswith("urn:grasp-tool:result-"):
        return _read_result(where, data, grasp, mu)
    return [_read_grasp_file(where, data)]


def _read_result(where: str, data: dict, grasp, mu) -> list:
    if data.get("schema") not in READABLE_SCHEMAS:
        raise GraspFileError(f"{where}: schema {data.get('schema')!r} is not one this version "
                             f"reads ({', '.join(READABLE_SCHEMAS)})")
    import jsonschema

    try:
        validate(data)
    except jsonschema.ValidationError as exc:
        at = "/".join(str(p) for p in exc.absolute_path) or "(top level)"
        raise GraspFileError(f"{where}: {at}: {' '.join(exc.message.split())}") from None
    rows = [r for r in data["results"] if r.get("found")
            and (grasp is None or r["grasp"] == grasp) and (mu is None or r["mu"] == mu)]
    if not rows:
        raise GraspFileError(f"{where}: no force-closure result"
                             + (f" for grasp {grasp}" if grasp else "")
                             + (f" at mu {mu:g}" if mu is not None else ""))
    out = []
    for row in rows:
        spec = _contacts(where, row["contacts"])
        f_max = row.get("f_max", data["parameters"].get("f_max"))
        out.append(GraspSpec(**spec, grasp=row["grasp"], mu=float(row["mu"]),
                             target=row["quality"]["value"], object=data["object"], source=where,
                             f_max=float(f_max) if isinstance(f_max, (int, float)) else None))
    return out


def _read_grasp_file(where: str, data: dict) -> GraspSpec:
    unknown = sorted(set(data) - _GRASP_FILE_KEYS)
    if unknown:
        raise GraspFileError(f"{where}: unknown key {unknown[0]!r} (expected "
                             f"{', '.join(sorted(_GRASP_FILE_KEYS))})")
    fmt, version = data.get("format"), data.get("version")
    if fmt not in (None, GRASP_FORMAT) or version not in (None, 1):
        raise GraspFileError(f"{where}: expected format {GRASP_FORMAT!r} version 1, "
                             f"got {fmt!r} version {version!r}")
    kind, target, mu = None, None, None
    t = data.get("target")
    if t is not None:
        if (not isinstance(t, dict) or set(t) - {"grasp", "quality"}
                or isinstance(t.get("quality"), bool) or not isinstance(t.get("quality"), (int, float))
                or t.get("grasp", "power") not in METRICS):
            raise GraspFileError(f"{where}: target: expected {{\"grasp\": \"power\"|\"precision\", "
                                 f"\"quality\": number}}, got {t!r}")
        kind, target = t.get("grasp", "power"), float(t["quality"])
    if data.get("mu") is not None:
        m = data["mu"]
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not (0 <= m < math.inf):
            raise GraspFileError(f"{where}: mu: expected a number >= 0, got {m!r}")
        mu = float(m)
    obj = data.get("object")
    if obj is not None and not isinstance(obj, dict):
        raise GraspFileError(f"{where}: object: expected a JSON object, got {type(obj).__name__}")
    return GraspSpec(**_contacts(where, data.get("contacts")), grasp=kind, mu=mu, target=target,
                     object=obj, source=where)


def _contacts(where: str, contacts) -> dict:
    """Positions, normals, forces and indices of a `contacts` list, checked."""
    if not isinstance(contacts, list) or not (2 <= len(contacts) <= 16):
        raise GraspFileError(f"{where}: contacts: expected a list of 2 to 16 contacts, "
                             f"got {contacts!r:.60}")
    for i, c in enumerate(contacts):
        if not isinstance(c, dict):
            raise GraspFileError(f"{where}: contact {i + 1}: expected a JSON object, got {c!r:.40}")
        unknown = sorted(set(c) - _CONTACT_KEYS)
        if unknown:
            raise GraspFileError(f"{where}: contact {i + 1}: unknown key {unknown[0]!r} (expected "
                                 f"{', '.join(sorted(_CONTACT_KEYS))})")

    def column(key, width):
        have = [c.get(key) is not None for c in contacts]
        if not any(have):
            return None
        if not all(have):
            raise GraspFileError(f"{where}: contacts: {key!r} given for some contacts but not all")
        try:
            values = [np.asarray(c[key], dtype=float) for c in contacts]
        except (TypeError, ValueError):
            raise GraspFileError(f"{where}: contacts: {key!r} must hold numbers") from None
        shapes = {v.shape for v in values}
        allowed = {(width,)} | ({()} if key == "force" else set())
        if len(shapes) != 1 or not shapes <= allowed:
            raise GraspFileError(f"{where}: contacts: {key!r} expected "
                                 + ("a number or 3 numbers" if key == "force" else f"{width} numbers")
                                 + f" per contact (the same for all), got shapes {sorted(shapes)}")
        a = np.stack(values)
        if not np.all(np.isfinite(a)):
            raise GraspFileError(f"{where}: contacts: {key!r} has a value that is not finite")
        return a

    points = column("position", 3)
    if points is None:
        raise GraspFileError(f"{where}: contacts: every contact needs a \"position\" [x, y, z]")
    normals = column("normal", 3)
    if normals is not None:
        # Hand-written files round their numbers: accept unit normals to 1%, then normalise.
        length = np.linalg.norm(normals, axis=1)
        bad = np.nonzero(np.abs(length - 1.0) > 1e-2)[0]
        if len(bad):
            raise GraspFileError(f"{where}: contact {bad[0] + 1}: 'normal' expected a unit "
                                 f"vector, got length {length[bad[0]]:.6g}")
        normals = normals / length[:, None]
    forces = column("force", 3)
    if forces is not None and forces.ndim == 1 and np.any(forces < 0):
        bad = int(np.nonzero(forces < 0)[0][0])
        raise GraspFileError(f"{where}: contact {bad + 1}: 'force' expected a normal force >= 0 (N: a "
                             f"sensor's pressure), got {forces[bad]:g}")
    index = None  # sample indices: kept when every contact has an integer one
    if all(isinstance(c.get("index"), int) and not isinstance(c.get("index"), bool) for c in contacts):
        index = np.array([c["index"] for c in contacts], dtype=np.int64)
    return {"points": points, "normals": normals, "forces": forces, "indices": index}
