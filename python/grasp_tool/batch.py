"""Batch: `optimize` over every mesh of a set, on the local cores or a Dask cluster, resumably.

Each object runs the `optimize` command itself (its callback, with ``--out`` a temporary folder
under ``OUT/.tmp``), so a batch folder ``OUT/objects/NAME-KEY`` holds exactly what
``grasp-tool optimize --out`` writes. The folder is renamed into place when the object is
finished, and only then is the object recorded as done in ``OUT/journal.jsonl`` (one JSON line
per finished or failed object, appended and fsynced by this process alone). So a run killed at
any point loses only the objects in flight; a rerun skips the recorded ones and redoes the rest.

KEY is the sha256 of the mesh file's sha256 and the parameters that change the result (every
option but ``threads``); see docs/batch.md for the layout and the resume rules.
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import csv
import datetime as _dt
import hashlib
import html
import io
import json
import logging
import os
import re
import shutil
import signal
import sys
import threading
import time
import uuid
from pathlib import Path

__all__ = ["batch", "BatchError", "MESH_SUFFIXES", "collect_meshes"]

#: File suffixes taken as meshes when a folder is given (any format assimp reads can be listed
#: in a list file).
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb", ".gltf", ".dae", ".3ds", ".fbx", ".3mf")
#: Options of `optimize` that are not per-batch options.
_NOT_BATCH_OPTIONS = {"mesh", "object_name", "out", "fmt", "force", "quiet"}
#: Changes when the key's definition changes (old results are then redone, not misread).
_KEY_VERSION = 1
JOURNAL = "journal.jsonl"
#: One object at a time per process: the stdout redirection is process-wide and VTK's
#: rendering is not thread-safe (a Dask worker with several threads runs them in turn).
_ONE_AT_A_TIME = threading.Lock()


class BatchError(ValueError):
    """Bad input to a batch as a whole (a missing source, no meshes, a busy output folder)."""


# ---------------------------------------------------------------------------------------------
# The set of meshes


def collect_meshes(sources, exclude=None) -> list[str]:
    """Absolute paths of the meshes in `sources`, in order, each once.

    `sources` is a path or a list of paths; each is a folder (every file with a suffix of
    MESH_SUFFIXES below it, sorted, except below the folder `exclude`: a batch's own output,
    whose GLB scenes are meshes too), a mesh file (a suffix of MESH_SUFFIXES), or a list file:
    one path per line, relative to the list file's folder, blank lines and ``#`` comments
    ignored. Listed files need not exist (a missing one is recorded as failed).
    """
    if isinstance(sources, (str, os.PathLike)):
        sources = [sources]
    skip = None if exclude is None else Path(os.path.abspath(exclude))
    found: list[str] = []
    for source in sources:
        path = Path(source)
        if path.is_dir():
            meshes = sorted(p for p in path.rglob("*") if p.suffix.lower() in MESH_SUFFIXES and p.is_file()
                            and not (skip and skip in Path(os.path.abspath(p)).parents))
            if not meshes:
                raise BatchError(f"{path}: no mesh files in this folder (looked for "
                                 f"{', '.join(MESH_SUFFIXES)})")
            found += [os.path.abspath(p) for p in meshes]
        elif path.suffix.lower() in MESH_SUFFIXES:
            if not path.is_file():
                raise BatchError(f"{path}: no such mesh file")
            found.append(os.path.abspath(path))
        elif path.is_file():
            found += _read_list_file(path)
        else:
            raise BatchError(f"{path}: no such folder or list file")
    if not found:
        raise BatchError("no meshes given (the list files are empty)")
    return list(dict.fromkeys(found))


def _read_list_file(path: Path) -> list[str]:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise BatchError(f"{path}: expected a folder, a mesh file ({', '.join(MESH_SUFFIXES)}) or a "
                         "text file listing meshes, got a binary file") from None
    lines = [line.strip() for line in text.splitlines()]
    return [os.path.abspath(path.parent / line) for line in lines if line and not line.startswith("#")]


# ---------------------------------------------------------------------------------------------
# Options: the optimize command's own parameters and types


def _optimize_command():
    from .cli import optimize

    return optimize


def _check_options(given: dict) -> dict:
    """Every batch option of `optimize`, converted and checked by that command's own types
    (defaults filled in). Raises ValueError naming the option."""
    import click

    command = _optimize_command()
    params = {p.name: p for p in command.params if p.expose_value and p.name not in _NOT_BATCH_OPTIONS}
    unknown = sorted(set(given) - set(params))
    if unknown:
        raise TypeError(f"batch: unknown option(s) {', '.join(unknown)} (expected some of "
                        f"{', '.join(sorted(params))})")
    ctx = click.Context(command)
    options = {}
    for name, param in params.items():
        value = given.get(name)
        if value is None:
            value = param.get_default(ctx)  # every batch option has a default (None for some)
        try:
            options[name] = param.type_cast_value(ctx, value)
        except click.BadParameter as exc:
            raise ValueError(f"batch: {name}: {exc.format_message()}") from None
    if options["scale"] is not None and options["units"] is not None:
        raise ValueError("batch: give at most one of scale and units")
    return options


def _key_parameters(options: dict) -> dict:
    """What makes two results of one mesh the same: every option but the thread count (the
    search gives the same result for any, docs/search.md)."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in sorted(options.items()) if k != "threads"}


def object_key(sha256: str, options: dict) -> str:
    text = json.dumps({"key": _KEY_VERSION, "sha256": sha256, "parameters": _key_parameters(options)},
                      sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


# ---------------------------------------------------------------------------------------------
# One object, in a worker


def _run_object(job: dict) -> dict:
    """Run the optimize command on one mesh into job["tmp"]; never raises for the object's
    own failures: returns {"ok", "error", "seconds"}."""
    with _ONE_AT_A_TIME:
        start = time.perf_counter()
        os.makedirs(job["tmp"], exist_ok=True)  # marks the object as started (see _run_pool)
        error = _invoke_optimize(job)
        return {"ok": error is None, "error": error, "seconds": time.perf_counter() - start}


def _invoke_optimize(job: dict):
    """None, or the one-line error of the optimize command on job["mesh"]."""
    import click

    from . import cli

    command = cli.optimize
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            with click.Context(command) as ctx:
                ctx.invoke(command, mesh=job["mesh"], out=job["tmp"], fmt="text", force=False,
                           quiet=True, **job["options"])
    except click.exceptions.Exit as exc:
        if exc.exit_code not in (cli.EXIT_OK, cli.EXIT_NO_GRASP):  # 3: result.json is written
            return f"optimize exited with code {exc.exit_code}"
    except click.ClickException as exc:
        return cli._one_line(exc.format_message())
    except (cli.InputError, ValueError, OSError) as exc:  # MeshError is a ValueError
        return cli._one_line(exc)
    except Exception as exc:  # noqa: BLE001 - recorded; the other objects go on
        return f"internal error: {type(exc).__name__}: {cli._one_line(exc)}"
    return None


def _worker_start(parent: int) -> None:
    """Pool worker set-up: die with the batch process (Linux), so that a killed batch leaves no
    orphan computing results nobody records."""
    if sys.platform.startswith("linux"):
        import ctypes

        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # 1: PR_SET_PDEATHSIG
    if os.getppid() != parent:  # it died before prctl took effect
        os._exit(1)


# ---------------------------------------------------------------------------------------------
# Executors: a local process pool or Dask


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def _run_pool(jobs: list, workers: int, done) -> None:
    """Run `jobs` in a pool of `workers` fresh processes, calling done(job, outcome) as each
    ends. A worker that dies (a crash, the OOM killer) breaks the pool: the objects it had
    started are retried once in a new pool, then recorded as failed; the others go on."""
    import multiprocessing

    context = multiprocessing.get_context("spawn")  # no forked OpenMP state, no inherited locks
    attempts: dict[int, int] = {}
    while jobs:
        retry = []
        with cf.ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context,
                                    initializer=_worker_start, initargs=(os.getpid(),)) as pool:
            futures = {pool.submit(_run_object, job): job for job in jobs}
            for future in cf.as_completed(futures):
                job = futures[future]
                try:
                    outcome = future.result()
                except cf.process.BrokenProcessPool:
                    if not os.path.isdir(job["tmp"]):  # never started: not its fault
                        retry.append(job)
                        continue
                    attempts[id(job)] = attempts.get(id(job), 0) + 1
                    if attempts[id(job)] < 2:
                        shutil.rmtree(job["tmp"], ignore_errors=True)
                        retry.append(job)
                        continue
                    outcome = {"ok": False, "seconds": None, "error": "the worker process died while "
                               "optimizing this mesh (a crash, or out of memory)"}
                done(job, outcome)
        jobs = retry


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise BatchError("--scheduler needs dask and distributed: pip install 'grasp-tool[dask]'") from None
    return distributed


def _run_dask(jobs: list, scheduler: str, workers: int, done) -> None:
    """Run `jobs` on a Dask cluster: `scheduler` is its address, or "local" for a LocalCluster
    of `workers` single-threaded processes on loopback. A task that raises (a worker lost for
    good: KilledWorker) is recorded as failed."""
    distributed = _import_distributed()
    with contextlib.ExitStack() as stack:
        if scheduler == "local":
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address=":0", silence_logs=logging.ERROR))  # any free port: 8787 may be taken
            client = stack.enter_context(distributed.Client(cluster))
        else:
            client = stack.enter_context(distributed.Client(scheduler, timeout="20s"))
        futures = {client.submit(_run_object, job, pure=False,
                                 key=f"grasp-tool-{Path(job['mesh']).stem}-{uuid.uuid4().hex[:8]}"): job
                   for job in jobs}
        for future in distributed.as_completed(list(futures)):
            job = futures[future]
            try:
                outcome = future.result()
            except Exception as exc:  # noqa: BLE001 - the task itself catches the object's errors
                outcome = {"ok": False, "seconds": None,
                           "error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
            done(job, outcome)


# ---------------------------------------------------------------------------------------------
# The output folder: lock, journal, atomic installation of each object's folder


def _lock(out: Path):
    """An exclusive lock on OUT for this process (released when it ends, even by SIGKILL)."""
    handle = open(out / ".lock", "a")
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        return handle
    try:
        fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        raise BatchError(f"--out {out}: another batch is running in this folder") from None
    return handle


def read_journal(out) -> dict:
    """The last record of each key in OUT/journal.jsonl (a torn last line is ignored)."""
    records = {}
    path = Path(out) / JOURNAL
    if path.exists():
        for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(record, dict) and isinstance(record.get("key"), str):
                records[record["key"]] = record
    return records


def _end_torn_line(path: Path) -> None:
    """End the journal's last line if a killed run left it torn, so the next record is whole."""
    if path.exists() and path.stat().st_size:
        with open(path, "rb+") as f:
            f.seek(-1, os.SEEK_END)
            if f.read(1) != b"\n":
                f.write(b"\n")


def _fsync_dir(path: Path) -> None:
    with contextlib.suppress(OSError):  # not every platform can open a folder
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _install(tmp: Path, final: Path, trash: Path) -> None:
    """Rename the finished folder `tmp` to `final`, replacing an unrecorded earlier one."""
    final.parent.mkdir(parents=True, exist_ok=True)
    if final.exists():
        os.rename(final, trash)
    os.rename(tmp, final)
    _fsync_dir(final.parent)
    shutil.rmtree(trash, ignore_errors=True)


# ---------------------------------------------------------------------------------------------
# Summary rows


def _grasp_mu_pairs(options: dict) -> list:
    grasps = ["power", "precision"] if options["grasp"] == "both" else [options["grasp"]]
    return [(g, float(m)) for g in grasps for m in options["mu"]]


def _done_values(folder: Path, seconds) -> dict:
    """The summary values of a finished object, from its result.json."""
    doc = json.loads((folder / "result.json").read_text(encoding="utf-8"))
    results = [{"grasp": r["grasp"], "mu": r["mu"], "found": r["found"], "metric": r["quality"]["metric"],
                "quality": r["quality"]["value"], "evaluations": r["stats"]["evaluations"],
                "seconds": r["stats"]["seconds"]} for r in doc["results"]]
    return {"name": doc["object"]["name"], "results": results, "found": all(r["found"] for r in results),
            "evaluations": sum(r["evaluations"] for r in results), "seconds": seconds,
            "report": doc["files"].get("report")}


def _csv_text(rows: list, pairs: list) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    quality_columns = [f"{g}_mu{m:g}" for g, m in pairs]
    writer.writerow(["file", "name", "sha256", "status", "error", "folder", *quality_columns,
                     "evaluations", "seconds"])
    for row in rows:
        values = {(r["grasp"], r["mu"]): r["quality"] for r in row.get("results") or []}
        writer.writerow([row["file"], row.get("name") or "", row.get("sha256") or "", row["status"],
                         row.get("error") or "", row.get("folder") or "",
                         *["" if values.get(p) is None else repr(values[p]) for p in pairs],
                         "" if row.get("evaluations") is None else row["evaluations"],
                         "" if row.get("seconds") is None else f"{row['seconds']:.3f}"])
    return buffer.getvalue()


def _index_html(doc: dict, pairs: list) -> str:
    e = html.escape
    head = "".join(f"<th>{e(g)} mu {m:g}</th>" for g, m in pairs)
    lines = []
    for row in doc["objects"]:
        name = e(row.get("name") or Path(row["file"]).stem)
        target = row.get("report") or (row.get("folder") and "result.json")
        if row.get("folder") and target:
            name = f'<a href="{e(row["folder"] + "/" + target)}">{name}</a>'
        values = {(r["grasp"], r["mu"]): r["quality"] for r in row.get("results") or []}
        cells = "".join(f"<td>{'-' if values.get(p) is None else format(values[p], '.6g')}</td>" for p in pairs)
        status = e(row["status"]) + (f": {e(row['error'])}" if row.get("error") else "")
        seconds = "" if row.get("seconds") is None else f"{row['seconds']:.2f}"
        lines.append(f"<tr><td>{name}</td><td>{status}</td>{cells}<td>{row.get('evaluations') or ''}</td>"
                     f"<td>{seconds}</td><td><code>{e(row['file'])}</code></td></tr>")
    c = doc["counts"]
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>grasp-tool batch</title>"
            "<style>body{font-family:sans-serif}table{border-collapse:collapse}td,th{border:1px solid #ccc;"
            "padding:2px 6px;text-align:left}</style></head><body>\n"
            f"<h1>grasp-tool batch: {len(doc['objects'])} objects</h1>\n"
            f"<p>{c['done']} done, {c['skipped']} skipped (done before), {c['failed']} failed; "
            f"{c['no_grasp']} without a force-closure grasp for some grasp type and mu. Created {e(doc['created'])}.</p>\n"
            f"<table><tr><th>object</th><th>status</th>{head}<th>evaluations</th><th>seconds</th>"
            "<th>file</th></tr>\n" + "\n".join(lines) + "\n</table></body></html>\n")


def summary_text(doc: dict) -> str:
    """A few lines for the terminal."""
    c = doc["counts"]
    lines = [f"{len(doc['objects'])} objects: {c['done']} done, {c['skipped']} skipped, {c['failed']} failed"
             f" ({c['no_grasp']} without a force-closure grasp somewhere) in {doc['seconds']:.1f} s"]
    lines += [f"  failed: {row['error'] if row['file'] in row['error'] else row['file'] + ': ' + row['error']}"
              for row in doc["objects"] if row["status"] == "failed"]
    lines.append(f"summary in {doc['out']}/summary.csv, summary.json and index.html")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# The batch


def batch(paths, out, *, scheduler: str | None = None, workers: int | None = None,
          progress: bool | None = None, **options) -> dict:
    """Run `optimize` on every mesh of `paths` into `out`, skipping what an earlier run finished.

    Args:
        paths: a folder, a list file or a mesh file, or a list of them (see collect_meshes).
        out: the output folder (created): ``objects/NAME-KEY/`` per object (what
            ``grasp-tool optimize --out`` writes), ``summary.csv``, ``summary.json``,
            ``index.html``, ``journal.jsonl``.
        scheduler: None for a local process pool, "local" for a Dask LocalCluster, else the
            address of a Dask scheduler (its workers must see `paths` and `out`).
        workers: processes of the local pool or LocalCluster (default: the usable cores).
        progress: a progress bar on stderr (default: when stderr is a terminal).
        **options: the optimize command's options by their Python names (samples, scale, units,
            contacts, mu, grasp, strategy, seed, budget, threads, max_aperture, min_spacing,
            gws, visuals), with its values and defaults; threads defaults to 1 per object.

    Returns:
        The summary.json document: ``objects`` (one row per mesh: file, name, sha256, key,
        status done / failed / skipped, error, folder, report, results per grasp type and mu,
        evaluations, seconds), ``counts``, ``parameters``, ``seconds``.

    Raises:
        BatchError (a ValueError): a missing source, no meshes, another batch running in `out`,
            --scheduler without dask installed.
        ValueError: a bad option value (naming the option).
    """
    options = _check_options(options)
    if options["threads"] is None:
        options["threads"] = 1  # the pool, not the search, uses the cores
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise ValueError(f"batch: workers must be an integer >= 1, got {workers!r}")
    if scheduler is not None:
        _import_distributed()
    out = Path(out)
    files = collect_meshes(paths, exclude=out)
    for parent in [out, *out.parents]:
        if parent.exists() and not parent.is_dir():
            raise BatchError(f"--out {out}: {parent} is a file, expected a folder")
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    try:
        local = scheduler in (None, "local")
        return _batch(files, out, options, scheduler, (workers or _usable_cores()) if local else None, progress)
    finally:
        lock.close()


def _plan(files, out: Path, options: dict, journal: dict, tmp_root: Path) -> tuple:
    """One summary row per file, and the jobs to run: every file but those the journal records
    as done (with their folder in place), those that cannot be read, and repeats of a mesh."""
    from .results import sha256_file

    rows, jobs, first_of_key = [], [], {}
    for file in files:
        row = {"file": file, "name": Path(file).stem, "sha256": None, "key": None, "status": None,
               "error": None, "folder": None, "report": None, "results": None, "found": None,
               "evaluations": None, "seconds": None, "same_as": None}
        rows.append(row)
        try:
            row["sha256"] = sha256_file(file)
        except OSError as exc:
            row.update(status="failed", error=f"{file}: {exc.strerror or exc}")
            continue
        key = row["key"] = object_key(row["sha256"], options)
        record = journal.get(key)
        if record and record.get("status") == "done" and (out / record["folder"] / "result.json").is_file():
            row.update({k: record.get(k) for k in ("name", "folder", "report", "results", "found",
                                                   "evaluations", "seconds")}, status="skipped")
        elif key in first_of_key:  # the same mesh twice: one run, both rows
            row["same_as"] = first_of_key[key]["file"]
        else:
            safe = re.sub(r"[^A-Za-z0-9._-]+", "_", row["name"]).strip("._") or "object"
            row["folder"] = f"objects/{safe}-{key[:12]}"
            jobs.append({"mesh": file, "key": key, "options": options,
                         "tmp": str(tmp_root / f"{key[:16]}-{uuid.uuid4().hex[:8]}")})
        first_of_key.setdefault(key, row)
    return rows, jobs


def _batch(files, out: Path, options: dict, scheduler, workers: int, progress) -> dict:
    from tqdm import tqdm

    from . import __version__
    from .results import to_json, write_text_atomic

    start = time.perf_counter()
    tmp_root = out / ".tmp"
    shutil.rmtree(tmp_root, ignore_errors=True)  # what killed runs left in flight
    tmp_root.mkdir()
    pairs = _grasp_mu_pairs(options)

    rows, jobs = _plan(files, out, options, read_journal(out), tmp_root)
    bar = tqdm(total=len(rows), initial=len(rows) - len(jobs), unit="object",
               desc="batch", file=sys.stderr, dynamic_ncols=True, leave=False,
               disable=progress is False or not sys.stderr.isatty())
    by_key = {r["key"]: r for r in rows if r["key"] and r["status"] is None and r["same_as"] is None}
    _end_torn_line(out / JOURNAL)
    with open(out / JOURNAL, "a", encoding="utf-8") as log:

        def done(job, outcome):
            row = by_key[job["key"]]
            tmp = Path(job["tmp"])
            if outcome["ok"]:
                try:
                    values = _done_values(tmp, outcome["seconds"])
                    _install(tmp, out / row["folder"], tmp_root / f"old-{uuid.uuid4().hex}")
                    row.update(values, status="done")
                except (OSError, ValueError, KeyError) as exc:
                    outcome = {"ok": False, "error": f"could not install the result: {exc}"}
            if not outcome["ok"]:
                shutil.rmtree(tmp, ignore_errors=True)
                row.update(status="failed", error=outcome["error"], seconds=outcome.get("seconds"), folder=None)
            record = {**row, "finished": _now(), "version": __version__}
            log.write(json.dumps(record, allow_nan=False) + "\n")
            log.flush()
            os.fsync(log.fileno())  # recorded only once the folder is in place
            bar.update(1)

        try:
            if jobs and scheduler is None:
                _run_pool(jobs, workers, done)
            elif jobs:
                _run_dask(jobs, scheduler, workers, done)
        finally:
            bar.close()

    first_of_key = {row["key"]: row for row in rows[::-1] if row["key"]}
    for row in rows:  # the second copies of a mesh share the first's result
        if row["same_as"] is not None:
            first = first_of_key[row["key"]]
            row.update({k: first[k] for k in ("folder", "report", "results", "found", "evaluations")},
                       status="skipped" if first["status"] in ("done", "skipped") else first["status"],
                       error=first["error"])
    counts = {s: sum(r["status"] == s for r in rows) for s in ("done", "skipped", "failed")}
    counts["no_grasp"] = sum(r["status"] != "failed" and r["found"] is False for r in rows)
    doc = {"tool": {"name": "grasp-tool", "version": __version__}, "created": _now(), "out": str(out),
           "scheduler": scheduler or "pool", "workers": workers,
           "parameters": _key_parameters(options) | {"threads": options["threads"]},
           "counts": counts, "seconds": time.perf_counter() - start, "objects": rows}
    write_text_atomic(out / "summary.json", to_json(doc))
    write_text_atomic(out / "summary.csv", _csv_text(rows, pairs))
    write_text_atomic(out / "index.html", _index_html(doc, pairs))
    shutil.rmtree(tmp_root, ignore_errors=True)
    return doc


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
