"""Study analysis: trials (CSV, JSON Lines, or a folder of assist session logs) into the
paper's before/after table (its Table 6), paired statistics over participants and plots
(its Figures 9-11). docs/study.md states every rule used here.

Needs scipy and matplotlib (the ``study`` extra): call through :func:`grasp_tool.study.analyze`.
"""
from __future__ import annotations

import csv
import json
import math
import re
import warnings
from dataclasses import dataclass, astuple
from datetime import datetime
from pathlib import Path
from typing import Optional

import numpy as np

from .results import check_output, write_bytes_atomic
from . import safe_json
from .study import TRIAL_COLUMNS, SUMMARY_COLUMNS

__all__ = ["Trial", "TrialError", "read_trials", "summarize", "tukey_outliers", "analyze",
           "LOG_NAME"]

GRASPS = ("power", "precision")
#: A session log's file name: PARTICIPANT_assisted|unassisted_TRIAL.jsonl (docs/study.md).
LOG_NAME = re.compile(r"^(?P<participant>[A-Za-z0-9-]+)_(?P<condition>assisted|unassisted)_(?P<trial>\d+)$")
#: An input frame whose "id" is this string is the one the operator marked as the trial.
MARK = "mark"
BOOTSTRAP_RESAMPLES = 2000


class TrialError(ValueError):
    """A bad trial file or row; the message names the file, the line and the field."""


@dataclass(frozen=True)
class Trial:
    participant: str
    object: str
    grasp: str
    mu: float
    assisted: bool
    trial: int
    quality: float
    value: float
    duration: float
    source: str = ""
    line: int = 0

    def row(self) -> list:
        return list(astuple(self))[:len(TRIAL_COLUMNS)]


# ---------------------------------------------------------------------------------------------
# Reading and validating


def _field(where, name, value, expected):
    return TrialError(f"{where}: field {name!r}: expected {expected}, got {value!r}")


def _text(where, name, v):
    if isinstance(v, str) and v.strip():
        return v.strip()
    if isinstance(v, int) and not isinstance(v, bool) and name == "participant":
        return str(v)
    raise _field(where, name, v, "a non-empty name")


def _real(where, name, v, expected="a finite number >= 0"):
    if isinstance(v, bool) or v is None:
        raise _field(where, name, v, expected)
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise _field(where, name, v, expected) from None
    if not math.isfinite(x) or x < 0:
        raise _field(where, name, v, expected)
    return x


def _assisted(where, v):
    if isinstance(v, bool):
        return v
    if isinstance(v, int) and v in (0, 1):
        return bool(v)
    if isinstance(v, str) and v.strip().lower() in ("0", "1", "true", "false"):
        return v.strip().lower() in ("1", "true")
    raise _field(where, "assisted", v, "0, 1, true or false")


def _int(where, name, v):
    if isinstance(v, bool):
        raise _field(where, name, v, "an integer >= 0")
    if isinstance(v, float) and v.is_integer():
        v = int(v)
    if isinstance(v, str) and re.fullmatch(r"\s*\d+\s*", v):
        v = int(v)
    if not isinstance(v, int) or v < 0:
        raise _field(where, name, v, "an integer >= 0")
    return v


def trial_from_record(rec: dict, source: str, line: int) -> Trial:
    """One validated trial from a dict with exactly the trial columns."""
    where = f"{source}:{line}"
    missing = [c for c in TRIAL_COLUMNS if c not in rec]
    if missing:
        raise TrialError(f"{where}: field {missing[0]!r}: missing (expected the columns {', '.join(TRIAL_COLUMNS)})")
    unknown = sorted(set(rec) - set(TRIAL_COLUMNS))
    if unknown:
        raise TrialError(f"{where}: field {unknown[0]!r}: unknown (expected the columns {', '.join(TRIAL_COLUMNS)})")
    grasp = rec["grasp"].strip().lower() if isinstance(rec["grasp"], str) else rec["grasp"]
    if grasp not in GRASPS:
        raise _field(where, "grasp", rec["grasp"], "power or precision")
    return Trial(participant=_text(where, "participant", rec["participant"]),
                 object=_text(where, "object", rec["object"]), grasp=grasp,
                 mu=_real(where, "mu", rec["mu"]), assisted=_assisted(where, rec["assisted"]),
                 trial=_int(where, "trial", rec["trial"]), quality=_real(where, "quality", rec["quality"]),
                 value=_real(where, "value", rec["value"]),
                 duration=_real(where, "duration", rec["duration"], "a finite duration >= 0 (s)"),
                 source=source, line=line)


def _rows(reader, path: Path):
    """The reader's rows; its errors (a field longer than csv's limit, a NUL byte) name the line."""
    while True:
        try:
            yield next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise TrialError(f"{path}:{reader.line_num}: not a CSV row ({exc})") from None


def _read_csv(path: Path) -> list:
    out = []
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        rows = _rows(reader, path)
        header = next(rows, None)
        if header is None:
            raise TrialError(f"{path}:1: empty file (expected a header with the columns {', '.join(TRIAL_COLUMNS)})")
        header = [h.strip() for h in header]
        for c in TRIAL_COLUMNS:
            if c not in header:
                raise TrialError(f"{path}:1: field {c!r}: missing from the header")
        extra = [h for h in header if h not in TRIAL_COLUMNS]
        if extra or len(set(header)) != len(header):
            raise TrialError(f"{path}:1: field {(extra or header)[0]!r}: unknown or repeated column "
                             f"(expected exactly {', '.join(TRIAL_COLUMNS)})")
        for row in rows:
            line = reader.line_num
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != len(header):
                raise TrialError(f"{path}:{line}: expected {len(header)} fields, got {len(row)}")
            out.append(trial_from_record(dict(zip(header, row)), str(path), line))
    return out


def _read_jsonl(path: Path) -> list:
    out = []
    with open(path, encoding="utf-8") as f:
        for line, text in enumerate(f, start=1):
            if not text.strip():
                continue
            try:
                rec = safe_json.loads(text)
            except json.JSONDecodeError as exc:
                raise TrialError(f"{path}:{line}: not a JSON line ({exc.msg})") from None
            if not isinstance(rec, dict):
                raise TrialError(f"{path}:{line}: expected a JSON object, got {type(rec).__name__}")
            out.append(trial_from_record(rec, str(path), line))
    return out


def _seconds(iso: Optional[str]) -> Optional[float]:
    try:
        return datetime.fromisoformat(iso.replace("Z", "+00:00")).timestamp()
    except (AttributeError, ValueError):
        return None


def _frame_time(rec: dict) -> Optional[float]:
    t = (rec.get("output") or {}).get("t")
    return float(t) if isinstance(t, (int, float)) and not isinstance(t, bool) else _seconds(rec.get("received"))


def trial_from_log(path: Path) -> Trial:
    """The trial a session log holds (docs/study.md): the participant, condition and trial
    number from its file name, object/grasp/mu from its header; the last frame whose input
    has ``"id": "mark"``, else the last frame that was not rejected."""
    from .assist_stream import read_log

    m = LOG_NAME.match(path.stem)
    if m is None:
        raise TrialError(f"{path}:1: field 'file name': expected PARTICIPANT_assisted_TRIAL.jsonl or "
                         f"PARTICIPANT_unassisted_TRIAL.jsonl, got {path.name!r}")
    header, frames = read_log(path)
    params, obj = header.get("parameters") or {}, header.get("object") or {}
    numbered = [(i + 2, r) for i, r in enumerate(frames)]
    marked = [(n, r) for n, r in numbered if isinstance(r.get("input"), dict) and r["input"].get("id") == MARK]
    if marked:
        line, rec = marked[-1]
        if (rec.get("output") or {}).get("error"):
            raise TrialError(f"{path}:{line}: field 'output': the marked frame was rejected "
                             f"({rec['output']['error']})")
    else:
        ok = [(n, r) for n, r in numbered if isinstance(r.get("output"), dict) and not r["output"].get("error")]
        if not ok:
            raise TrialError(f"{path}:1: no frame the session accepted, so no trial")
        line, rec = ok[-1]
    start = next((t for t in map(_frame_time, frames) if t is not None), None)
    end = _frame_time(rec)
    record = {"participant": m["participant"], "object": obj.get("name"), "grasp": params.get("grasp"),
              "mu": params.get("mu"), "assisted": m["condition"] == "assisted", "trial": int(m["trial"]),
              "quality": rec["output"].get("quality"), "value": rec["output"].get("value"),
              "duration": end - start if start is not None and end is not None else None}
    return trial_from_record(record, str(path), line)


def read_trials(path) -> list:
    """Every trial of a CSV (``.csv``), a JSON Lines file (any other name) or a folder of
    session logs (``*.jsonl``, searched recursively), validated; raises TrialError naming the
    file, line and field of the first bad row, or two rows that are the same trial."""
    path = Path(path)
    if path.is_dir():
        logs = sorted(path.rglob("*.jsonl"))
        if not logs:
            raise TrialError(f"{path}: a folder without session logs (*.jsonl)")
        trials = [trial_from_log(p) for p in logs]
    else:
        try:
            trials = _read_csv(path) if path.suffix.lower() == ".csv" else _read_jsonl(path)
        except UnicodeDecodeError as exc:
            raise TrialError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    if not trials:
        raise TrialError(f"{path}: no trials")
    seen = {}
    for t in trials:
        key = (t.participant, t.object, t.grasp, t.mu, t.assisted, t.trial)
        if key in seen:
            raise TrialError(f"{t.source}:{t.line}: field 'trial': trial {t.trial} of participant "
                             f"{t.participant!r} ({t.object}, {t.grasp}, mu {t.mu:g}, "
                             f"{'assisted' if t.assisted else 'unassisted'}) is also on line {seen[key]}")
        seen[key] = t.line
    return trials


# ---------------------------------------------------------------------------------------------
# Statistics


def group_label(trials) -> dict:
    """(object, grasp, mu) -> the table's object label: the object's name, with its mu added
    when the trials hold that object and grasp at several friction coefficients."""
    mus = {}
    for t in trials:
        mus.setdefault((t.object, t.grasp), set()).add(t.mu)
    return {(t.object, t.grasp, t.mu): t.object if len(mus[(t.object, t.grasp)]) == 1
            else f"{t.object} (mu {t.mu:g})" for t in trials}


def _groups(trials) -> list:
    """[(label, grasp, [trials])] ordered by object, grasp (power first), mu."""
    labels = group_label(trials)
    out = {}
    for t in trials:
        out.setdefault((t.object, GRASPS.index(t.grasp), t.mu), []).append(t)
    return [(labels[(o, GRASPS[g], mu)], GRASPS[g], ts) for (o, g, mu), ts in sorted(out.items())]


def tukey_outliers(trials) -> list:
    """Tukey's rule: per object x grasp x mu x assisted, a trial whose quality is below
    Q1 - 1.5 IQR or above Q3 + 1.5 IQR (numpy's linear quartiles) is an outlier; groups of
    fewer than 4 trials keep every trial. Returns [(trial, low fence, high fence)]."""
    cells = {}
    for t in trials:
        cells.setdefault((t.object, t.grasp, t.mu, t.assisted), []).append(t)
    out = []
    for ts in cells.values():
        if len(ts) < 4:
            continue
        q1, q3 = np.percentile([t.quality for t in ts], [25, 75])
        lo, hi = q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1)
        out += [(t, lo, hi) for t in ts if t.quality < lo or t.quality > hi]
    return sorted(out, key=lambda e: (e[0].source, e[0].line))


def change_pct(grasp: str, mean_unassisted: float, mean_assisted: float) -> float:
    """Change of the mean quality with assistance in percent, positive = better: power
    100 (A - U) / U (epsilon, higher is better), precision 100 (U - A) / U (lower is better)."""
    if not (mean_unassisted > 0) or not math.isfinite(mean_assisted):
        return math.nan
    d = mean_assisted - mean_unassisted
    return 100.0 * (d if grasp == "power" else -d) / mean_unassisted


def _mean_std(x):
    x = np.asarray(x, float)
    return (float(x.mean()) if x.size else math.nan, float(x.std(ddof=1)) if x.size > 1 else math.nan)


def paired_tests(before, after) -> tuple:
    """(p of the paired t-test, p of the Wilcoxon signed-rank test, notes) over per-participant
    means; NaN with a note when a test is undefined (n < 2, all differences equal or zero)."""
    from scipy import stats

    before, after = np.asarray(before, float), np.asarray(after, float)
    d = after - before
    notes, p_t, p_w = [], math.nan, math.nan
    if d.size < 2:
        notes.append(f"{d.size} paired participant(s): no paired tests")
        return p_t, p_w, notes

    def p_value(test, name):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            p = float(test(after, before).pvalue)
        notes.extend(f"{name}: {w.message}" for w in caught)
        return p

    # Equal up to rounding (differences of decimal inputs): the t statistic would be noise.
    if np.ptp(d) <= 1e-9 * max(np.abs(d).max(), np.abs(before).max(), np.finfo(float).tiny):
        notes.append("every paired difference is the same: t-test undefined")
    else:
        p_t = p_value(stats.ttest_rel, "t-test")
    if not np.any(d != 0):
        notes.append("every paired difference is zero: Wilcoxon undefined")
    else:
        p_w = p_value(stats.wilcoxon, "Wilcoxon")
    return p_t, p_w, notes


def bootstrap_ci(grasp, unassisted: dict, assisted: dict, seed: int,
                 resamples: int = BOOTSTRAP_RESAMPLES) -> tuple:
    """95% percentile interval of change_pct by resampling participants with replacement
    (each drawn participant brings all their trials of both arms); (NaN, NaN) for fewer than 2
    participants. unassisted/assisted: participant -> list of qualities."""
    people = sorted(set(unassisted) | set(assisted))
    if len(people) < 2:
        return math.nan, math.nan
    rng = np.random.default_rng(seed)
    su = np.array([sum(unassisted.get(p, [])) for p in people])
    nu = np.array([len(unassisted.get(p, [])) for p in people])
    sa = np.array([sum(assisted.get(p, [])) for p in people])
    na = np.array([len(assisted.get(p, [])) for p in people])
    draws = rng.integers(0, len(people), size=(resamples, len(people)))
    with np.errstate(divide="ignore", invalid="ignore"):
        mu_u = su[draws].sum(1) / nu[draws].sum(1)
        mu_a = sa[draws].sum(1) / na[draws].sum(1)
    changes = np.array([change_pct(grasp, u, a) for u, a in zip(mu_u, mu_a)])
    changes = changes[np.isfinite(changes)]
    if changes.size == 0:
        return math.nan, math.nan
    lo, hi = np.percentile(changes, [2.5, 97.5])
    return float(lo), float(hi)


def summarize(trials, seed: int = 0) -> tuple:
    """(rows of summary.csv as dicts, per-participant rows, notes per group label)."""
    rows, people_rows, notes = [], [], {}
    for label, grasp, ts in _groups(trials):
        u = [t.quality for t in ts if not t.assisted]
        a = [t.quality for t in ts if t.assisted]
        by_u, by_a = {}, {}
        for t in ts:
            (by_a if t.assisted else by_u).setdefault(t.participant, []).append(t.quality)
        paired = sorted(set(by_u) & set(by_a))
        pu = [float(np.mean(by_u[p])) for p in paired]
        pa = [float(np.mean(by_a[p])) for p in paired]
        p_t, p_w, note = paired_tests(pu, pa)
        mean_u, std_u = _mean_std(u)
        mean_a, std_a = _mean_std(a)
        change = change_pct(grasp, mean_u, mean_a)
        if not u or not a:
            note.append("no " + ("unassisted" if not u else "assisted") + " trials")
        elif math.isnan(change):
            note.append("the unassisted mean quality is 0: change undefined")
        lo, hi = bootstrap_ci(grasp, by_u, by_a, seed)
        rows.append({"object": label, "grasp": grasp, "n": len(paired), "mean_unassisted": mean_u,
                     "std_unassisted": std_u, "mean_assisted": mean_a, "std_assisted": std_a,
                     "change_pct": change, "ci_low": lo, "ci_high": hi, "p_ttest": p_t,
                     "p_wilcoxon": p_w, "trials_unassisted": len(u), "trials_assisted": len(a),
                     "object_name": ts[0].object, "mu": ts[0].mu})
        for p, x, y in zip(paired, pu, pa):
            people_rows.append({"object": label, "grasp": grasp, "participant": p, "mean_unassisted": x,
                                "mean_assisted": y, "change_pct": change_pct(grasp, x, y)})
        if note:
            notes[(label, grasp)] = note
    return rows, people_rows, notes


# ---------------------------------------------------------------------------------------------
# Output


def _fmt(x, spec=".6g") -> str:
    return "" if isinstance(x, float) and math.isnan(x) else format(x, spec) if isinstance(x, float) else str(x)


def csv_text(columns, rows) -> str:
    lines = [",".join(columns)]
    for r in rows:
        cells = [_fmt(r[c]) for c in columns]
        lines.append(",".join(f'"{c}"' if ("," in c or '"' in c) else c for c in cells))
    return "\n".join(lines) + "\n"


def summary_markdown(rows, notes, excluded, source: str) -> str:
    """The paper's Table 6 layout: per object and grasp type the mean quality before and after
    assistance and the performance change, here with the spread, the interval and the tests."""
    def f(x, spec):
        return "-" if isinstance(x, float) and math.isnan(x) else format(x, spec)

    out = [f"# Study summary", "", f"Trials: `{source}`. Quality in N (power: epsilon, higher is better; "
           "precision: the precision measure, lower is better). Change: positive = better with "
           "assistance (power 100 (A - U) / U, precision 100 (U - A) / U). n: participants with "
           "trials in both conditions (the paired tests are over their per-participant means); "
           "CI: 95% bootstrap over participants.", "",
           "| Object | Grasp type | n | Trials U / A | Before (U) mean ± std | After (A) mean ± std "
           "| Performance change [%] | 95% CI [%] | p (t-test) | p (Wilcoxon) |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['object']} | {r['grasp']} | {r['n']} | {r['trials_unassisted']} / {r['trials_assisted']} "
                   f"| {f(r['mean_unassisted'], '.4g')} ± {f(r['std_unassisted'], '.2g')} "
                   f"| {f(r['mean_assisted'], '.4g')} ± {f(r['std_assisted'], '.2g')} "
                   f"| {f(r['change_pct'], '+.1f')} | {f(r['ci_low'], '+.1f')} to {f(r['ci_high'], '+.1f')} "
                   f"| {f(r['p_ttest'], '.3g')} | {f(r['p_wilcoxon'], '.3g')} |")
    if notes:
        out += ["", "Notes:", ""]
        out += [f"- {label}, {grasp}: {n}" for (label, grasp), ns in notes.items() for n in ns]
    if excluded is not None:
        out += ["", f"Outliers excluded (Tukey's 1.5 IQR fences per object x grasp x mu x condition): "
                f"{len(excluded)} trial(s), listed in excluded.csv."]
    return "\n".join(out) + "\n"


def _png(fig) -> bytes:
    import io

    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def plot_participants(people_rows, rows) -> bytes:
    """The paper's Figure 11: per participant, mean quality without and with assistance."""
    import matplotlib.pyplot as plt

    n = max(len(rows), 1)
    cols = min(n, 3)
    fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(4.2 * cols, 3.2 * ((n + cols - 1) // cols)),
                             squeeze=False)
    for ax, r in zip(axes.flat, rows):
        ps = [p for p in people_rows if p["object"] == r["object"] and p["grasp"] == r["grasp"]]
        x = np.arange(len(ps))
        ax.bar(x - 0.2, [p["mean_unassisted"] for p in ps], 0.4, label="without assistance")
        ax.bar(x + 0.2, [p["mean_assisted"] for p in ps], 0.4, label="with assistance")
        ax.set_xticks(x, [p["participant"] for p in ps], rotation=90, fontsize=7)
        ax.set_title(f"{r['object']}, {r['grasp']}", fontsize=9)
        ax.set_ylabel("mean quality (N)" + (", lower is better" if r["grasp"] == "precision" else ""), fontsize=8)
    for ax in list(axes.flat)[len(rows):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Per participant before / after (cf. the paper's Figure 11)", fontsize=10)
    return _png(fig)


def plot_distribution(trials, grasp) -> Optional[bytes]:
    """The paper's Figures 9 (power) and 10 (precision): the distribution of each trial's
    value (its quality relative to the optimum: power q / q*, precision q* / q; 1 = the
    target, higher is better) per object, without and with assistance."""
    import matplotlib.pyplot as plt

    groups = [(label, ts) for label, g, ts in _groups(trials) if g == grasp]
    if not groups:
        return None
    fig, ax = plt.subplots(figsize=(max(4.0, 1.8 * len(groups)), 3.4))
    data, pos, ticks = [], [], []
    for i, (label, ts) in enumerate(groups):
        for k, assisted in enumerate((False, True)):
            data.append([t.value for t in ts if t.assisted == assisted] or [math.nan])
            pos.append(3 * i + k)
        ticks.append((3 * i + 0.5, label))
    parts = ax.boxplot(data, positions=pos, widths=0.8, patch_artist=True)
    for j, box in enumerate(parts["boxes"]):
        box.set_facecolor("tab:blue" if j % 2 == 0 else "tab:orange")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xticks([t for t, _ in ticks], [name for _, name in ticks], fontsize=8)
    ax.set_ylabel("value: quality relative to the optimum", fontsize=8)
    ax.set_title(f"{grasp} grasps: blue without, orange with assistance (1 = the target)", fontsize=9)
    return _png(fig)


def analyze(trials_path, out, *, exclude_outliers: bool = False, seed: int = 0, force: bool = False) -> dict:
    """Read and validate every trial, then write summary.csv, summary.md, participants.csv,
    participants.png, distribution_power.png / distribution_precision.png (the grasp types
    present) and, with exclude_outliers, excluded.csv into `out`. Nothing is written when a
    row is bad (TrialError) or a file would be replaced without `force`.

    Returns {"rows": summary rows, "notes": ..., "excluded": [...] or None, "files": [...]}.
    """
    trials = read_trials(trials_path)
    excluded = None
    if exclude_outliers:
        excluded = tukey_outliers(trials)
        drop = {id(t) for t, _, _ in excluded}
        trials = [t for t in trials if id(t) not in drop]
    rows, people, notes = summarize(trials, seed)
    files = {"summary.csv": csv_text(SUMMARY_COLUMNS, rows).encode(),
             "summary.md": summary_markdown(rows, notes, excluded, str(trials_path)).encode(),
             "participants.csv": csv_text(("object", "grasp", "participant", "mean_unassisted",
                                           "mean_assisted", "change_pct"), people).encode(),
             "participants.png": plot_participants(people, rows)}
    for g in GRASPS:
        png = plot_distribution(trials, g)
        if png is not None:
            files[f"distribution_{g}.png"] = png
    if excluded is not None:
        ex_rows = [dict(zip(TRIAL_COLUMNS, t.row()), source=t.source, line=t.line, low_fence=lo, high_fence=hi)
                   for t, lo, hi in excluded]
        for r in ex_rows:
            r["assisted"] = int(r["assisted"])
        files["excluded.csv"] = csv_text((*TRIAL_COLUMNS, "source", "line", "low_fence", "high_fence"),
                                         ex_rows).encode()
    out = check_output(out, list(files), force)
    for name, data in files.items():
        write_bytes_atomic(out / name, data)
    return {"rows": rows, "notes": notes, "excluded": excluded, "files": [str(out / n) for n in files]}
