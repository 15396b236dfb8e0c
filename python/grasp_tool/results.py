"""Results of a run: the versioned `result.json` (schema in `schema/result-1.json`) and safe writes.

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
from importlib import resources
from pathlib import Path

import numpy as np

SCHEMA_ID = "urn:grasp-tool:result-1"
SCHEMA_VERSION = 1
#: How each grasp type ranks its quality (docs/conventions.md).
METRICS = {
    "power": {"metric": "epsilon", "better": "larger"},
    "precision": {"metric": "precision", "better": "smaller"},
}


class OutputExistsError(FileExistsError):
    """The output folder already holds files this run would write (and `force` was not given)."""


def load_schema() -> dict:
    """The JSON Schema of `result.json`, as shipped in the package."""
    text = resources.files("grasp_tool").joinpath("schema", "result-1.json").read_text("utf-8")
    return json.loads(text)


def validate(result: dict) -> None:
    """Raise `jsonschema.ValidationError` unless `result` follows the shipped schema."""
    import jsonschema

    jsonschema.validate(result, load_schema(), cls=jsonschema.Draft202012Validator)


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


def contacts(points, normals, forces=None, indices=None) -> list[dict]:
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    rows = []
    fv = None if forces is None else force_vectors(forces, normals)
    for i in range(len(points)):
        row = {"position": vector(points[i]), "normal": vector(normals[i])}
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
