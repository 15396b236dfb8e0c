"""Operator study (issue 15): analyse trials into the paper's before/after tables and plots
(:mod:`grasp_tool.study_analysis`) and predict them with a simulated operator
(:mod:`grasp_tool.study_simulation`). See docs/study.md.

The study needs scipy (paired tests) and matplotlib (PNG plots, Agg backend) at run time:
the optional extra ``pip install 'grasp-tool[study]'``. Without them the commands stop with a
ValueError saying so (exit 2 on the command line) before reading or writing anything.
"""
from __future__ import annotations

import importlib

__all__ = ["TRIAL_COLUMNS", "SUMMARY_COLUMNS", "require_extra", "analyze", "simulate", "cli_analyze",
           "cli_simulate"]

#: Columns of a trial file (CSV header or JSON Lines keys), in the order they are written.
TRIAL_COLUMNS = ("participant", "object", "grasp", "mu", "assisted", "trial", "quality", "value",
                 "duration")
#: Columns of summary.csv.
SUMMARY_COLUMNS = ("object", "grasp", "n", "mean_unassisted", "std_unassisted", "mean_assisted",
                   "std_assisted", "change_pct", "ci_low", "ci_high", "p_ttest", "p_wilcoxon")


def require_extra():
    """Import scipy.stats and matplotlib (Agg backend) or raise a ValueError naming the extra."""
    missing = []
    for name in ("scipy", "matplotlib"):
        try:
            importlib.import_module(name)
        except ImportError:
            missing.append(name)
    if missing:
        raise ValueError(f"the study needs {' and '.join(missing)}: pip install 'grasp-tool[study]'")
    import matplotlib

    matplotlib.use("Agg")  # PNG files, no display


def analyze(*args, **kwargs):
    """See :func:`grasp_tool.study_analysis.analyze`."""
    require_extra()
    from .study_analysis import analyze as run

    return run(*args, **kwargs)


def simulate(*args, **kwargs):
    """See :func:`grasp_tool.study_simulation.simulate`."""
    require_extra()
    from .study_simulation import simulate as run

    return run(*args, **kwargs)


def _table(rows) -> str:
    def f(x, spec):
        return "-" if x != x else format(x, spec)

    lines = [f"{'object':<22}{'grasp':<10}{'n':>3}{'unassisted':>12}{'assisted':>12}{'change %':>12}"
             f"{'95% CI':>24}{'p t':>10}{'p W':>10}"]
    for r in rows:
        lines.append(f"{r['object']:<22}{r['grasp']:<10}{r['n']:>3}{f(r['mean_unassisted'], '.4g'):>12}"
                     f"{f(r['mean_assisted'], '.4g'):>12}{f(r['change_pct'], '+.4g'):>12}"
                     f"{f(r['ci_low'], '+.4g') + ' to ' + f(r['ci_high'], '+.4g'):>24}"
                     f"{f(r['p_ttest'], '.3g'):>10}{f(r['p_wilcoxon'], '.3g'):>10}")
    return "\n".join(lines)


def cli_analyze(trials, out, *, exclude_outliers=False, seed=0, force=False) -> int:
    """`grasp-tool study analyze`: writes the files, prints the summary table."""
    res = analyze(trials, out, exclude_outliers=exclude_outliers, seed=seed, force=force)
    print(_table(res["rows"]))
    for (label, grasp), notes in res["notes"].items():
        for n in notes:
            print(f"note: {label}, {grasp}: {n}")
    if res["excluded"] is not None:
        print(f"excluded {len(res['excluded'])} outlier trial(s) (excluded.csv)")
    print(f"wrote {len(res['files'])} files to {out}")
    return 0


def cli_simulate(out, *, participants, trials, sigma, force_sigma, steps, compliance, mus, f_max,
                 meshes, units, budget, seed, sweep_sigmas, sweep_steps, force) -> int:
    """`grasp-tool study simulate`: writes trials.csv (and the sweep), prints the summary."""
    require_extra()
    from .objects import load_object
    from .study_analysis import summarize
    from .study_simulation import Operator

    bad = [s for s in sweep_steps if not float(s).is_integer() or s < 0]
    if bad:
        raise ValueError(f"--sweep-steps: expected integers >= 0, got {bad[0]!r}")
    if any(s < 0 for s in sweep_sigmas):
        raise ValueError(f"--sweep-sigma: expected sigmas >= 0 (m), got {min(sweep_sigmas)!r}")
    objects = [load_object(m, units=units) for m in meshes] or None
    op = Operator(sigma=sigma, force_sigma=force_sigma, steps=steps, compliance=compliance)
    res = simulate(out, objects=objects, participants=participants, trials=trials, operator=op, mus=mus,
                   f_max=f_max, budget=budget, seed=seed, sweep_sigmas=tuple(sweep_sigmas),
                   sweep_steps=tuple(int(s) for s in sweep_steps), force=force)
    rows, _, _ = summarize(res["trials"], seed)
    print(_table(rows))
    print(f"wrote {len(res['files'])} files to {out}")
    return 0
