"""Simulated operator study (docs/study.md): simulated participants grasp each object without
help (the habitual grasp of :mod:`grasp_tool.study_prior`, with placement and force noise) and
with help (aiming at the target contacts, then following the assist session's suggestions
for a number of correction steps); every trial is scored by an AssistSession. Writes
``trials.csv`` in the analysis format, deterministic for a seed, and a sweep over the
placement noise and the number of correction steps.

Needs scipy and matplotlib (the ``study`` extra): call through :func:`grasp_tool.study.simulate`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from .study import TRIAL_COLUMNS
from .study_prior import Prior, hand_site, natural_grasp
from .study_analysis import GRASPS, Trial, csv_text, summarize, _png
from .results import check_output, write_bytes_atomic

__all__ = ["Operator", "Prior", "natural_grasp", "Simulation", "simulate"]

#: The paper's objects (the built-ins).
DEFAULT_OBJECTS = ("screwdriver", "hammer", "tweezers")


@dataclass(frozen=True)
class Operator:
    """How a simulated participant behaves (units: m, N, s).

    sigma: placement noise (m); each participant's own sigma is sigma * exp(skill_spread * z).
        With help, the standard deviation of each coordinate of a fingertip around its marker,
        along the surface; without help, the habitual grasp's hand rolls about the long axis by
        an arc of that standard deviation and each finger slides along the axis by it.
    force_sigma: relative force noise: a finger presses f_max * max(0, 1 + force_sigma z).
    steps: correction steps with assistance (0: place at the target once and stop).
    compliance: fraction of the suggested displacement (and force change) a step carries out.
    motor_noise: a correction move of length L lands with noise of standard deviation
        motor_noise * L per coordinate.
    habit: standard deviation (degrees) of each participant's habitual roll of the grasp
        about the long axis.
    prior: where the participant grasps without help (:class:`grasp_tool.study_prior.Prior`).
    frame_period: nominal seconds per scored frame (the trial's duration: frames x period).
    """

    sigma: float = 0.01
    force_sigma: float = 0.1
    steps: int = 3
    compliance: float = 0.7
    motor_noise: float = 0.2
    skill_spread: float = 0.3
    habit: float = 15.0
    frame_period: float = 1.0
    prior: Prior = Prior()

    def __post_init__(self):
        for name in ("sigma", "force_sigma", "motor_noise", "skill_spread", "frame_period"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ValueError(f"{name}: expected a finite number >= 0, got {v!r}")
        if not (0 < self.compliance <= 1):
            raise ValueError(f"compliance: expected a fraction in (0, 1], got {self.compliance!r}")
        if not isinstance(self.prior, Prior):
            raise ValueError(f"prior: expected a grasp_tool.study_prior.Prior, got {type(self.prior).__name__}")
        if not (math.isfinite(self.habit) and self.habit >= 0):
            raise ValueError(f"habit: expected a finite number >= 0 (degrees), got {self.habit!r}")
        if not (isinstance(self.steps, int) and 0 <= self.steps <= 100):
            raise ValueError(f"steps: expected an integer 0..100, got {self.steps!r}")


def _tangential(z: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Rows of z without their component along the unit normals: noise along the surface
    (a finger closing onto the object lands on its closing side, off by a slide)."""
    return z - np.sum(z * normals, axis=1, keepdims=True) * normals


@dataclass
class _Target:
    session: object
    quality: float
    f_max: float


@dataclass
class Simulation:
    """A simulated study: objects (names for built-ins, or loaded objects), grasp types and
    friction coefficients; targets from ``optimize`` (contacts, budget, seed, constraints) computed once
    per object, grasp and mu and cached here."""

    objects: Sequence
    grasps: Sequence[str] = GRASPS
    mus: Sequence[float] = (0.3, 0.5)
    f_max: dict = field(default_factory=lambda: {"power": 1.0, "precision": 1.0})
    contacts: int = 3
    budget: Optional[int] = None
    seed: int = 0
    constraints: Optional[dict] = None  # of the targets' search (optimize), e.g. {"max_aperture": 0.1}
    _targets: dict = field(default_factory=dict, repr=False)
    _sites: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        from .objects import load_object

        self.objects = [load_object(o) if isinstance(o, str) else o for o in self.objects]
        for g in self.grasps:
            if g not in GRASPS:
                raise ValueError(f"grasp: expected power or precision, got {g!r}")
            f = self.f_max.get(g)
            if not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
                raise ValueError(f"f_max for {g}: expected a finite number > 0 (N), got {f!r}")
        for mu in self.mus:
            if not (math.isfinite(mu) and mu >= 0):
                raise ValueError(f"mu: expected a finite number >= 0, got {mu!r}")

    def target(self, oi: int, grasp: str, mu: float) -> _Target:
        """The optimal grasp (once per object, grasp and mu) and its assist session."""
        key = (oi, grasp, mu)
        if key not in self._targets:
            from .assist import AssistSession
            from .search import optimize

            obj = self.objects[oi]
            res = optimize(obj, contacts=self.contacts, mu=mu, grasp=grasp, seed=self.seed,
                           budget=self.budget, f_max=self.f_max[grasp], constraints=self.constraints)
            if not res.found:
                raise ValueError(f"{obj.name}: optimize found no force-closure {grasp} grasp at mu {mu:g}")
            session = AssistSession(obj, res, grasp=grasp, mu=mu, f_max=self.f_max[grasp])
            self._targets[key] = _Target(session, session.target_quality, self.f_max[grasp])
        return self._targets[key]

    def trial(self, op: Operator, oi: int, grasp: str, mu: float, participant: int, number: int,
              assisted: bool) -> Trial:
        """One scored trial; its random draws depend only on (seed, object, grasp, mu,
        participant, trial, condition), so runs with other settings share them."""
        tgt = self.target(oi, grasp, mu)
        session, f_max = tgt.session, tgt.f_max
        n = session.fingers
        who = np.random.default_rng([self.seed, participant, 7])
        skill = math.exp(op.skill_spread * who.standard_normal())
        roll = math.radians(op.habit) * who.standard_normal()
        rng = np.random.default_rng([self.seed, oi, GRASPS.index(grasp), int(round(mu * 1000)),
                                     participant, number, int(assisted)])
        sigma = op.sigma * skill
        forces = f_max * np.maximum(0.0, 1.0 + op.force_sigma * rng.standard_normal(n))
        if assisted:  # each fingertip aims at its marker and lands off it along the surface
            at_aim = session.update(session.target_points, forces)
            raw = at_aim.points + sigma * _tangential(rng.standard_normal((n, 3)), at_aim.normals)
        else:  # the habitual grasp; the noise rolls the hand and slides the fingers along the axis
            key = (oi, grasp, op.prior)
            if key not in self._sites:
                self._sites[key] = hand_site(self.objects[oi], grasp, op.prior)
            site = self._sites[key]
            z = rng.standard_normal(n + 1)
            raw = natural_grasp(self.objects[oi], n, grasp, op.prior, roll + sigma * z[0] / site.half_width,
                                sigma * z[1:], site)
        frame = self._place(session, raw, forces)
        frames = 1
        for _ in range(op.steps if assisted else 0):
            move = np.array([op.compliance * s.displacement for s in frame.suggestions])
            lengths = np.linalg.norm(move, axis=1, keepdims=True)
            noise = _tangential(rng.standard_normal((n, 3)), frame.normals)
            raw = frame.points + move + op.motor_noise * lengths * noise
            forces = np.maximum(0.0, forces + op.compliance * np.array([s.force_change for s in frame.suggestions]))
            frame = self._place(session, raw, forces)
            frames += 1
        return Trial(participant=f"P{participant + 1:02d}", object=self.objects[oi].name, grasp=grasp,
                     mu=float(mu), assisted=assisted, trial=number + 1, quality=float(frame.quality),
                     value=float(frame.value), duration=frames * op.frame_period)

    @staticmethod
    def _place(session, raw, forces):
        """Fingertips put onto the surface (the session's nearest points), then scored."""
        projected = session.update(raw, forces)
        if projected.error:
            raise RuntimeError(f"simulated frame rejected: {projected.error}")
        frame = session.update(projected.points, forces)
        if frame.error:
            raise RuntimeError(f"simulated frame rejected: {frame.error}")
        return frame

    def run(self, op: Operator, participants: int, trials: int, conditions=(False, True)) -> list:
        """Every trial: objects x grasps x mus x participants x conditions x trials."""
        return [self.trial(op, oi, g, mu, p, k, a) for oi in range(len(self.objects)) for g in self.grasps
                for mu in self.mus for p in range(participants) for a in conditions for k in range(trials)]


def _trials_csv(trials) -> str:
    rows = []
    for t in trials:
        r = dict(zip(TRIAL_COLUMNS, t.row()))
        r["assisted"] = int(r["assisted"])
        rows.append(r)
    return csv_text(TRIAL_COLUMNS, rows)


def sweep(sim: Simulation, op: Operator, sigmas, steps_list, participants: int, trials: int) -> list:
    """change_pct per object, grasp and mu for every (sigma, steps); the unassisted trials
    depend on sigma only and are reused across the steps."""
    from dataclasses import replace

    rows = []
    for sigma in sigmas:
        base = sim.run(replace(op, sigma=sigma), participants, trials, conditions=(False,))
        for steps in steps_list:
            helped = sim.run(replace(op, sigma=sigma, steps=steps), participants, trials, conditions=(True,))
            summary, _, _ = summarize(base + helped, sim.seed)
            for r in summary:
                rows.append({"sigma": sigma, "steps": steps, "object": r["object_name"], "grasp": r["grasp"],
                             "mu": r["mu"], "mean_unassisted": r["mean_unassisted"],
                             "mean_assisted": r["mean_assisted"], "change_pct": r["change_pct"],
                             "ci_low": r["ci_low"], "ci_high": r["ci_high"]})
    return rows


def plot_sweep(rows) -> bytes:
    """change_pct against sigma, one line per (steps, mu), one panel per grasp and object."""
    import matplotlib.pyplot as plt

    panels = sorted({(r["grasp"], r["object"]) for r in rows}, key=lambda k: (GRASPS.index(k[0]), k[1]))
    objs = sorted({o for _, o in panels})
    grasps = [g for g in GRASPS if any(p[0] == g for p in panels)]
    fig, axes = plt.subplots(len(grasps), len(objs), figsize=(3.6 * len(objs), 3.0 * len(grasps)), squeeze=False)
    for (g, o) in panels:
        ax = axes[grasps.index(g)][objs.index(o)]
        for steps in sorted({r["steps"] for r in rows}):
            for mu in sorted({r["mu"] for r in rows}):
                pts = sorted((r["sigma"], r["change_pct"]) for r in rows
                             if r["grasp"] == g and r["object"] == o and r["steps"] == steps and r["mu"] == mu)
                ax.plot([1000 * s for s, _ in pts], [c for _, c in pts], marker="o",
                        ls="-" if mu == max(r["mu"] for r in rows) else "--", label=f"{steps} steps, mu {mu:g}")
        ax.axhline(0.0, color="k", lw=0.6)
        if g == "power":  # changes over orders of magnitude when unassisted grasps barely hold
            ax.set_yscale("symlog", linthresh=100.0)
        ax.set_title(f"{o}, {g}", fontsize=9)
        ax.set_xlabel("placement noise sigma (mm)", fontsize=8)
        ax.set_ylabel("change with assistance (%)", fontsize=8)
    axes[0][0].legend(fontsize=6)
    return _png(fig)


def simulate(out, *, objects=None, participants: int = 14, trials: int = 5, operator: Optional[Operator] = None,
             grasps=GRASPS, mus=(0.3, 0.5), f_max=None, contacts: int = 3, budget: Optional[int] = None,
             seed: int = 0, sweep_sigmas=(0.0, 0.005, 0.01, 0.02), sweep_steps=(0, 1, 3),
             sweep_participants: Optional[int] = None, force: bool = False) -> dict:
    """Run the simulated study and write ``trials.csv`` (the analysis format) and, unless
    `sweep_sigmas` or `sweep_steps` is empty, ``sweep.csv`` and ``sweep.png`` into `out`.
    objects: built-in names or loaded objects (default the paper's three). f_max: N per grasp
    type, {"power": .., "precision": ..} (default 1 N each).

    Returns {"trials": [...], "sweep": rows, "files": [...]}.
    """
    for name, v, lo in (("participants", participants, 1), ("trials", trials, 1), ("contacts", contacts, 3)):
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
            raise ValueError(f"{name}: expected an integer >= {lo}, got {v!r}")
    op = operator or Operator()
    sim = Simulation(list(objects or DEFAULT_OBJECTS), grasps=tuple(grasps), mus=tuple(mus),
                     f_max=dict({"power": 1.0, "precision": 1.0}, **(f_max or {})), contacts=contacts,
                     budget=budget, seed=seed)
    names = ["trials.csv"] + (["sweep.csv", "sweep.png"] if len(sweep_sigmas) and len(sweep_steps) else [])
    out = check_output(out, names, force)
    result = sim.run(op, participants, trials)
    files = {"trials.csv": _trials_csv(result).encode()}
    rows = []
    if len(names) > 1:
        rows = sweep(sim, op, sweep_sigmas, sweep_steps, sweep_participants or participants, trials)
        files["sweep.csv"] = csv_text(("sigma", "steps", "object", "grasp", "mu", "mean_unassisted",
                                       "mean_assisted", "change_pct", "ci_low", "ci_high"), rows).encode()
        files["sweep.png"] = plot_sweep(rows)
    for name, data in files.items():
        write_bytes_atomic(out / name, data)
    return {"trials": result, "sweep": rows, "files": [str(out / n) for n in files]}
