"""The operator study (issue 15): analysis against hand-computed statistics, validation of
trial files with line numbers, session logs read back, and the simulated operator."""
import csv
import io
import json
import math
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from scipy import stats

import grasp_tool
from grasp_tool import study
from grasp_tool.cli import main
from grasp_tool.study_analysis import read_trials, summarize, TrialError, tukey_outliers
from grasp_tool.study_simulation import Operator, Prior, Simulation, natural_grasp

HEADER = "participant,object,grasp,mu,assisted,trial,quality,value,duration\n"


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


# Three participants, two trials each way, power; per-participant means are easy by hand.
POWER = {  # participant: (unassisted trials, assisted trials)
    "A": ([0.10, 0.20], [0.30, 0.30]),
    "B": ([0.20, 0.20], [0.25, 0.35]),
    "C": ([0.30, 0.10], [0.20, 0.30]),
}
# Precision: lower is better; per-participant assisted means drop by 0.1, 0.2, 0.4.
PRECISION = {"A": ([1.0], [0.9]), "B": ([1.2], [1.0]), "C": ([1.4], [1.0])}


def trial_file(tmp_path):
    lines = [HEADER]
    for grasp, data in (("power", POWER), ("precision", PRECISION)):
        for p, (u, a) in data.items():
            for assisted, qs in ((0, u), ("true", a)):
                for k, q in enumerate(qs, start=1):
                    lines.append(f"{p},cube,{grasp},0.5,{assisted},{k},{q},{q},3.5\n")
    return write(tmp_path, "trials.csv", "".join(lines))


def test_summary_matches_hand_computation(tmp_path):
    rows, people, notes = summarize(read_trials(trial_file(tmp_path)), seed=1)
    power, precision = rows
    assert (power["object"], power["grasp"], power["n"]) == ("cube", "power", 3)
    u = [0.10, 0.20, 0.20, 0.20, 0.30, 0.10]
    a = [0.30, 0.30, 0.25, 0.35, 0.20, 0.30]
    mu_u, mu_a = sum(u) / 6, sum(a) / 6  # 0.18333, 0.28333
    sd_u = math.sqrt(sum((x - mu_u) ** 2 for x in u) / 5)
    assert power["mean_unassisted"] == pytest.approx(mu_u, rel=1e-12)
    assert power["mean_assisted"] == pytest.approx(mu_a, rel=1e-12)
    assert power["std_unassisted"] == pytest.approx(sd_u, rel=1e-12)
    assert power["change_pct"] == pytest.approx(100 * (mu_a - mu_u) / mu_u, rel=1e-12)  # +54.5%
    # Paired over participant means: differences 0.15, 0.10, 0.05 -> mean 0.1, sd 0.05.
    d = np.array([0.15, 0.10, 0.05])
    t = d.mean() / (0.05 / math.sqrt(3))
    assert power["p_ttest"] == pytest.approx(2 * stats.t.sf(t, 2), rel=1e-9)
    # Wilcoxon, exact: all three differences positive, W = 0, p = 2 / 2^3.
    assert power["p_wilcoxon"] == pytest.approx(0.25, rel=1e-12)
    assert power["ci_low"] <= power["change_pct"] <= power["ci_high"]
    # Precision: lower is better, so a drop of the mean is a positive change.
    assert precision["change_pct"] == pytest.approx(100 * (1.2 - 0.9667) / 1.2, rel=1e-3)
    assert precision["change_pct"] > 0
    dp = np.array([-0.1, -0.2, -0.4])
    tp = dp.mean() / (dp.std(ddof=1) / math.sqrt(3))
    assert precision["p_ttest"] == pytest.approx(2 * stats.t.sf(abs(tp), 2), rel=1e-9)
    assert {p["participant"] for p in people} == {"A", "B", "C"}
    assert not notes


def test_undefined_tests_are_nan_with_a_note(tmp_path):
    text = HEADER + "".join(f"{p},cube,power,0.5,{a},1,{q},1,1\n"
                            for p, a, q in (("A", 0, 0.25), ("A", 1, 0.5), ("B", 0, 0.75), ("B", 1, 1.0),
                                            ("C", 0, 0.5)))
    text += "A,ball,power,0.5,0,1,0.2,1,1\nA,ball,power,0.5,1,1,0.3,1,1\n"
    rows, _, notes = summarize(read_trials(write(tmp_path, "t.csv", text)))
    cube, ball = (r for r in rows if r["object"] == "cube"), (r for r in rows if r["object"] == "ball")
    cube, ball = next(cube), next(ball)
    assert cube["n"] == 2 and math.isnan(cube["p_ttest"])  # both differences 0.25
    assert any("same" in n for n in notes[("cube", "power")])
    assert cube["p_wilcoxon"] == pytest.approx(0.5)  # exact, n = 2, both positive
    assert ball["n"] == 1 and math.isnan(ball["p_ttest"]) and math.isnan(ball["p_wilcoxon"])
    assert math.isnan(ball["ci_low"])


def test_analyze_writes_the_table_and_plots(tmp_path):
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["study", "analyze", str(trial_file(tmp_path)), "--out", str(out)])
    assert r.exit_code == 0, r.output
    with open(out / "summary.csv") as f:
        got = list(csv.reader(f))
    assert got[0] == list(study.SUMMARY_COLUMNS)
    assert [row[:3] for row in got[1:]] == [["cube", "power", "3"], ["cube", "precision", "3"]]
    md = (out / "summary.md").read_text()
    assert "| cube | power | 3 | 6 / 6 |" in md and "+54.5" in md
    for name in ("participants.png", "distribution_power.png", "distribution_precision.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # A second run does not replace them silently.
    r = CliRunner().invoke(main, ["study", "analyze", str(trial_file(tmp_path)), "--out", str(out)])
    assert r.exit_code == 2 and "--force" in r.output


@pytest.mark.parametrize("line, field, bad", [
    ("B,cube,power,0.5,maybe,1,0.2,1,1", "assisted", "maybe"),
    ("B,cube,grip,0.5,1,1,0.2,1,1", "grasp", "grip"),
    ("B,cube,power,0.5,1,1,-0.2,1,1", "quality", "-0.2"),
    ("B,cube,power,0.5,1,1,nan,1,1", "quality", "nan"),
    ("B,cube,power,0.5,1,x,0.2,1,1", "trial", "x"),
    (",cube,power,0.5,1,1,0.2,1,1", "participant", ""),
])
def test_bad_row_names_file_line_and_field(tmp_path, line, field, bad):
    good = "A,cube,power,0.5,0,1,0.1,1,1\n"
    path = write(tmp_path, "t.csv", HEADER + good + "\n" + good.replace("0,1,0.1", "1,1,0.1") + line + "\n")
    with pytest.raises(TrialError, match=rf"t\.csv:5: field '{field}': expected .*got '{bad}'"):
        read_trials(path)
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["study", "analyze", str(path), "--out", str(out)])
    assert r.exit_code == 2 and "t.csv:5" in r.output
    assert not out.exists()


def test_jsonl_rows_and_duplicates(tmp_path):
    rec = {"participant": "A", "object": "cube", "grasp": "power", "mu": 0.5, "assisted": False,
           "trial": 1, "quality": 0.1, "value": 0.5, "duration": 2}
    text = json.dumps(rec) + "\n" + json.dumps(dict(rec, assisted=True)) + "\n"
    assert [t.assisted for t in read_trials(write(tmp_path, "t.jsonl", text))] == [False, True]
    with pytest.raises(TrialError, match=r"t\.jsonl:3: field 'trial': .* also on line 1"):
        read_trials(write(tmp_path, "t.jsonl", text + json.dumps(rec) + "\n"))
    with pytest.raises(TrialError, match=r"t\.jsonl:2: field 'speed': unknown"):
        read_trials(write(tmp_path, "t.jsonl", text.splitlines()[0] + "\n" + json.dumps(dict(rec, speed=1)) + "\n"))
    with pytest.raises(TrialError, match=r"t\.jsonl:1: field 'mu': expected"):
        read_trials(write(tmp_path, "t.jsonl", '{"participant": "A", "object": "c", "grasp": "power", '
                          '"mu": NaN, "assisted": 1, "trial": 1, "quality": 1, "value": 1, "duration": 1}\n'))


def test_outliers_tukey(tmp_path):
    qs = [0.20, 0.21, 0.22, 0.23, 0.24, 0.90]  # Q1 0.2125, Q3 0.2375: 0.90 is beyond Q3 + 1.5 IQR
    text = HEADER + "".join(f"P{k},cube,power,0.5,0,1,{q},1,1\nP{k},cube,power,0.5,1,1,{q + 0.1},1,1\n"
                            for k, q in enumerate(qs))
    path = write(tmp_path, "t.csv", text)
    ex = tukey_outliers(read_trials(path))
    assert [(t.participant, t.assisted, t.line) for t, _, _ in ex] == [("P5", False, 12), ("P5", True, 13)]
    out = tmp_path / "out"
    r = CliRunner().invoke(main, ["study", "analyze", str(path), "--out", str(out), "--exclude-outliers"])
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(io.StringIO((out / "excluded.csv").read_text())))
    assert [(x["participant"], x["line"]) for x in rows] == [("P5", "12"), ("P5", "13")]
    assert next(csv.DictReader(io.StringIO((out / "summary.csv").read_text())))["n"] == "5"


@pytest.fixture(scope="module")
def screwdriver_target():
    obj = grasp_tool.load_object("screwdriver")
    return obj, grasp_tool.optimize(obj, mu=0.5, grasp="power", budget=400, seed=0)


def test_session_logs_read_back(tmp_path, screwdriver_target):
    from grasp_tool import assist_stream
    from grasp_tool.results import object_entry

    obj, res = screwdriver_target
    session = grasp_tool.AssistSession(obj, res)
    pts = session.target_points
    header = assist_stream.header(session, object_entry(obj, name="screwdriver"), "test", "0")
    off = pts + np.array([0.0, 0.004, 0.0])

    def log(name, frames):
        lines = [json.dumps(f) for f in frames]
        with open(tmp_path / name, "w") as f:
            assist_stream.run(session, lines, io.StringIO(), log=f, header=header)

    frame = {"points": pts.tolist(), "forces": [1.0] * len(pts)}
    log("P07_assisted_2.jsonl", [dict(frame, points=off.tolist(), t=10.0), dict(frame, t=11.0, id="mark"),
                                 dict(frame, points=off.tolist(), t=14.5), "not a frame"])
    log("P07_unassisted_1.jsonl", [dict(frame, points=off.tolist(), forces=[0.5] * len(pts), t=3.0)])
    trials = sorted(read_trials(tmp_path), key=lambda t: t.assisted)
    u, a = trials
    assert (a.participant, a.object, a.grasp, a.mu, a.assisted, a.trial) == ("P07", "screwdriver", "power", 0.5, True, 2)
    assert a.quality == pytest.approx(session.target_quality, rel=1e-9)  # the marked frame, line 3
    assert a.line == 3 and a.duration == pytest.approx(1.0)
    expect = session.update(off, [0.5] * len(pts))
    assert u.quality == pytest.approx(expect.quality, rel=1e-12) and u.value == pytest.approx(expect.value)
    assert u.duration == 0.0
    (tmp_path / "P07_unassisted_1.jsonl").rename(tmp_path / "P07-unassisted.jsonl")
    with pytest.raises(TrialError, match="P07-unassisted.jsonl:1: field 'file name'"):
        read_trials(tmp_path)


def small_sim(seed=0):
    return Simulation(["screwdriver"], grasps=("power",), mus=(0.5,), budget=400, seed=seed)


def test_simulation_reproducible_for_a_seed(tmp_path):
    kw = dict(objects=["screwdriver"], participants=2, trials=2, grasps=("power",), mus=(0.5,), budget=400,
              operator=Operator(steps=1), sweep_sigmas=(0.0, 0.01), sweep_steps=(0, 1))
    a = study.simulate(tmp_path / "a", seed=3, **kw)
    b = study.simulate(tmp_path / "b", seed=3, **kw)
    c = study.simulate(tmp_path / "c", seed=4, **kw)
    assert (tmp_path / "a" / "trials.csv").read_bytes() == (tmp_path / "b" / "trials.csv").read_bytes()
    assert (tmp_path / "a" / "sweep.csv").read_bytes() == (tmp_path / "b" / "sweep.csv").read_bytes()
    assert [t.quality for t in a["trials"]] != [t.quality for t in c["trials"]]
    assert len(a["trials"]) == 2 * 2 * 2 and len(a["sweep"]) == 4
    back = read_trials(tmp_path / "a" / "trials.csv")  # the analysis reads what simulate writes
    assert [t.quality for t in back] == pytest.approx([t.quality for t in a["trials"]], rel=1e-5)


def test_zero_noise_with_assistance_reaches_the_target():
    sim = small_sim()
    target = sim.target(0, "power", 0.5)
    exact = Operator(sigma=0.0, force_sigma=0.0, motor_noise=0.0, steps=2)
    # Far off the target (2 cm noise) but a full correction step with no motor noise: on target.
    corrected = Operator(sigma=0.02, force_sigma=0.0, motor_noise=0.0, compliance=1.0, steps=1)
    uncorrected = Operator(sigma=0.02, force_sigma=0.0, motor_noise=0.0, steps=0)
    for p in range(3):
        for op in (exact, corrected):
            t = sim.trial(op, 0, "power", 0.5, p, 0, True)
            assert t.quality == pytest.approx(target.quality, rel=1e-9)
            assert t.value == pytest.approx(1.0, rel=1e-9)
        assert sim.trial(uncorrected, 0, "power", 0.5, p, 0, True).quality < 0.99 * target.quality
    # Without assistance the noise-free operator grasps at the prior, not the optimum.
    prior = sim.trial(exact, 0, "power", 0.5, 0, 0, False)
    assert prior.quality < 0.99 * target.quality


def _axis_frame(obj):
    s = np.asarray(obj.samples.points)
    c = s.mean(0)
    axis = np.linalg.svd(s - c)[2][0]
    return c, axis


def _radial(pts, c, axis):
    rel = pts - c
    return rel - np.outer(rel @ axis, axis)


def test_prior_power_wraps_the_screwdriver_handle():
    obj = grasp_tool.load_object("screwdriver")  # handle 30 mm across, shaft 6 mm (docs/objects.md)
    prior = Prior()
    pts = natural_grasp(obj, 3, "power", prior)
    c, axis = _axis_frame(obj)
    radial = _radial(pts, c, axis)
    assert np.linalg.norm(radial, axis=1) == pytest.approx([0.015] * 3, abs=0.0015)  # on the handle, not the shaft
    along = (pts - c) @ axis
    handle = (np.asarray(obj.samples.points) - c) @ axis
    handle = handle[np.linalg.norm(_radial(np.asarray(obj.samples.points), c, axis), axis=1) > 0.01]
    assert abs(along[0] - 0.5 * (handle.min() + handle.max())) < 0.006  # thumb at the handle's middle
    assert abs(along[2] - along[1]) == pytest.approx(prior.span, abs=0.002)
    for k in (1, 2):  # the fingers oppose the thumb across the handle
        cos = radial[0] @ radial[k] / np.linalg.norm(radial[0]) / np.linalg.norm(radial[k])
        assert math.degrees(math.acos(np.clip(cos, -1, 1))) == pytest.approx(180, abs=4)


def test_prior_power_holds_the_hammer_by_its_handle_not_its_head():
    obj = grasp_tool.load_object("hammer")  # handle along y, head at its +y end (docs/objects.md)
    pts = natural_grasp(obj, 3, "power", Prior())
    v = np.asarray(obj.vertices)
    head = v[:, 1].max() - 0.032  # the head is 32 mm along y
    assert (pts[:, 1] < head - 0.02).all()
    assert (np.abs(pts[:, 0]) < 0.016).all()  # across the handle (30 mm in x), not on the head's arms


def test_prior_precision_pinches_through_the_centre_of_mass():
    for name in ("screwdriver", "hammer", "tweezers"):
        obj = grasp_tool.load_object(name)
        pts = natural_grasp(obj, 3, "precision", Prior())
        c, axis = _axis_frame(obj)
        along = (pts - c) @ axis - (np.zeros(3) - c) @ axis  # relative to the centre of mass
        assert abs(along[0]) < 0.003, name
        assert np.abs(along[1:]) == pytest.approx([Prior().pinch / 2] * 2, abs=0.003), name


@pytest.mark.parametrize("name,share", [("screwdriver", 0.6), ("hammer", 0.15)])
def test_prior_power_grasps_are_force_closure_without_noise(name, share):
    # A habitual grasp must hold the object: at zero placement and force noise every
    # participant's no-help power grasp (they differ in the roll they hold it at) is force closure
    # and reaches a fair share of the optimum (measured with these budget-400 targets:
    # screwdriver 69%, hammer 19%; the previous prior, at the middle of the length, gave 18% and
    # 10% at mu 0.5). The tweezers are left out: three point contacts pinching one 2-4 mm
    # prong are nearly collinear (docs/study.md).
    sim = Simulation([name], grasps=("power",), mus=(0.3,), budget=400)
    exact = Operator(sigma=0.0, force_sigma=0.0)
    target = sim.target(0, "power", 0.3).quality
    q = np.array([sim.trial(exact, 0, "power", 0.3, p, 0, False).quality for p in range(8)])
    assert (q > 0).all(), q
    assert np.median(q) > share * target, (q, target)


def test_prior_power_mostly_holds_under_noise():
    # With 1 cm of placement noise most no-help power grasps stay force closure (the hand rolls
    # and the fingers slide along the handle; they still close in opposition).
    sim = Simulation(["screwdriver"], grasps=("power",), mus=(0.3,), budget=400)
    trials = sim.run(Operator(sigma=0.01), 6, 3, conditions=(False,))
    assert np.mean([t.quality > 0 for t in trials]) >= 0.8


def test_prior_rejects_bad_parameters():
    with pytest.raises(ValueError, match="prior max_width: expected > 0"):
        Prior(max_width=0.0)
    with pytest.raises(ValueError, match="prior span: expected a finite number >= 0"):
        Prior(span=float("nan"))
    with pytest.raises(ValueError, match="prior: expected a grasp_tool.study_prior.Prior"):
        Operator(prior={"span": 0.05})
    with pytest.raises(ValueError, match="grasp: expected 'power' or 'precision', got 'pinch'"):
        natural_grasp(grasp_tool.load_object("hammer"), 3, "pinch")


def test_f_max_scales_quality_not_the_change():
    base = Simulation(["hammer"], grasps=("power",), mus=(0.5,), budget=400)
    strong = Simulation(["hammer"], grasps=("power",), mus=(0.5,), budget=400, f_max={"power": 10.0})
    op = Operator(sigma=0.002, steps=1)
    a, b = base.run(op, 3, 1), strong.run(op, 3, 1)
    assert any(t.quality > 0 for t in a if not t.assisted)
    assert [10 * t.quality for t in a] == pytest.approx([t.quality for t in b], rel=1e-6)
    assert summarize(a)[0][0]["change_pct"] == pytest.approx(summarize(b)[0][0]["change_pct"], rel=1e-6)


def test_missing_extra_is_a_clear_error(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ValueError, match=r"needs matplotlib: pip install 'grasp-tool\[study\]'"):
        study.analyze(trial_file(tmp_path), tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_simulate_command_rejects_bad_options(tmp_path):
    r = CliRunner().invoke(main, ["study", "simulate", "--out", str(tmp_path / "o"), "--sweep-steps", "1.5"])
    assert r.exit_code == 2 and "--sweep-steps" in r.output
    r = CliRunner().invoke(main, ["study", "simulate", "--out", str(tmp_path / "o"), "--sigma", "-1"])
    assert r.exit_code == 2


def test_simulate_command_on_a_mesh_file(tmp_path, ycb_dir):
    out = tmp_path / "o"
    r = CliRunner().invoke(main, ["study", "simulate", "--out", str(out), "--mesh", str(ycb_dir / "048_hammer.stl"),
                                  "--units", "m", "--participants", "2", "--trials", "1", "--mu", "0.5",
                                  "--budget", "300", "--sweep-sigma", "", "--seed", "2"])
    assert r.exit_code == 0, r.output
    rows = list(csv.DictReader(io.StringIO((out / "trials.csv").read_text())))
    assert len(rows) == 2 * 2 * 2  # participants x grasp types x conditions
    assert {x["object"] for x in rows} == {"048_hammer"} and {x["grasp"] for x in rows} == {"power", "precision"}
    assert not (out / "sweep.csv").exists()
