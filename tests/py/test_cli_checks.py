"""The command line as a new user meets it (issue 16): help and messages, grasp files checked
against the mesh, precision-grasp spacing, finger forces and loads."""
import itertools
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import grasp_tool
from grasp_tool import cli, cli_checks

from conftest import YCB
from test_cli import FAST, HANDLE_GRASP, invoke, one_line_error, run

ROOT = Path(__file__).resolve().parents[2]


def pair_distances(points):
    p = np.asarray(points, float)
    return [float(np.linalg.norm(p[i] - p[j])) for i, j in itertools.combinations(range(len(p)), 2)]


# ---------------------------------------------------------------------------------------------
# Help, error prefix, budget spelling, completion


def test_bare_command_prints_the_help():
    proc = run([])
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""
    assert proc.stdout == run(["--help"]).stdout
    assert proc.stdout.startswith("Usage: grasp-tool") and "optimize" in proc.stdout


def test_one_error_prefix():
    for args in (["optimize", "--bogus"], ["nope"], ["evaluate", "--object", "hammer"]):
        line = one_line_error(invoke(args).stderr)
        assert line.startswith("grasp-tool: error: "), line
    line = one_line_error(run(["optimize", "--object", "hammer", "--contacts", "9"]).stderr)
    assert line.startswith("grasp-tool: error: ") and "(see grasp-tool optimize --help)" in line


def test_budget_help_is_spelled_for_a_user():
    text = " ".join(invoke(["optimize", "--help"]).stdout.split())
    assert "--budget N|Ss" in text and "5000" in text and "(2s)" in text
    assert "SECONDSS" not in text


def test_shell_completion_works_and_is_documented():
    env = {**os.environ, "_GRASP_TOOL_COMPLETE": "bash_source"}
    proc = run([], env=env)
    assert proc.returncode == 0 and "_grasp_tool_completion" in proc.stdout
    assert "_GRASP_TOOL_COMPLETE=bash_source grasp-tool" in (ROOT / "docs" / "cli.md").read_text()


def test_size_warning_names_the_command_line_option():
    big = grasp_tool.load_object(str(YCB / "048_hammer.stl"), units="mm", samples=0)
    (w,) = [w for w in big.warnings if "implausible" in w]
    assert "units='m' in Python" in w and "--units m on the command line" in w


def test_a_text_file_named_stl_is_not_an_stl(tmp_path):
    mesh = tmp_path / "notes.stl"
    mesh.write_text("these are my notes about the hammer, not a mesh at all\n" * 20)
    line = one_line_error(invoke(["optimize", "--mesh", str(mesh), "--out", str(tmp_path / "o"), *FAST]).stderr)
    assert "notes.stl" in line and "not an STL file" in line and "declares" not in line


# ---------------------------------------------------------------------------------------------
# Friction lists and labels


@pytest.mark.parametrize("text", ["0.3,,0.5", "0.3,", ",0.5"])
def test_empty_mu_item_is_an_error(text):
    result = invoke(["optimize", "--object", "screwdriver", "--mu", text])
    assert result.exit_code == 2 and "empty item" in one_line_error(result.stderr)


def test_mu_values_that_print_alike_get_their_own_files():
    mus = cli.MuList().convert("0.3,0.30000000001,0.5", None, None)
    assert len(mus) == 3
    stems = cli._scene_names("x", ["power"], mus)
    assert len(set(stems.values())) == 3 and stems[("power", 0.5)] == "x_power_mu0.5"
    files = cli._planned_files("x", ["power", "precision"], mus, True)
    assert len(files) == len(set(files))
    assert cli_checks.mu_labels([0.3, 0.30000000001]) == {0.3: "0.3", 0.30000000001: "0.30000000001"}


# ---------------------------------------------------------------------------------------------
# Grasp files: unknown keys, the mesh they belong to, contacts on the surface


@pytest.fixture(scope="module")
def power_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "out"
    result = invoke(["optimize", "--object", "screwdriver", "--out", str(out), "--no-visuals", *FAST])
    assert result.exit_code == 0, result.output
    return out / "result.json"


def test_unknown_keys_are_named(tmp_path, power_run):
    grasp = tmp_path / "g.json"
    grasp.write_text(json.dumps({"contacts": HANDLE_GRASP, "targett": {"grasp": "power", "quality": 1}}))
    line = one_line_error(invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp)]).stderr)
    assert "unknown key 'targett'" in line
    doc = json.loads(power_run.read_text())
    doc["results"][0]["contacts"][1]["positon"] = [0, 0, 0]
    bad = tmp_path / "result.json"
    bad.write_text(json.dumps(doc))
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(bad)])
    assert result.exit_code == 2
    line = one_line_error(result.stderr)
    assert "results/0/contacts/1" in line and "'positon'" in line


def test_evaluate_refuses_a_grasp_of_another_mesh(power_run, tmp_path):
    base = ["evaluate", "--samples", "200", "--seed", "3", "--grasp-file", str(power_run)]
    assert invoke([*base, "--object", "screwdriver"]).exit_code == 0
    result = invoke([*base, "--object", "hammer"])
    assert result.exit_code == 2 and result.stdout == ""
    line = one_line_error(result.stderr)
    sha = json.loads(power_run.read_text())["object"]["sha256"]
    hammer = grasp_tool.load_object("hammer", samples=0)
    assert "'screwdriver'" in line and sha[:12] in line and "--object hammer" in line
    assert hammer.sha256[:12] in line and "--allow-mesh-mismatch" in line
    # Overridden, the contacts are then checked against the hammer's surface.
    result = invoke([*base, "--object", "hammer", "--allow-mesh-mismatch"])
    assert result.exit_code == 2 and "from the mesh surface" in one_line_error(result.stderr)
    result = invoke([*base, "--object", "hammer", "--allow-mesh-mismatch", "--surface-tolerance", "1"])
    assert result.exit_code in (0, 3) and "--allow-mesh-mismatch" in result.stderr
    # The same mesh at another scale is another object too.
    doc = json.loads(power_run.read_text())
    doc["object"]["scale"], doc["object"]["units"] = 0.001, "mm"
    scaled = tmp_path / "scaled.json"
    scaled.write_text(json.dumps(doc))
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(scaled)])
    assert result.exit_code == 2 and "scale 0.001 (mm)" in one_line_error(result.stderr)


def test_contacts_off_the_surface_are_named(tmp_path):
    grasp = tmp_path / "g.json"
    contacts = [dict(c) for c in HANDLE_GRASP]
    p, n = np.array(contacts[2]["position"]), np.array(contacts[2]["normal"])
    contacts[2]["position"] = list(p - 0.012 * n)  # 12 mm outside, along the outward normal
    grasp.write_text(json.dumps({"contacts": contacts, "mu": 0.5}))
    obj = grasp_tool.load_object("screwdriver")
    d = grasp_tool.objects.surface_distance(obj, [c["position"] for c in contacts])
    assert d[2] > 0.011 and max(d[:2]) < 0.003
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp)])
    assert result.exit_code == 2
    line = one_line_error(result.stderr)
    assert f"contact 3 is {d[2] * 1000:.3g} mm from the mesh surface" in line and "3 mm" in line
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp),
                     "--surface-tolerance", "0.02"])
    assert result.exit_code in (0, 3)


def test_surface_distance_matches_trimesh():
    import trimesh

    obj = grasp_tool.load_object(str(YCB / "048_hammer.stl"), samples=0)
    mesh = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
    rng = np.random.default_rng(7)
    lo, hi = obj.vertices.min(axis=0), obj.vertices.max(axis=0)
    points = np.vstack([rng.uniform(lo - 0.02, hi + 0.02, size=(40, 3)),
                        obj.vertices[rng.integers(len(obj.vertices), size=5)]])  # on vertices: 0
    _, expected, _ = trimesh.proximity.closest_point(mesh, points)
    np.testing.assert_allclose(grasp_tool.objects.surface_distance(obj, points), expected, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# Precision grasps: a finger's width by default


def test_precision_grasps_get_a_fingers_width_by_default(tmp_path):
    result = invoke(["optimize", "--object", "screwdriver", "--grasp", "precision", "--out", str(tmp_path / "a"),
                     "--no-visuals", "--format", "json", *FAST])
    assert result.exit_code == 0, result.output
    (e,) = json.loads(result.stdout)["results"]
    assert e["min_spacing"] == cli_checks.FINGER_WIDTH == 0.01 and e["warnings"] == []
    assert min(pair_distances([c["position"] for c in e["contacts"]])) >= 0.01
    obj = grasp_tool.load_object("screwdriver", samples=200, seed=3)
    res = grasp_tool.optimize(obj, contacts=3, mu=0.5, grasp="precision", seed=3,
                              constraints={"min_spacing": 0.01}, budget={"evaluations": 3000})
    assert e["quality"]["value"] == float(res.best.quality)
    # --min-spacing 0: the paper's measure, which pulls the contacts together; a warning says so.
    # (The sample's grasp: the surface refinement may move the contacts apart.)
    result = invoke(["optimize", "--object", "screwdriver", "--grasp", "precision", "--min-spacing", "0",
                     "--out", str(tmp_path / "b"), "--no-visuals", "--format", "json", "--no-refine", *FAST])
    assert result.exit_code == 0, result.output
    (e,) = json.loads(result.stdout)["results"]
    closest = min(pair_distances([c["position"] for c in e["contacts"]]))
    assert closest < 0.01
    line = one_line_error(result.stderr)
    assert line.startswith("grasp-tool: warning: precision grasp") and "closer than a finger's width" in line
    assert e["warnings"] and f"{closest * 1000:.3g} mm apart" in e["warnings"][0]
    # The library's own default is unchanged (no spacing).
    free = grasp_tool.optimize(obj, contacts=3, mu=0.5, grasp="precision", seed=3, budget={"evaluations": 3000},
                               refine=False)
    assert e["quality"]["value"] == float(free.best.quality)


def test_infeasible_spacing_says_so(tmp_path):
    out = tmp_path / "o"
    result = invoke(["optimize", "--object", "screwdriver", "--grasp", "precision", "--min-spacing", "5",
                     "--out", str(out), *FAST])
    assert result.exit_code == 2 and not out.exists()
    line = one_line_error(result.stderr)
    assert "--min-spacing 5 m" in line and "can be that far apart" in line and "no force-closure" not in line
    result = invoke(["optimize", "--object", "screwdriver", "--min-spacing", "0.05", "--max-aperture", "0.02",
                     "--out", str(out), *FAST])
    assert result.exit_code == 2 and "--max-aperture" in one_line_error(result.stderr)


def test_spacing_bound_is_an_upper_bound():
    rng = np.random.default_rng(1)
    points = rng.normal(size=(60, 3))
    for n in (2, 3, 4):
        best = max(min(pair_distances(points[list(c)])) for c in itertools.combinations(range(20), n))
        assert cli_checks.spacing_bound(points[:20], n) >= best


# ---------------------------------------------------------------------------------------------
# Finger forces and loads


def test_optimize_f_max_and_load_reach_the_search(tmp_path):
    from grasp_tool.quality import load_wrench

    out = tmp_path / "o"
    result = invoke(["optimize", "--object", "screwdriver", "--grasp", "both", "--f-max", "power=10,precision=2",
                     "--mass", "0.05", "--out", str(out), "--no-visuals", "--format", "json", *FAST])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    grasp_tool.results.validate(doc)
    assert doc["parameters"]["f_max"] == {"power": 10.0, "precision": 2.0}
    load = doc["parameters"]["external_load"]
    assert load["mass"] == 0.05 and load["force"] == pytest.approx([0, 0, -0.05 * 9.81], rel=1e-12)
    obj = grasp_tool.load_object("screwdriver", samples=200, seed=3)
    w = load_wrench(mass=0.05, torque_scale=obj.radius, center=obj.center_of_mass)
    for e in doc["results"]:
        f = {"power": 10.0, "precision": 2.0}[e["grasp"]]
        assert e["f_max"] == f
        res = grasp_tool.optimize(obj, contacts=3, mu=0.5, grasp=e["grasp"], seed=3, f_max=f, external_wrench=w,
                                  constraints={"min_spacing": e["min_spacing"] or 0.0}, budget={"evaluations": 3000})
        assert e["quality"]["value"] == float(res.best.quality)
        q = grasp_tool.grasp_quality([c["position"] for c in e["contacts"]], [c["normal"] for c in e["contacts"]],
                                     mu=0.5, f_max=f, torque_scale=obj.radius, center=obj.center_of_mass,
                                     external_wrench=w)
        assert q.force_closure and q.external_ok  # the grasp holds the weight
    # One value for every type; a load nothing holds says so.
    result = invoke(["optimize", "--object", "screwdriver", "--f-max", "3", "--load", "0,0,-1000,0,0,0",
                     "--out", str(tmp_path / "p"), "--no-visuals", "--format", "json", *FAST])
    assert result.exit_code == 3
    assert json.loads(result.stdout)["parameters"]["f_max"] == 3.0
    assert "resists the load" in one_line_error(result.stderr)
    for bad in ("0", "power=x", "pinch=2", "power=-1"):
        result = invoke(["optimize", "--object", "screwdriver", "--f-max", bad])
        assert result.exit_code == 2 and "'--f-max'" in one_line_error(result.stderr), bad


def test_config_takes_the_force_keys(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text(f'object = "screwdriver"\ngrasp = "both"\nsamples = 200\nbudget = 3000\nseed = 3\n'
                      f'visuals = false\nf_max = {{power = 4, precision = 2}}\nmass = 0.01\n'
                      f'out = "{tmp_path / "cfg"}"\n')
    result = invoke(["optimize", "--config", str(config), "--format", "json"])
    assert result.exit_code == 0, result.output
    p = json.loads(result.stdout)["parameters"]
    assert p["f_max"] == {"power": 4.0, "precision": 2.0} and p["external_load"]["mass"] == 0.01


def test_evaluate_f_max_and_why_a_load_is_not_held(tmp_path):
    grasp = tmp_path / "g.json"
    grasp.write_text(json.dumps({"mu": 0.5, "contacts": HANDLE_GRASP}))
    base = ["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp), "--format", "json"]
    one = json.loads(invoke(base).stdout)
    two = json.loads(invoke([*base, "--f-max", "2"]).stdout)
    assert two["f_max"] == 2.0 and two["measures"]["epsilon"] == pytest.approx(2 * one["measures"]["epsilon"], rel=1e-9)
    result = invoke([*base, "--mass", "0.6"])
    assert result.exit_code == 3
    line = one_line_error(result.stderr)
    assert "condition 2" in line and "5.89 N" in line and "at most 1.12 N" in line and "--f-max 1 N" in line
    needed = float(line.split("--f-max ")[-1].split()[0])
    # The suggestion holds the load, and 2% less does not.
    assert invoke([*base, "--mass", "0.6", "--f-max", str(needed)]).exit_code == 0
    assert invoke([*base, "--mass", "0.6", "--f-max", str(needed / 1.02)]).exit_code == 3
