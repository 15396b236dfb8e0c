"""The `grasp-tool` command: optimize, evaluate, objects.

Exit codes: 0 ok, 1 internal error, 2 bad input or usage, 3 no force-closure grasp found (or,
for `evaluate`, the given grasp is not force closure). Errors print one line on stderr that
names the problem; set GRASP_TOOL_DEBUG=1 to get the traceback of an internal error instead.
Results go to stdout; the progress bar and log lines go to stderr, only when it is a terminal
and --quiet is not given.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import click

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_NO_GRASP = 0, 1, 2, 3
UNITS = ("mm", "cm", "m", "in")
GRASPS = ("power", "precision")
# Version of the GWS definitions written into the outputs: 2 since the L-infinity set includes
# each contact's zero force (issue 21; results of --gws Linf written before are wrong).
GWS_DEFINITION = 2


class InputError(Exception):
    """Bad input found by the command itself (exit code 2)."""


def _library(call, *args, **kwargs):
    """Call the library with the user's input: its ValueError (its documented answer to bad
    arguments) is bad input (exit 2); a ValueError anywhere else is a bug (exit 1)."""
    try:
        return call(*args, **kwargs)
    except ValueError as exc:
        raise InputError(_one_line(exc)) from exc


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


class _Group(click.Group):
    """Maps exceptions to the exit-code policy, with one line on stderr and no traceback."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.UsageError as exc:  # one line instead of click's usage block
            where = exc.ctx.command_path if exc.ctx is not None else "grasp-tool"
            click.echo(f"{where}: error: {_one_line(exc.format_message())} (see {where} --help)", err=True)
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            click.echo(f"grasp-tool: error: {_one_line(exc.format_message())}", err=True)
            sys.exit(exc.exit_code)
        except click.Abort:
            click.echo("grasp-tool: aborted", err=True)
            sys.exit(EXIT_INTERNAL)
        sys.exit(code if isinstance(code, int) else EXIT_OK)

    def invoke(self, ctx):
        from .objects import MeshError
        from .results import OutputExistsError

        try:
            return super().invoke(ctx)
        except (click.exceptions.Exit, click.ClickException, click.Abort):
            raise
        except (InputError, MeshError, OutputExistsError, OSError) as exc:
            # OSError: unreadable inputs, an output folder we may not write.
            click.echo(f"grasp-tool: error: {_one_line(exc)}", err=True)
            ctx.exit(EXIT_INPUT)
        except Exception as exc:  # noqa: BLE001 - the policy: any other failure is ours
            if os.environ.get("GRASP_TOOL_DEBUG"):
                raise
            click.echo(f"grasp-tool: internal error: {type(exc).__name__}: {_one_line(exc)} "
                       "(set GRASP_TOOL_DEBUG=1 for a traceback)", err=True)
            ctx.exit(EXIT_INTERNAL)


def _version() -> str:
    from . import __version__

    return __version__


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(version=_version(), prog_name="grasp-tool", message="%(prog)s %(version)s")
def main():
    """Optimal force-closure grasps for robotic grippers, and target-grasp visuals."""


# ---------------------------------------------------------------------------------------------
# Option types


class MuList(click.ParamType):
    """Friction coefficients: "0.5", "0.3,0.5", or (from a config file) a number or a list."""

    name = "MU[,MU...]"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        items = value if isinstance(value, list) else str(value).split(",") if isinstance(value, str) else [value]
        try:
            mus = tuple(float(v) for v in items if str(v).strip() != "")
        except (TypeError, ValueError):
            self.fail(f"expected numbers separated by commas, got {value!r}", param, ctx)
        if not mus:
            self.fail(f"expected at least one friction coefficient, got {value!r}", param, ctx)
        bad = [m for m in mus if not (m >= 0.0 and m < float("inf"))]
        if bad:
            self.fail(f"expected friction coefficients >= 0, got {bad[0]!r}", param, ctx)
        return tuple(dict.fromkeys(mus))


class Budget(click.ParamType):
    """A search budget: "5000" (evaluations) or "2s" / "1.5s" (wall-clock seconds)."""

    name = "N|SECONDSs"

    def convert(self, value, param, ctx):
        if isinstance(value, dict):
            return value
        text = str(value).strip().lower()
        try:
            if text.endswith("s"):
                seconds = float(text[:-1])
                if seconds > 0.0 and seconds < float("inf"):
                    return {"seconds": seconds}
            else:
                evaluations = int(text)
                if evaluations > 0:
                    return {"evaluations": evaluations}
        except ValueError:
            pass
        self.fail(f"expected a positive number of evaluations (5000) or seconds (2s), got {value!r}",
                  param, ctx)


class Wrench(click.ParamType):
    """Six comma-separated numbers: force (N) then torque (N m)."""

    name = "wrench"

    def convert(self, value, param, ctx):
        import numpy as np

        if isinstance(value, (list, tuple)):
            parts = list(value)
        else:
            parts = [p for p in str(value).replace(" ", "").split(",") if p]
        try:
            w = np.array([float(p) for p in parts], dtype=float)
        except (TypeError, ValueError):
            self.fail(f"expected six numbers FX,FY,FZ,TX,TY,TZ, got {value!r}", param, ctx)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            self.fail(f"expected six finite numbers FX,FY,FZ,TX,TY,TZ, got {value!r}", param, ctx)
        return w


def _load_config(ctx, param, path):
    """--config FILE.toml: its keys become the defaults, so command-line options override them."""
    if path is None:
        return None
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.9/3.10
        import tomli as tomllib
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise click.BadParameter(f"{path}: not valid TOML ({_one_line(exc)})", ctx, param)
    data = data.get(ctx.command.name, data) if isinstance(data.get(ctx.command.name), dict) else data
    # Keys are the long option names (--max-aperture: max-aperture or max_aperture).
    names = {}
    for p in ctx.command.params:
        if isinstance(p, click.Option) and p.name != "config":
            for opt in p.opts:
                if opt.startswith("--"):
                    names[opt[2:].replace("-", "_")] = p.name
    values = {}
    for key, value in data.items():
        name = names.get(key.replace("-", "_"))
        if name is None or isinstance(value, dict):
            raise click.BadParameter(
                f"{path}: unknown key {key!r} (expected one of {', '.join(sorted(n.replace('_', '-') for n in names))})",
                ctx, param)
        values[name] = value
    ctx.default_map = {**(ctx.default_map or {}), **values}
    return path


def _object_options(f):
    f = click.option("--units", type=click.Choice(UNITS), default=None,
                     help="Unit of the mesh file's coordinates (converted to metres).")(f)
    f = click.option("--scale", type=click.FloatRange(min=0.0, min_open=True), default=None,
                     help="Scale factor from the mesh file's coordinates to metres.")(f)
    f = click.option("--samples", type=click.IntRange(min=10), default=2000, show_default=True,
                     help="Surface sample size (candidate contact points).")(f)
    f = click.option("--object", "object_name", metavar="NAME", default=None,
                     help="A built-in object (see `grasp-tool objects`).")(f)
    f = click.option("--mesh", type=click.Path(exists=True, dir_okay=False), default=None,
                     help="A mesh file (any format assimp reads).")(f)
    return f


def _format_option(f):
    return click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text",
                        show_default=True, help="How results are printed on stdout.")(f)


# ---------------------------------------------------------------------------------------------
# Helpers shared by the commands


class _Log:
    """Log lines and a progress bar on stderr, only for a terminal and without --quiet."""

    def __init__(self, quiet: bool):
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar = None

    def __call__(self, message: str) -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            from tqdm import tqdm

            tqdm.write(f"[grasp-tool] {message}", file=sys.stderr)
        else:
            click.echo(f"[grasp-tool] {message}", err=True)

    def progress(self, total: int, desc: str):
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=desc, unit="step", file=sys.stderr, disable=not self.enabled,
                        leave=False, dynamic_ncols=True)
        return self.bar

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _check_object_options(mesh, object_name, scale, units) -> None:
    from . import builtin_objects

    if (mesh is None) == (object_name is None):
        raise click.UsageError("give exactly one of --mesh FILE and --object NAME")
    if scale is not None and units is not None:
        raise click.UsageError("give at most one of --scale and --units")
    if object_name is not None:
        if scale is not None or units is not None:
            raise click.UsageError("--scale and --units apply to --mesh files, not built-in objects")
        names = list(builtin_objects())
        if object_name not in names:
            raise click.BadParameter(f"unknown built-in object {object_name!r} (expected one of "
                                     f"{', '.join(names)})", param_hint="'--object'")


def _load_object(mesh, object_name, scale, units, samples, seed):
    """The object from --mesh or --object, and the `object` section of the result."""
    from . import load_object
    from .results import object_entry

    _check_object_options(mesh, object_name, scale, units)
    if object_name is not None:
        obj = _library(load_object, object_name, samples=samples, seed=seed)
        return obj, object_entry(obj, name=object_name)
    obj = _library(load_object, mesh, scale=scale, units=units, samples=samples, seed=seed)
    return obj, object_entry(obj, name=Path(mesh).stem, file=mesh, scale=scale, units=units)


def _mu_label(mu: float) -> str:
    return f"{mu:g}"


def _jacobian(points, center, rho) -> dict:
    """Grasp-matrix measures of the point-finger hand (docs/conventions.md)."""
    from . import ellipsoids
    from .results import number, vector

    e = ellipsoids(points, center=center, torque_scale=rho)
    return {
        "singular_values": vector(e.singular_values),
        "min_singular_value": number(e.min_singular_value),
        "volume": number(e.wrench_volume),
        "isotropy": number(e.isotropy),
        "rank": int(e.rank),
    }


# ---------------------------------------------------------------------------------------------
# grasp-tool objects


@main.command()
@_format_option
def objects(fmt):
    """List the built-in objects (usable with --object NAME)."""
    from . import builtin_objects
    from . import objects as objects_module

    names = list(builtin_objects())
    info = {}
    if hasattr(objects_module, "builtin_object_info"):  # descriptions and default masses
        info = {d["name"]: d for d in objects_module.builtin_object_info()}
    rows = [{"name": n, **{k: v for k, v in info.get(n, {}).items() if k != "name"}} for n in names]
    if fmt == "json":
        click.echo(json.dumps({"objects": rows}, indent=2))
    else:
        width = max((len(n) for n in names), default=0)
        for row in rows:
            click.echo(f"{row['name']:<{width}}  {row.get('description', '')}".rstrip())


# ---------------------------------------------------------------------------------------------
# grasp-tool optimize


@main.command()
@click.option("--config", type=click.Path(exists=True, dir_okay=False), callback=_load_config,
              is_eager=True, expose_value=False,
              help="A TOML file whose keys are this command's options (command line wins).")
@_object_options
@click.option("--contacts", type=click.IntRange(2, 6), default=3, show_default=True,
              help="Number of contacts (fingers).")
@click.option("--mu", type=MuList(), default="0.5", show_default=True,
              help="Friction coefficient(s), comma-separated: each is solved.")
@click.option("--grasp", type=click.Choice(["power", "precision", "both"]), default="power",
              show_default=True, help="Grasp type: power (max epsilon), precision (min radius), both.")
@click.option("--strategy", type=click.Choice(["default", "paper"]), default="default",
              show_default=True, help="Search strategy: ours, or the paper's genetic algorithm.")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed (samples and search).")
@click.option("--budget", type=Budget(), default=None,
              help="Search budget: evaluations (5000) or seconds (2s). Default: the strategy's.")
@click.option("--threads", type=click.IntRange(min=1), default=None, help="Threads (default: all cores).")
@click.option("--max-aperture", type=click.FloatRange(min=0.0, min_open=True), default=None,
              help="Largest distance between two contacts, in metres (gripper opening).")
@click.option("--min-spacing", type=click.FloatRange(min=0.0), default=None,
              help="Smallest distance between two contacts, in metres (finger width).")
@click.option("--gws", type=click.Choice(["L1", "Linf"]), default="L1", show_default=True,
              help="Grasp wrench space: L1 (sum of contact forces bounded) or Linf (each bounded).")
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Output folder (default: a new folder grasp-results/NAME-TIMESTAMP).")
@click.option("--visuals/--no-visuals", default=True, show_default=True,
              help="Write PNG, GLB and HTML visuals besides result.json.")
@_format_option
@click.option("--force", is_flag=True, help="Replace files already in the output folder.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar or log lines on stderr.")
def optimize(mesh, object_name, samples, scale, units, contacts, mu, grasp, strategy, seed, budget,
             threads, max_aperture, min_spacing, gws, out, visuals, fmt, force, quiet):
    """Search the optimal force-closure grasp of an object, per grasp type and friction."""
    from . import results as R

    log = _Log(quiet)
    grasps = list(GRASPS) if grasp == "both" else [grasp]
    name = object_name or Path(mesh or "object").stem
    out_dir = Path(out) if out is not None else _fresh_folder(name)
    _check_object_options(mesh, object_name, scale, units)
    # Fails before any work when files would clash.
    R.check_output(out_dir, _planned_files(name, grasps, mu, visuals), force)

    log(f"loading {mesh or object_name}")
    obj, obj_entry = _load_object(mesh, object_name, scale, units, samples, seed)
    for warning in obj_entry["warnings"]:
        log(f"warning: {warning}")
    rho = float(obj.radius)
    obj_entry["torque_scale"] = rho
    constraints = {key: value for key, value in
                   (("max_aperture", max_aperture), ("min_spacing", min_spacing)) if value is not None}

    entries, found_all = [], True
    for g in grasps:
        for m in mu:
            log(f"searching the {g} grasp, mu {_mu_label(m)}")
            res = _search(obj, log, contacts=contacts, mu=m, grasp=g, strategy=strategy, seed=seed,
                          budget=budget, threads=threads, constraints=constraints or None, gws=gws)
            entry = _entry(obj, res, g, m, rho)
            found_all &= entry["found"]
            entries.append(entry)

    parameters = {
        "contacts": contacts, "mu": list(mu), "grasp": grasps, "strategy": strategy, "seed": seed,
        "budget": budget, "threads": threads, "gws": gws, "gws_definition": GWS_DEFINITION,
        "samples": samples,
        "cone_edges": 8, "f_max": 1.0, "torque_scale": rho,  # the library's defaults
        "constraints": {"max_aperture": max_aperture, "min_spacing": min_spacing},
    }
    files = {"result": "result.json", "report": None, "viewer": None}
    doc = R.document(object_=obj_entry, parameters=parameters, results=entries, files=files,
                     version=_version())
    if visuals:
        from .visuals import write_visuals

        log("rendering visuals")
        write_visuals(out_dir, obj, doc, _scene_names(name, grasps, mu))
    R.validate(doc)
    R.write_text_atomic(out_dir / "result.json", R.to_json(doc))
    log(f"wrote {out_dir}")
    if fmt == "json":
        click.echo(R.to_json(doc), nl=False)
    else:
        click.echo(_table(doc, out_dir))
    if not found_all:
        click.echo("grasp-tool: no force-closure grasp found for "
                   + ", ".join(f"{e['grasp']} mu {_mu_label(e['mu'])}" for e in entries if not e["found"]),
                   err=True)
        raise click.exceptions.Exit(EXIT_NO_GRASP)


def _fresh_folder(name: str) -> Path:
    import datetime as dt

    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path("grasp-results") / f"{name}-{stamp}"
    folder, k = base, 1
    while folder.exists():
        k += 1
        folder = Path(f"{base}-{k}")
    return folder


def _scene_names(name, grasps, mus) -> dict:
    """File stems per (grasp, mu): NAME_GRASP_muMU, NAME reduced to [A-Za-z0-9._-]."""
    import re

    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "object"
    return {(g, m): f"{safe}_{g}_mu{_mu_label(m)}" for g in grasps for m in mus}


def _planned_files(name, grasps, mus, visuals) -> list[str]:
    from .visuals import DEFAULT_VIEWS

    files = ["result.json"]
    if visuals:
        files += ["report.html", "viewer.html"]
        for stem in _scene_names(name, grasps, mus).values():
            files += [f"images/{stem}_{v}.png" for v in DEFAULT_VIEWS] + [f"scenes/{stem}.glb"]
    return files


def _search(obj, log, **kwargs):
    """One call of grasp_tool.optimize with a progress bar on stderr."""
    from . import optimize as api_optimize

    bar = log.progress(total=100, desc=f"{kwargs['grasp']} mu {_mu_label(kwargs['mu'])}")
    state = {"last": 0}

    def progress(done, total):  # units are the strategy's (evaluations, generations, ms)
        fraction = done / max(total, 1)
        n = int(round(100 * min(max(fraction, 0.0), 1.0)))
        if n > state["last"]:
            bar.update(n - state["last"])
            state["last"] = n
        return True  # go on (False would cancel the search)

    try:
        return _library(api_optimize, obj, progress=progress, **kwargs)
    finally:
        log.close()


def _entry(obj, res, grasp, mu, rho) -> dict:
    """One element of `results` in result.json from an optimize() result."""
    from . import results as R

    best = getattr(res, "best", None)
    found = best is not None and bool(getattr(best, "force_closure", False))
    entry = {
        "grasp": grasp, "mu": float(mu), "found": found,
        "quality": R.quality(grasp, getattr(best, "quality", None) if found else None, found),
        "measures": R.measures(best) if found else None,
        "contacts": [], "jacobian": None,
        "ggl": R.ggl_rows(getattr(res, "ggl", None), top=10),
        "stats": R.stats(getattr(res, "stats", {})),
        "history": [R.number(q) for q in (getattr(res, "history", None) if getattr(res, "history", None) is not None else [])],
        "visuals": {"images": [], "glb": None},
    }
    if found:
        entry["contacts"] = R.contacts(best.points, best.normals, best.forces, best.indices)
        entry["jacobian"] = _jacobian(best.points, obj.center_of_mass, rho)
    return entry


def _table(doc: dict, out_dir: Path) -> str:
    o = doc["object"]
    lines = [f"object   {o['name']}{' (built-in)' if o['builtin'] else ''}: {o['vertices']} vertices, "
             f"radius {o['radius']:.4g} m, {o.get('samples', '?')} samples",
             f"search   {doc['parameters']['strategy']} strategy, {doc['parameters']['contacts']} contacts, "
             f"seed {doc['parameters']['seed']}", ""]
    head = f"{'grasp':<10} {'mu':>5}  {'metric':<10} {'quality':>12}  {'FC':<3} {'evaluations':>11} {'FC found':>9} {'seconds':>8}"
    lines += [head, "-" * len(head)]
    for e in doc["results"]:
        q = e["quality"]
        value = "-" if q["value"] is None else f"{q['value']:.6g}"
        s = e["stats"]
        lines.append(f"{e['grasp']:<10} {e['mu']:>5g}  {q['metric']:<10} {value:>12}  "
                     f"{'yes' if e['found'] else 'no':<3} {s['evaluations']:>11} {s['force_closure']:>9} "
                     f"{(s['seconds'] or 0.0):>8.3f}")
    for e in doc["results"]:
        if not e["found"]:
            continue
        lines += ["", f"{e['grasp']} grasp, mu {e['mu']:g}: contacts (object frame, m; inward normal; force N)"]
        for i, c in enumerate(e["contacts"]):
            p, n, f = c["position"], c["normal"], c["force"]
            lines.append(f"  {i + 1}  p ({p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f})  n ({n[0]:+.3f}, {n[1]:+.3f}, "
                         f"{n[2]:+.3f})  f ({f[0]:+.3f}, {f[1]:+.3f}, {f[2]:+.3f})")
    lines += ["", f"results in {out_dir}/"]
    return "\n".join(lines)



# ---------------------------------------------------------------------------------------------
# grasp-tool evaluate

GRASP_FORMAT = "grasp-tool-grasp"


@main.command()
@_object_options
@click.option("--grasp-file", type=click.Path(exists=True, dir_okay=False), required=True,
              help="The grasp: a grasp file (see docs/cli.md) or a result.json of `optimize`.")
@click.option("--mu", type=click.FloatRange(min=0.0), default=None,
              help="Friction coefficient (default: the grasp file's, else 0.5).")
@click.option("--grasp", type=click.Choice(GRASPS), default=None,
              help="Grasp type the value is computed for (default: the target's, else power); "
                   "with a result.json, which of its results to take.")
@click.option("--target", type=float, default=None,
              help="Optimal quality to compare with (default: the grasp file's target).")
@click.option("--cone-edges", type=click.IntRange(min=3), default=8, show_default=True,
              help="Edges of the linearised friction cones.")
@click.option("--gws", type=click.Choice(["L1", "Linf"]), default="L1", show_default=True,
              help="Grasp wrench space: L1 (sum of contact forces bounded) or Linf (each bounded).")
@click.option("--load", type=Wrench(), default=None, metavar="FX,FY,FZ,TX,TY,TZ",
              help="External wrench on the object to resist (N, N m about the centre of mass, "
                   "object frame): condition 2.")
@click.option("--mass", type=click.FloatRange(min=0.0), default=None,
              help="Object mass in kg: its weight (-z, 9.81 m/s^2, at the centre of mass) is "
                   "added to the external load.")
@click.option("--load-gws", type=click.Choice(["L1", "Linf"]), default=None,
              help="GWS condition 2 is judged on (default: --gws). L1: all fingers together "
                   "push with one f_max; Linf: each finger up to f_max (can these fingers hold "
                   "this load).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the surface sample.")
@_format_option
def evaluate(mesh, object_name, samples, scale, units, grasp_file, mu, grasp, target, cone_edges, gws,
             load, mass, load_gws, seed, fmt):
    """Score a given grasp (contacts, optional measured forces) with every measure."""
    import numpy as np

    from . import grasp_quality, gravity_wrench
    from . import results as R

    if load_gws is not None and load is None and mass is None:
        raise click.UsageError("--load-gws: expected --load or --mass with it (it chooses the "
                               "GWS of condition 2), got neither")
    spec = _read_grasp_file(grasp_file, grasp, mu)
    grasp = grasp or spec["grasp"] or "power"
    mu = mu if mu is not None else spec["mu"] if spec["mu"] is not None else 0.5
    target = target if target is not None else spec["target"]
    obj, obj_entry = _load_object(mesh, object_name, scale, units, samples, seed)
    points = spec["points"]
    normals = spec["normals"]
    if normals is None:
        normals = _surface_normals(obj, points)
    center, rho = np.asarray(obj.center_of_mass, float), float(obj.radius)
    external = None  # the load in the library's convention [f; tau / rho]
    if load is not None or mass is not None:
        external = np.zeros(6)
        if load is not None:
            external += np.concatenate([load[:3], load[3:] / rho])
        if mass is not None:
            external += np.asarray(_library(gravity_wrench, mass, point=center, center=center,
                                            torque_scale=rho), float)
    q = _library(grasp_quality, points, normals, mu=mu, cone_edges=cone_edges, forces=spec["forces"],
                 torque_scale=rho, center=center, gws=gws, external_wrench=external,
                 load_gws=load_gws)
    fc = bool(q.force_closure)
    value = _value(grasp, q, target) if fc else None
    measures = {
        "force_closure": fc,
        "epsilon": R.number(q.epsilon),
        "precision": R.number(q.precision),
        "volume": R.number(q.volume),
        "rank": int(q.rank),
        "slipping": [bool(x) for x in np.asarray(getattr(q, "slipping", []) if getattr(q, "slipping", None) is not None else []).ravel()],
        "weakest_direction": R.vector(q.weakest_direction) if getattr(q, "weakest_direction", None) is not None else None,
        "external_ok": None if external is None else bool(q.external_ok),
        "external_margin": None if external is None else R.number(q.external_margin),
    }
    doc = {
        "object": obj_entry, "grasp_file": str(grasp_file), "grasp": grasp, "mu": float(mu),
        "cone_edges": cone_edges, "gws": gws, "gws_definition": GWS_DEFINITION, "torque_scale": rho,
        "external_load": None if external is None else {
            "force": R.vector(external[:3]), "torque": R.vector(external[3:] * rho),
            "gws": load_gws or gws},
        "contacts": R.contacts(points, normals, spec["forces"]),
        "normals_from_mesh": spec["normals"] is None,
        "measures": measures, "jacobian": _jacobian(points, center, rho),
        "target": None if target is None else {"grasp": grasp, "quality": float(target)},
        "value": value,
    }
    if fmt == "json":
        click.echo(json.dumps(doc, indent=2, allow_nan=False))
    else:
        click.echo(_evaluate_table(doc))
    if not fc:
        click.echo("grasp-tool: the grasp is not force closure", err=True)
        raise click.exceptions.Exit(EXIT_NO_GRASP)
    if external is not None and not measures["external_ok"]:
        click.echo("grasp-tool: the grasp cannot resist the external load (condition 2)", err=True)
        raise click.exceptions.Exit(EXIT_NO_GRASP)


def _value(grasp, q, target):
    """The value function of docs/conventions.md: power Q_op / Q_opt, precision Q_opt / Q_op."""
    if target is None:
        return None
    if grasp == "power":
        return float(q.epsilon) / float(target)
    return float(target) / float(q.precision)


def _read_grasp_file(path, grasp, mu) -> dict:
    """Contacts (n x 3 positions; normals or None; forces or None), mu, grasp type, target."""
    import numpy as np

    from .results import SCHEMA_ID

    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"--grasp-file {path}: not valid JSON ({_one_line(exc)})")
    if not isinstance(data, dict):
        raise InputError(f"--grasp-file {path}: expected a JSON object, got {type(data).__name__}")
    out = {"grasp": None, "mu": None, "target": None}
    if data.get("schema") == SCHEMA_ID:  # a result.json of `optimize`: take one of its grasps
        rows = [r for r in data.get("results", []) if r.get("found")
                and (grasp is None or r["grasp"] == grasp) and (mu is None or r["mu"] == mu)]
        if not rows:
            raise InputError(f"--grasp-file {path}: no force-closure result"
                             + (f" for grasp {grasp}" if grasp else "") + (f" at mu {mu:g}" if mu is not None else ""))
        row = rows[0]
        contacts = row["contacts"]
        out.update(grasp=row["grasp"], mu=row["mu"], target=row["quality"]["value"])
    else:
        fmt, version = data.get("format"), data.get("version")
        if fmt not in (None, GRASP_FORMAT) or version not in (None, 1):
            raise InputError(f"--grasp-file {path}: expected format {GRASP_FORMAT!r} version 1, "
                             f"got {fmt!r} version {version!r}")
        contacts = data.get("contacts")
        t = data.get("target")
        if t is not None:
            if not isinstance(t, dict) or not isinstance(t.get("quality"), (int, float)) \
                    or t.get("grasp", "power") not in GRASPS:
                raise InputError(f"--grasp-file {path}: target: expected {{\"grasp\": \"power\"|"
                                 f"\"precision\", \"quality\": number}}, got {t!r}")
            out.update(grasp=t.get("grasp", "power"), target=float(t["quality"]))
        if data.get("mu") is not None:
            if not isinstance(data["mu"], (int, float)) or data["mu"] < 0:
                raise InputError(f"--grasp-file {path}: mu: expected a number >= 0, got {data['mu']!r}")
            out["mu"] = float(data["mu"])
    if not isinstance(contacts, list) or not (2 <= len(contacts) <= 16):
        raise InputError(f"--grasp-file {path}: contacts: expected a list of 2 to 16 contacts, got {contacts!r:.60}")

    def column(key, width):
        have = [isinstance(c, dict) and c.get(key) is not None for c in contacts]
        if not any(have):
            return None
        if not all(have):
            raise InputError(f"--grasp-file {path}: contacts: {key!r} given for some contacts but not all")
        try:
            values = [np.asarray(c[key], dtype=float) for c in contacts]
        except (TypeError, ValueError):
            raise InputError(f"--grasp-file {path}: contacts: {key!r} must hold numbers")
        shapes = {v.shape for v in values}
        allowed = {(width,)} | ({()} if key == "force" else set())
        if len(shapes) != 1 or not shapes <= allowed:
            raise InputError(f"--grasp-file {path}: contacts: {key!r} expected "
                             + ("a number or 3 numbers" if key == "force" else f"{width} numbers")
                             + f" per contact (the same for all), got shapes {sorted(shapes)}")
        a = np.stack(values)
        if not np.all(np.isfinite(a)):
            raise InputError(f"--grasp-file {path}: contacts: {key!r} has a value that is not finite")
        return a

    out["points"] = column("position", 3)
    if out["points"] is None:
        raise InputError(f"--grasp-file {path}: contacts: every contact needs a \"position\" [x, y, z]")
    normals = column("normal", 3)
    if normals is not None:
        # Hand-written files round their numbers: accept unit normals to 1%, then normalise.
        length = np.linalg.norm(normals, axis=1)
        bad = np.nonzero(np.abs(length - 1.0) > 1e-2)[0]
        if len(bad):
            raise InputError(f"--grasp-file {path}: contact {bad[0] + 1}: 'normal' expected a unit "
                             f"vector, got length {length[bad[0]]:.6g}")
        normals = normals / length[:, None]
    out["normals"] = normals
    out["forces"] = column("force", 3)
    return out


def _surface_normals(obj, points):
    """Inward normals at given surface points: the area-weighted normal of the mesh vertex
    nearest each point, oriented like the nearest surface sample (which is inward)."""
    import numpy as np

    v = np.asarray(obj.vertices, float)
    f = np.asarray(obj.faces, np.int64)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = 2 x area
    vn = np.zeros_like(v)
    for k in range(3):
        np.add.at(vn, f[:, k], fn)
    sp, sn = np.asarray(obj.samples.points, float), np.asarray(obj.samples.normals, float)
    normals = []
    for p in points:
        n = vn[np.argmin(np.sum((v - p) ** 2, axis=1))]
        n = n / (np.linalg.norm(n) or 1.0)
        if n @ sn[np.argmin(np.sum((sp - p) ** 2, axis=1))] < 0:
            n = -n
        normals.append(n)
    return np.array(normals)


def _evaluate_table(doc) -> str:
    m, j = doc["measures"], doc["jacobian"]

    def f(x, spec=".6g"):
        return "-" if x is None else format(x, spec)

    lines = [f"object   {doc['object']['name']}, torque scale {doc['torque_scale']:.4g} m",
             f"grasp    {len(doc['contacts'])} contacts, mu {doc['mu']:g}, {doc['cone_edges']} cone edges"
             + (" (normals from the mesh)" if doc["normals_from_mesh"] else ""), "",
             f"force closure        {'yes' if m['force_closure'] else 'no'}",
             f"epsilon (power)      {f(m['epsilon'])}",
             f"precision radius     {f(m['precision'])}",
             f"GWS volume           {f(m['volume'])}",
             f"GWS rank             {m['rank']}"]
    if doc["external_load"] is not None:
        ld = doc["external_load"]
        lines.append(f"external load        force ({', '.join(f(x, '.4g') for x in ld['force'])}) N, "
                     f"torque ({', '.join(f(x, '.4g') for x in ld['torque'])}) N m: "
                     + ("resisted" if m["external_ok"] else "NOT resisted")
                     + ("" if m["external_margin"] is None else f", margin {f(m['external_margin'])}"))
    if m["slipping"]:
        lines.append(f"slipping contacts    {', '.join(str(i + 1) for i, s in enumerate(m['slipping']) if s) or 'none'}")
    if m["weakest_direction"]:
        lines.append(f"weakest direction    ({', '.join(f(x, '+.3f') for x in m['weakest_direction'])})")
    lines += [f"grasp matrix         singular values {', '.join(f(x, '.4g') for x in j['singular_values'])}",
              f"                     min {f(j['min_singular_value'], '.4g')}, volume {f(j['volume'], '.4g')}, "
              f"isotropy {f(j['isotropy'], '.4g')}"]
    if doc["target"] is not None:
        t = doc["target"]
        lines.append(f"{'value (' + t['grasp'] + ')':<21}{f(doc['value'], '.4f')} against the target {t['quality']:.6g}"
                     + (" (1 = the optimum, > 1 beats it)" if doc["value"] is not None else ""))
    return "\n".join(lines)


if __name__ == "__main__":
    main()
