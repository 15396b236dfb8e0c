"""The `grasp-tool` command: optimize, evaluate, objects, assist.

Exit codes: 0 ok, 1 internal error, 2 bad input or usage, 3 no force-closure grasp found (or,
for `evaluate`, the given grasp is not force closure), 130 interrupted (Ctrl-C). Errors print
one line `grasp-tool: error: ...` on stderr that names the problem; set GRASP_TOOL_DEBUG=1 to
get the traceback of an internal error instead.
Results go to stdout; the progress bar and log lines go to stderr, only when it is a terminal
and --quiet is not given.
"""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import click

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_NO_GRASP = 0, 1, 2, 3
EXIT_INTERRUPTED = 130  # 128 + SIGINT, what shells report for Ctrl-C
PREFIX = "grasp-tool: error:"
UNITS = ("mm", "cm", "m", "in")
GRASPS = ("power", "precision")
# The library's bounds (quality.MAX_THREADS / MAX_CONE_EDGES), here so that `--help` loads no
# compiled module. Samples: a search takes about 3.3 KiB per sample (688 MiB at 200000,
# docs/reliability.md), so 10^6 (about 3.3 GB) is the most a command accepts; the library's
# own bound (10^7, objects.MAX_SAMPLES) is that of the sample alone.
MAX_SAMPLES, MAX_THREADS, MAX_CONE_EDGES = 1_000_000, 1024, 1024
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


def _error(message: str) -> None:
    """The one error line on stderr."""
    click.echo(f"{PREFIX} {message}", err=True)


def _warn(message: str) -> None:
    click.echo(f"grasp-tool: warning: {message}", err=True)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


class _Group(click.Group):
    """Maps exceptions to the exit-code policy, with one line on stderr and no traceback."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        if not (sys.argv[1:] if args is None else list(args)) and not os.environ.get(
                complete_var or "_GRASP_TOOL_COMPLETE"):
            args = ["--help"]  # bare `grasp-tool`: the help, as `grasp-tool --help` prints it
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.UsageError as exc:  # one line instead of click's usage block
            where = exc.ctx.command_path if exc.ctx is not None else "grasp-tool"
            _error(f"{_one_line(exc.format_message())} (see {where} --help)")
            sys.exit(exc.exit_code)
        except click.ClickException as exc:
            _error(_one_line(exc.format_message()))
            sys.exit(exc.exit_code)
        except click.Abort:  # click's answer to KeyboardInterrupt: Ctrl-C
            _error("interrupted; nothing was written")
            sys.exit(EXIT_INTERRUPTED)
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
            _error(_one_line(exc))
            ctx.exit(EXIT_INPUT)
        except Exception as exc:  # noqa: BLE001 - the policy: any other failure is ours
            if os.environ.get("GRASP_TOOL_DEBUG"):
                raise
            _error(f"internal error: {type(exc).__name__}: {_one_line(exc)} "
                   "(set GRASP_TOOL_DEBUG=1 for a traceback)")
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


class FiniteFloat(click.FloatRange):
    """click.FloatRange that also refuses NaN and infinity (every range test is false for NaN,
    so click's own type lets `--scale nan` through to the library)."""

    def convert(self, value, param, ctx):
        v = super().convert(value, param, ctx)
        if not math.isfinite(v):
            self.fail(f"expected a finite number, got {value!r}", param, ctx)
        return v


#: Seeds are unsigned 64-bit integers in the library.
SEED = click.IntRange(0, 2**64 - 1)


class MuList(click.ParamType):
    """Friction coefficients: "0.5", "0.3,0.5", or (from a config file) a number or a list."""

    name = "MU[,MU...]"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        items = value if isinstance(value, list) else str(value).split(",") if isinstance(value, str) else [value]
        if any(str(v).strip() == "" for v in items) and items != [""]:
            self.fail(f"expected numbers separated by commas, got an empty item in {value!r}", param, ctx)
        items = [v for v in items if str(v).strip() != ""]
        try:
            mus = tuple(float(v) for v in items)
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

    name = "budget"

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
                if 0 < evaluations < 2**63:  # the library's counter is int64
                    return {"evaluations": evaluations}
        except ValueError:
            pass
        self.fail(f"expected a positive number of evaluations (5000) or seconds (2s), got {value!r}",
                  param, ctx)


class FMax(click.ParamType):
    """The largest normal force per finger (N): "10" for every grasp type, or one per type,
    "power=10,precision=2" (a type not named keeps the default). Gives {"power": F, "precision": F}."""

    name = "f_max"

    def convert(self, value, param, ctx):
        from .quality import DEFAULT_F_MAX

        items = value if isinstance(value, dict) else str(value)
        out = dict.fromkeys(GRASPS, DEFAULT_F_MAX)
        try:
            if isinstance(items, dict):
                pairs = list(items.items())
            elif "=" in items:
                pairs = [tuple(p.split("=", 1)) for p in items.split(",")]
            else:
                pairs = [(g, items) for g in GRASPS]
            for key, number in pairs:
                key = str(key).strip()
                if key not in GRASPS:
                    self.fail(f"expected power=N and/or precision=N, got the key {key!r} in {value!r}",
                              param, ctx)
                f = float(number)
                if not (f > 0.0 and f < float("inf")):
                    raise ValueError
                out[key] = f
        except (TypeError, ValueError):
            self.fail(f"expected a force > 0 in newtons (10) or one per grasp type "
                      f"(power=10,precision=2), got {value!r}", param, ctx)
        return out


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
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, RecursionError) as exc:
        why = "nested too deeply" if isinstance(exc, RecursionError) else _one_line(exc)
        raise click.BadParameter(f"{path}: not valid TOML ({why})", ctx, param) from None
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
        if name is None or (isinstance(value, dict) and name != "f_max"):
            raise click.BadParameter(
                f"{path}: unknown key {key!r} (expected one of {', '.join(sorted(n.replace('_', '-') for n in names))})",
                ctx, param)
        values[name] = value
    ctx.default_map = {**(ctx.default_map or {}), **values}
    return path


def _mesh_options(f):
    """How a mesh is read and sampled (optimize, evaluate, batch)."""
    f = click.option("--units", type=click.Choice(UNITS), default=None,
                     help="Unit of the mesh file's coordinates (converted to metres).")(f)
    f = click.option("--scale", type=FiniteFloat(min=0.0, min_open=True), default=None,
                     help="Scale factor from the mesh file's coordinates to metres.")(f)
    f = click.option("--samples", type=click.IntRange(10, MAX_SAMPLES), default=2000, show_default=True,
                     help="Surface sample size (candidate contact points).")(f)
    return f


def _object_options(f):
    f = _mesh_options(f)
    f = click.option("--object", "object_name", metavar="NAME", default=None,
                     help="A built-in object (see `grasp-tool objects`).")(f)
    f = click.option("--mesh", type=click.Path(exists=True, dir_okay=False), default=None,
                     help="A mesh file (any format assimp reads).")(f)
    return f


def _load_options(f):
    """--load and --mass: the external load a grasp must resist (condition 2)."""
    f = click.option("--mass", type=FiniteFloat(min=0.0), default=None,
                     help="Object mass in kg: its weight (-z, 9.81 m/s^2, at the centre of mass) is "
                          "added to the load the grasp must resist.")(f)
    return click.option("--load", type=Wrench(), default=None, metavar="FX,FY,FZ,TX,TY,TZ",
                        help="External wrench on the object the grasp must resist (N, N m about the "
                             "centre of mass, object frame): condition 2.")(f)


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


def _load_object(mesh, object_name, scale, units, samples, seed, threads=None):
    """The object from --mesh or --object, and the `object` section of the result."""
    from . import load_object
    from .results import object_entry

    _check_object_options(mesh, object_name, scale, units)
    if object_name is not None:
        obj = _library(load_object, object_name, samples=samples, seed=seed, threads=threads)
        return obj, object_entry(obj, name=object_name)
    obj = _library(load_object, mesh, scale=scale, units=units, samples=samples, seed=seed,
                   threads=threads)
    return obj, object_entry(obj, name=Path(mesh).stem, file=mesh, scale=scale, units=units)


def _mu_label(mu: float, labels: dict | None = None) -> str:
    """`%g` of mu, or its unique label among the run's (cli_checks.mu_labels)."""
    return labels[mu] if labels is not None and mu in labels else f"{mu:g}"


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


_config_option = click.option(
    "--config", type=click.Path(exists=True, dir_okay=False), callback=_load_config, is_eager=True,
    expose_value=False, help="A TOML file whose keys are this command's options (command line wins).")


def _search_options(f):
    """The search and output options of `optimize`, shared with `batch`."""
    for option in reversed([
        click.option("--contacts", type=click.IntRange(2, 6), default=3, show_default=True,
                     help="Number of contacts (fingers)."),
        click.option("--mu", type=MuList(), default="0.5", show_default=True,
                     help="Friction coefficient(s), comma-separated: each is solved."),
        click.option("--grasp", type=click.Choice(["power", "precision", "both"]), default="power",
                     show_default=True, help="Grasp type: power (max epsilon), precision (min radius), both."),
        click.option("--strategy", type=click.Choice(["default", "paper"]), default="default",
                     show_default=True, help="Search strategy: ours, or the paper's genetic algorithm."),
        click.option("--seed", type=SEED, default=0, show_default=True, help="Random seed (samples and search)."),
        click.option("--budget", type=Budget(), default=None, metavar="N|Ss",
                     help="Search budget: N evaluations (5000) or S seconds, written with an s (2s). "
                          "Default: the strategy's."),
        click.option("--threads", type=click.IntRange(1, MAX_THREADS), default=None,
                     help="Threads per search (default: all cores; batch: 1 per worker)."),
        click.option("--max-aperture", type=FiniteFloat(min=0.0, min_open=True), default=None,
                     help="Largest distance between two contacts, in metres (gripper opening)."),
        click.option("--min-spacing", type=FiniteFloat(min=0.0), default=None,
                     help="Smallest distance between two contacts, in metres (finger width). Default: "
                          "0.01 (a finger's width) for precision grasps, none for power grasps; 0 for the "
                          "paper's unconstrained measure."),
        click.option("--f-max", "f_max", type=FMax(), default=None, metavar="N|power=N,precision=N",
                     help="Largest normal force per finger, in newtons: one value, or one per grasp type "
                          "(power=10,precision=2). Default: 1."),
        _load_options,
        click.option("--load-gws", type=click.Choice(["L1", "Linf"]), default=None,
                     help="GWS the load (--load/--mass) is judged on (default: --gws). L1: all fingers "
                          "together push with one f_max; Linf: each finger up to f_max."),
        click.option("--gws", type=click.Choice(["L1", "Linf"]), default="L1", show_default=True,
                     help="Grasp wrench space: L1 (sum of contact forces bounded) or Linf (each bounded)."),
        click.option("--visuals/--no-visuals", default=True, show_default=True,
                     help="Write PNG, GLB and HTML visuals besides result.json."),
        click.option("--regions", type=FiniteFloat(0.0, 1.0, min_open=True), default=None,
                     metavar="FRACTION",
                     help="Add each grasp's contact regions: every choice of one point per finger region "
                          "keeps force closure and FRACTION of the quality (docs/regions.md; L1 only)."),
        click.option("--certify", is_flag=True,
                     help="Prove the grasp optimal over the sample (3 contacts, power, L1): exhaustive "
                          "branch and bound."),
        click.option("--certify-seconds", type=FiniteFloat(min=0.0, min_open=True), default=None,
                     help="Time limit of --certify in seconds (then the certificate may be incomplete)."),
    ]):
        f = option(f)
    return f


@main.command()
@_config_option
@_object_options
@_search_options
@click.option("--out", type=click.Path(file_okay=False), default=None,
              help="Output folder (default: a new folder grasp-results/NAME-TIMESTAMP).")
@_format_option
@click.option("--force", is_flag=True,
              help="Replace the files an earlier run of this tool wrote in the output folder.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar or log lines on stderr.")
@click.option("--refine/--no-refine", default=None,
              help="Refine the best grasps on the mesh after the search: contacts move across the "
                   "triangles while the quality improves (docs/search.md, 'Surface refinement'). "
                   "Default: on, except with --strategy paper, --certify or --regions.")
def optimize(mesh, object_name, samples, scale, units, contacts, mu, grasp, strategy, seed, budget,
             threads, max_aperture, min_spacing, f_max, load, mass, load_gws, gws, out, visuals, regions,
             certify, certify_seconds, fmt, force, quiet, refine):
    """Search the optimal force-closure grasp of an object, per grasp type and friction."""
    from . import cli_checks as checks
    from . import results as R
    from .quality import DEFAULT_CONE_EDGES, DEFAULT_F_MAX, load_wrench
    from .search import default_refine
    from .staging import Staging

    import numpy as np

    log = _Log(quiet)
    grasps = list(GRASPS) if grasp == "both" else [grasp]
    labels = checks.mu_labels(mu)
    name = object_name or Path(mesh or "object").stem
    out_dir = Path(out) if out is not None else _fresh_folder(name)
    _check_object_options(mesh, object_name, scale, units)
    if regions is not None and gws != "L1":
        raise InputError("--regions: expected --gws L1 (contact regions are proved for the L1 GWS "
                         "only), got --gws Linf")
    if refine and regions is not None:
        raise InputError("--refine: contact regions (--regions) are sets of samples around sample "
                         "contacts, a refined grasp's contacts are mesh points; drop one of them")
    # Contact regions need the sample's grasp: no refinement by default with --regions.
    refine_on = bool(default_refine(strategy, bool(certify)) and regions is None if refine is None else refine)
    f_max = f_max or dict.fromkeys(GRASPS, DEFAULT_F_MAX)
    # The command line's spacing: a finger's width for precision grasps unless given.
    spacing = {g: min_spacing if min_spacing is not None else
               (checks.FINGER_WIDTH if g == "precision" else None) for g in grasps}
    # Fails before any work when files would clash or the folder cannot be written.
    R.check_output(out_dir, _planned_files(name, grasps, mu, visuals), force)
    with Staging(out_dir, force=force) as stage:
        log(f"loading {mesh or object_name}")
        obj, obj_entry = _load_object(mesh, object_name, scale, units, samples, seed, threads)
        for warning in obj_entry["warnings"]:
            log(f"warning: {warning}")
        rho = float(obj.radius)
        obj_entry["torque_scale"] = rho
        for g in grasps:
            try:
                checks.check_spacing(obj.samples.points, contacts, spacing[g], max_aperture)
            except ValueError as exc:
                default = " (the default for precision grasps, a finger's width; --min-spacing 0 lifts it)"
                raise InputError(f"{exc}{default if min_spacing is None else ''} (for the {g} grasp)") from None
        center = np.asarray(obj.center_of_mass, float)
        external = _library(load_wrench, load=load, mass=mass, torque_scale=rho, center=center)

        entries, found_all = [], True
        for g in grasps:
            constraints = {key: value for key, value in
                           (("max_aperture", max_aperture), ("min_spacing", spacing[g])) if value is not None}
            for m in mu:
                log(f"searching the {g} grasp, mu {_mu_label(m, labels)}")
                res = _search(obj, log, contacts=contacts, mu=m, grasp=g, strategy=strategy, seed=seed,
                              budget=budget, threads=threads, constraints=constraints or None, gws=gws,
                              f_max=f_max[g], external_wrench=external, load_gws=load_gws,
                              **({"certify": True, "certify_seconds": certify_seconds} if certify else {}),
                              refine=refine_on)
                entry = R.result_entry(obj, res, g, m, rho)
                entry["f_max"] = f_max[g]
                entry["min_spacing"] = spacing[g]
                entry["warnings"] = []
                if regions is not None and entry["found"]:
                    from .regions import contact_regions, result_entry

                    log(f"contact regions at fraction {regions:g}")
                    entry["regions"] = result_entry(_library(contact_regions, obj, res, fraction=regions))
                if entry["found"]:
                    close = checks.close_contacts([c["position"] for c in entry["contacts"]])
                    if close:
                        entry["warnings"].append(close)
                        _warn(f"{g} grasp, mu {_mu_label(m, labels)}: {close}")
                found_all &= entry["found"]
                entries.append(entry)

        single = len(set(f_max[g] for g in grasps)) == 1 and len(set(f_max.values())) == 1
        parameters = {
            "contacts": contacts, "mu": list(mu), "grasp": grasps, "strategy": strategy, "seed": seed,
            "budget": budget, "threads": threads, "gws": gws, "gws_definition": GWS_DEFINITION,
            "samples": samples, "cone_edges": DEFAULT_CONE_EDGES,
            "f_max": f_max[grasps[0]] if single else dict(f_max),
            "torque_scale": rho,
            "constraints": {"max_aperture": max_aperture, "min_spacing": min_spacing},
            "regions": regions,
            **({"certify": True, "certify_seconds": certify_seconds} if certify else {}),
            "refine": refine_on,
            "external_load": None if external is None else {
                "force": R.vector(external[:3]), "torque": R.vector(external[3:] * rho),
                "mass": mass, "load": None if load is None else R.vector(load), "gws": load_gws or gws},
        }
        files = {"result": "result.json", "report": None, "viewer": None}
        doc = R.document(object_=obj_entry, parameters=parameters, results=entries, files=files,
                         version=_version())
        if visuals:
            from .visuals import write_visuals

            log("rendering visuals")
            write_visuals(stage.path, obj, doc, _scene_names(name, grasps, mu))
        R.validate(doc)
        R.write_text_atomic(stage.path / "result.json", R.to_json(doc))
        stage.commit(_written_files(doc))
    log(f"wrote {out_dir}")
    if fmt == "json":
        click.echo(R.to_json(doc), nl=False)
    else:
        click.echo(_table(doc, out_dir, labels))
    if not found_all:
        missing = [e for e in entries if not e["found"]]
        why = []
        if any(e["min_spacing"] for e in missing) or max_aperture is not None:
            why.append("with the gripper constraints (--min-spacing, --max-aperture)")
        if external is not None:
            why.append("that resists the load (--load/--mass; a larger --f-max may hold it)")
        _error("no force-closure grasp found " + (" ".join(why) + " " if why else "") + "for "
               + ", ".join(f"{e['grasp']} mu {_mu_label(e['mu'], labels)}" for e in missing))
        raise click.exceptions.Exit(EXIT_NO_GRASP)


def _written_files(doc: dict) -> list[str]:
    """Every file of a run, as result.json lists them."""
    names = [v for v in doc["files"].values() if v]
    for e in doc["results"]:
        names += [i["path"] for i in e["visuals"]["images"]]
        names += [e["visuals"]["glb"]] if e["visuals"]["glb"] else []
    return names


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

    from .cli_checks import mu_labels

    safe = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "object"
    labels = mu_labels(mus)
    return {(g, m): f"{safe}_{g}_mu{labels[m]}" for g in grasps for m in mus}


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


def _table(doc: dict, out_dir: Path, labels: dict) -> str:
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
        lines.append(f"{e['grasp']:<10} {_mu_label(e['mu'], labels):>5}  {q['metric']:<10} {value:>12}  "
                     f"{'yes' if e['found'] else 'no':<3} {s['evaluations']:>11} {s['force_closure']:>9} "
                     f"{(s['seconds'] or 0.0):>8.3f}")
    for e in doc["results"]:
        if not e["found"]:
            continue
        lines += ["", f"{e['grasp']} grasp, mu {_mu_label(e['mu'], labels)}: contacts (object frame, m; "
                  "inward normal; force N)"]
        for i, c in enumerate(e["contacts"]):
            p, n, f = c["position"], c["normal"], c["force"]
            lines.append(f"  {i + 1}  p ({p[0]:+.4f}, {p[1]:+.4f}, {p[2]:+.4f})  n ({n[0]:+.3f}, {n[1]:+.3f}, "
                         f"{n[2]:+.3f})  f ({f[0]:+.3f}, {f[1]:+.3f}, {f[2]:+.3f})")
    lines += ["", f"results in {out_dir}/"]
    return "\n".join(lines)



# ---------------------------------------------------------------------------------------------
# grasp-tool evaluate


@main.command()
@_object_options
@click.option("--grasp-file", type=click.Path(exists=True, dir_okay=False), required=True,
              help="The grasp: a grasp file (see docs/cli.md) or a result.json of `optimize`.")
@click.option("--mu", type=FiniteFloat(min=0.0), default=None,
              help="Friction coefficient (default: the grasp file's, else 0.5).")
@click.option("--grasp", type=click.Choice(GRASPS), default=None,
              help="Grasp type the value is computed for (default: the target's, else power); "
                   "with a result.json, which of its results to take.")
@click.option("--target", type=float, default=None,
              help="Optimal quality to compare with (default: the grasp file's target).")
@click.option("--cone-edges", type=click.IntRange(3, MAX_CONE_EDGES), default=8, show_default=True,
              help="Edges of the linearised friction cones.")
@click.option("--gws", type=click.Choice(["L1", "Linf"]), default="L1", show_default=True,
              help="Grasp wrench space: L1 (sum of contact forces bounded) or Linf (each bounded).")
@_load_options
@click.option("--f-max", "f_max", type=FiniteFloat(min=0.0, min_open=True), default=None,
              help="Largest normal force per finger, N (default: the result.json's, else 1); "
                   "unused when the grasp file gives measured forces.")
@click.option("--allow-mesh-mismatch", is_flag=True,
              help="Evaluate even when the grasp file records another mesh (sha256) or scale.")
@click.option("--surface-tolerance", type=FiniteFloat(min=0.0), default=0.003, show_default=True,
              help="Largest distance of a contact from the mesh surface, in metres.")
@click.option("--load-gws", type=click.Choice(["L1", "Linf"]), default=None,
              help="GWS condition 2 is judged on (default: --gws). L1: all fingers together "
                   "push with one f_max; Linf: each finger up to f_max (can these fingers hold "
                   "this load).")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the surface sample.")
@_format_option
def evaluate(mesh, object_name, samples, scale, units, grasp_file, mu, grasp, target, cone_edges, gws,
             load, mass, f_max, allow_mesh_mismatch, surface_tolerance, load_gws, seed, fmt):
    """Score a given grasp (contacts, optional measured forces) with every measure."""
    import numpy as np

    from . import cli_checks as checks
    from . import grasp_quality, read_grasps
    from . import results as R
    from .objects import surface_distance, surface_normals
    from .quality import DEFAULT_F_MAX, load_wrench

    if load_gws is not None and load is None and mass is None:
        raise click.UsageError("--load-gws: expected --load or --mass with it (it chooses the "
                               "GWS of condition 2), got neither")
    try:
        spec = read_grasps(grasp_file, grasp=grasp, mu=mu)[0]
    except ValueError as exc:  # GraspFileError: the message names the file
        raise InputError(f"--grasp-file {_one_line(exc)}") from exc
    grasp = grasp or spec.grasp or "power"
    mu = mu if mu is not None else spec.mu if spec.mu is not None else 0.5
    target = target if target is not None else spec.target
    f_max = f_max if f_max is not None else spec.f_max if spec.f_max is not None else DEFAULT_F_MAX
    obj, obj_entry = _load_object(mesh, object_name, scale, units, samples, seed)
    given = f"--mesh {mesh}" if mesh is not None else f"--object {object_name}"
    mismatch = checks.mesh_mismatch(spec.object, obj, given)
    if mismatch and not allow_mesh_mismatch:
        raise InputError(f"--grasp-file {grasp_file}: {mismatch}")
    points = spec.points
    far = checks.far_contacts(surface_distance(obj, points), surface_tolerance)
    if far:
        raise InputError(f"--grasp-file {grasp_file}: {far}")
    normals = spec.normals if spec.normals is not None else surface_normals(obj, points)
    center, rho = np.asarray(obj.center_of_mass, float), float(obj.radius)
    # The load in the library's convention [f; tau / rho].
    external = _library(load_wrench, load=load, mass=mass, torque_scale=rho, center=center)
    options = dict(mu=mu, cone_edges=cone_edges, forces=spec.forces, torque_scale=rho, center=center, gws=gws,
                   load_gws=load_gws)
    q = _library(grasp_quality, points, normals, f_max=f_max, external_wrench=external, volume=True,
                 **options)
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
        "f_max": f_max, "mesh_mismatch": mismatch,
        "external_load": None if external is None else {
            "force": R.vector(external[:3]), "torque": R.vector(external[3:] * rho),
            "gws": load_gws or gws},
        "contacts": R.contacts(points, normals, spec.forces),
        "normals_from_mesh": spec.normals is None,
        "measures": measures, "jacobian": R.jacobian(points, center, rho),
        "target": None if target is None else {"grasp": grasp, "quality": float(target)},
        "value": value,
    }
    if fmt == "json":
        click.echo(json.dumps(doc, indent=2, allow_nan=False))
    else:
        click.echo(_evaluate_table(doc))
    if mismatch:
        _warn(mismatch.split(";")[0] + " (evaluated anyway: --allow-mesh-mismatch)")
    if not fc:
        _error("the grasp is not force closure")
        raise click.exceptions.Exit(EXIT_NO_GRASP)
    if external is not None and not measures["external_ok"]:
        measured = spec.forces is not None

        def holds(f):
            return bool(grasp_quality(points, normals, f_max=f, external_wrench=external, **options).external_ok)

        needed = None if measured else checks.required_f_max(holds, f_max)
        _error(checks.load_explanation(external[:3], f_max, len(points), mu, gws, needed, measured))
        raise click.exceptions.Exit(EXIT_NO_GRASP)


def _value(grasp, q, target):
    """The library's value function (power Q_op / Q_opt, precision Q_opt / Q_op), or None
    without a target; a target that is not a positive number is bad input (exit 2)."""
    from .quality import value_function

    if target is None:
        return None
    try:
        return value_function(q.epsilon if grasp == "power" else q.precision, target, grasp)
    except ValueError as exc:
        raise InputError(f"--target: expected the optimal quality, a finite number > 0, got {target!r}") from exc


def _evaluate_table(doc) -> str:
    m, j = doc["measures"], doc["jacobian"]

    def f(x, spec=".6g"):
        return "-" if x is None else format(x, spec)

    lines = [f"object   {doc['object']['name']}, torque scale {doc['torque_scale']:.4g} m",
             f"grasp    {len(doc['contacts'])} contacts, mu {doc['mu']:g}, {doc['cone_edges']} cone edges, "
             f"f_max {doc['f_max']:g} N"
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


# ---------------------------------------------------------------------------------------------
# grasp-tool batch (the logic is in batch.py)


@main.command()
@_config_option
@click.argument("sources", nargs=-1, required=True, metavar="(DIR | LIST_FILE | MESH)...")
@click.option("--out", type=click.Path(file_okay=False), required=True,
              help="Output folder: one sub-folder per object, summary.csv/.json, index.html.")
@click.option("--scheduler", metavar="ADDRESS|local", default=None,
              help="Run on a Dask cluster (tcp://HOST:PORT), or 'local' for a Dask LocalCluster "
                   "(needs pip install 'grasp-tool[dask]'). Default: a local process pool.")
@click.option("--workers", type=click.IntRange(min=1), default=None,
              help="Worker processes of the local pool or LocalCluster (default: the usable cores).")
@_mesh_options
@_search_options
@_format_option
@click.option("--quiet", "-q", is_flag=True, help="No progress bar on stderr.")
def batch(sources, out, scheduler, workers, fmt, quiet, **options):
    """Optimize every mesh of a folder or list file, resumably (skips finished objects)."""
    from .batch import batch as run_batch, summary_text

    doc = _library(run_batch, sources, out, scheduler=scheduler, workers=workers, progress=not quiet, **options)
    click.echo(json.dumps(doc, indent=2, allow_nan=False) if fmt == "json" else summary_text(doc))
    counts = doc["counts"]
    if counts["failed"]:
        raise click.exceptions.Exit(EXIT_INPUT)
    if counts["no_grasp"]:
        raise click.exceptions.Exit(EXIT_NO_GRASP)


@main.command()
@click.option("--object", "object_name", metavar="NAME", default=None, help="A built-in object.")
@click.option("--mesh", type=click.Path(exists=True, dir_okay=False), default=None, help="A mesh file.")
@click.option("--scale", type=FiniteFloat(min=0.0, min_open=True), default=None,
              help="Scale factor from the mesh file's coordinates to metres.")
@click.option("--units", type=click.Choice(UNITS), default=None, help="Unit of the mesh file.")
@click.option("--target", type=click.Path(exists=True, dir_okay=False), default=None,
              help="The target grasp: a result.json of `optimize` (required unless --replay).")
@click.option("--grasp", type=click.Choice(GRASPS), default=None,
              help="Which of the target's results, and the quality scored (default: the target's).")
@click.option("--mu", type=FiniteFloat(min=0.0), default=None,
              help="Friction coefficient; selects the target's result (default: the target's).")
@click.option("--contact-tolerance", type=FiniteFloat(min=0.0, min_open=True), default=0.003,
              show_default=True, help="Fingertips farther from the mesh (m) are not in contact.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False, writable=True), default=None,
              help="Write a session log (JSON Lines: a header, then one record per frame).")
@click.option("--zmq", "zmq_address", metavar="tcp://127.0.0.1:PORT", default=None,
              help="Serve over ZeroMQ instead of stdin/stdout (needs the zmq extra).")
@click.option("--zmq-pattern", type=click.Choice(["rep", "pub"]), default="rep", show_default=True,
              help="rep: request/reply at the address; pub: frames PULLed at the address, "
                   "results PUBlished at the next port.")
@click.option("--view", is_flag=True, help="Show the session live in the browser (prints its URL).")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="Interface the live view listens on (another than 127.0.0.1 warns).")
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="Port of the live view (0: any free port).")
@click.option("--replay", "replay_path", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Replay a session log (--log) instead of reading frames, at its recorded speed.")
@click.option("--speed", type=FiniteFloat(min=0.0), default=1.0, show_default=True,
              help="Replay speed-up (4: four times faster; 0: as fast as possible).")
def assist(object_name, mesh, scale, units, target, grasp, mu, contact_tolerance, log_path,
           zmq_address, zmq_pattern, view, host, port, replay_path, speed):
    """Live assistance: JSON Lines frames on stdin, one result line per frame on stdout."""
    from . import assist_stream

    if replay_path is not None:
        from . import live_view

        if target is not None or log_path or zmq_address:
            raise click.UsageError("--replay takes the target and parameters from the log: "
                                   "give no --target, --log or --zmq")
        obj = None
        if mesh is not None or object_name is not None:
            obj, _ = _load_object(mesh, object_name, scale, units, 10, 0)
        return _library(live_view.replay_command, replay_path, obj=obj, view=view, host=host,
                        port=port, speed=speed)
    if target is None:
        raise click.UsageError("give --target result.json (or --replay LOG)")
    obj, obj_entry = _load_object(mesh, object_name, scale, units, 10, 0)
    return _library(assist_stream.command, obj, obj_entry, target, grasp=grasp, mu=mu,
                    contact_tolerance=contact_tolerance, log_path=log_path,
                    zmq_address=zmq_address, zmq_pattern=zmq_pattern, version=_version(),
                    view=view, host=host, port=port)


# ---------------------------------------------------------------------------------------------
# Operator study (issue 15; logic in study.py, study_analysis.py, study_simulation.py)


class FloatList(click.ParamType):
    """Numbers separated by commas ("0,0.005,0.01"); an empty string is the empty list."""

    name = "X[,X...]"

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            return value
        try:
            return tuple(float(v) for v in str(value).split(",") if v.strip())
        except ValueError:
            self.fail(f"expected numbers separated by commas, got {value!r}", param, ctx)


@main.group()
def study():
    """Operator study: analyse trials, simulate operators (needs the study extra)."""


@study.command("analyze")
@click.argument("trials", type=click.Path(exists=True))
@click.option("--out", type=click.Path(file_okay=False), required=True, help="Output folder.")
@click.option("--exclude-outliers", is_flag=True, help="Drop Tukey 1.5 IQR outliers (listed in excluded.csv).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True, help="Bootstrap seed.")
@click.option("--force", is_flag=True, help="Replace files already in the output folder.")
def study_analyze(trials, out, exclude_outliers, seed, force):
    """Summarise trials (CSV, JSON Lines or a folder of session logs) into tables and plots."""
    from . import study as S

    return _library(S.cli_analyze, trials, out, exclude_outliers=exclude_outliers, seed=seed, force=force)


@study.command("simulate")
@click.option("--out", type=click.Path(file_okay=False), required=True, help="Output folder.")
@click.option("--participants", type=click.IntRange(min=1), default=14, show_default=True)
@click.option("--trials", type=click.IntRange(min=1), default=5, show_default=True,
              help="Trials per participant, object, grasp, mu and condition.")
@click.option("--sigma", type=FiniteFloat(min=0.0), default=0.01, show_default=True,
              help="Placement noise (m, per coordinate).")
@click.option("--force-sigma", type=FiniteFloat(min=0.0), default=0.1, show_default=True,
              help="Relative force noise.")
@click.option("--steps", type=click.IntRange(0, 100), default=3, show_default=True,
              help="Correction steps with assistance.")
@click.option("--compliance", type=FiniteFloat(0.0, 1.0, min_open=True), default=0.7, show_default=True,
              help="Fraction of each suggested displacement a step carries out.")
@click.option("--mu", type=MuList(), default="0.3,0.5", show_default=True)
@click.option("--f-max-power", type=FiniteFloat(min=0.0, min_open=True), default=1.0, show_default=True,
              help="Planning normal force of power grasps (N).")
@click.option("--f-max-precision", type=FiniteFloat(min=0.0, min_open=True), default=1.0,
              show_default=True, help="Planning normal force of precision grasps (N).")
@click.option("--mesh", "meshes", multiple=True, type=click.Path(exists=True, dir_okay=False),
              help="Mesh files instead of the built-in objects (repeatable).")
@click.option("--units", type=click.Choice(UNITS), default=None, help="Unit of the --mesh files.")
@click.option("--budget", type=Budget(), default=None, help="Search budget of each target (optimize).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--sweep-sigma", type=FloatList(), default="0,0.005,0.01,0.02", show_default=True,
              help="Sigmas (m) of the sweep; empty: no sweep.")
@click.option("--sweep-steps", type=FloatList(), default="0,1,3", show_default=True,
              help="Correction steps of the sweep; empty: no sweep.")
@click.option("--force", is_flag=True, help="Replace files already in the output folder.")
def study_simulate(out, participants, trials, sigma, force_sigma, steps, compliance, mu, f_max_power,
                   f_max_precision, meshes, units, budget, seed, sweep_sigma, sweep_steps, force):
    """Simulated operators with and without assistance: trials.csv and a sweep."""
    from . import study as S

    return _library(S.cli_simulate, out, participants=participants, trials=trials, sigma=sigma,
                    force_sigma=force_sigma, steps=steps, compliance=compliance, mus=mu,
                    f_max={"power": f_max_power, "precision": f_max_precision}, meshes=meshes,
                    units=units, budget=budget, seed=seed, sweep_sigmas=sweep_sigma,
                    sweep_steps=sweep_steps, force=force)


if __name__ == "__main__":
    main()
