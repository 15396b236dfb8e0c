"""The `grasp-tool` command: every exit code, through click's CliRunner and as a real process."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import grasp_tool
from grasp_tool import cli

from conftest import YCB
SCRIPT = Path(sys.executable).with_name("grasp-tool")


def run(args, **kwargs):
    """The installed console script as a subprocess (stderr is a pipe, not a terminal)."""
    return subprocess.run([str(SCRIPT), *args], capture_output=True, text=True, timeout=300, **kwargs)


def invoke(args, **kwargs):
    return CliRunner().invoke(cli.main, args, **kwargs)


def one_line_error(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


def test_version():
    result = invoke(["--version"])
    assert result.exit_code == 0 and result.stdout.strip() == f"grasp-tool {grasp_tool.__version__}"
    proc = run(["--version"])
    assert proc.returncode == 0 and proc.stdout.strip() == f"grasp-tool {grasp_tool.__version__}"


def test_module_entry_point():
    proc = subprocess.run([sys.executable, "-m", "grasp_tool.cli", "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "optimize" in proc.stdout and "evaluate" in proc.stdout


BAD_USAGE = [
    (["nope"], "No such command"),
    (["optimize", "--bogus"], "--bogus"),
    (["optimize"], "exactly one of --mesh FILE and --object NAME"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--object", "hammer"], "exactly one of"),
    (["optimize", "--mesh", "/no/such/file.stl"], "/no/such/file.stl"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--mu", "abc"], "'--mu'"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--mu", "0.3,-1"], "-1"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--budget", "0"], "'--budget'"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--budget", "fast"], "'--budget'"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--contacts", "9"], "'--contacts'"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--grasp", "pinch"], "'--grasp'"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--scale", "2", "--units", "mm"], "--scale and --units"),
    (["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--units", "furlong"], "'--units'"),
]


@pytest.mark.parametrize("args,needle", BAD_USAGE, ids=[" ".join(a[:3])[-40:] for a, _ in BAD_USAGE])
def test_bad_usage_exits_2_with_one_line(args, needle):
    result = invoke(args)
    assert result.exit_code == 2, result.output
    assert needle in one_line_error(result.stderr)
    assert result.stdout == ""


def test_bad_usage_as_a_process():
    proc = run(["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--mu", "abc"])
    assert proc.returncode == 2 and proc.stdout == ""
    assert "'--mu'" in one_line_error(proc.stderr)


def test_config_errors_exit_2(tmp_path):
    mesh = str(YCB / "048_hammer.stl")
    bad_key = tmp_path / "bad_key.toml"
    bad_key.write_text('mesh = "x.stl"\nfrictoin = 0.5\n')
    assert "unknown key 'frictoin'" in one_line_error(invoke(["optimize", "--config", str(bad_key)]).stderr)
    broken = tmp_path / "broken.toml"
    broken.write_text("mu = [0.5\n")
    result = invoke(["optimize", "--config", str(broken), "--mesh", mesh])
    assert result.exit_code == 2 and "not valid TOML" in one_line_error(result.stderr)
    bad_value = tmp_path / "bad_value.toml"
    bad_value.write_text("mu = -0.5\n")
    result = invoke(["optimize", "--config", str(bad_value), "--mesh", mesh])
    assert result.exit_code == 2 and "'--mu'" in one_line_error(result.stderr)


def test_existing_output_exits_2_and_is_untouched(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.json").write_text("{}")
    stamp = (out / "result.json").stat().st_mtime_ns
    for result in (invoke(["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--out", str(out)]),
                   run(["optimize", "--mesh", str(YCB / "048_hammer.stl"), "--out", str(out)])):
        code = getattr(result, "exit_code", getattr(result, "returncode", None))
        assert code == 2
        assert "--force" in one_line_error(result.stderr)
    assert (out / "result.json").read_text() == "{}" and (out / "result.json").stat().st_mtime_ns == stamp
    assert sorted(p.name for p in out.iterdir()) == ["result.json"]


def boom(*args, **kwargs):
    raise RuntimeError("simulated bug")


def test_internal_error_exits_1_with_one_line(monkeypatch):
    monkeypatch.setattr(grasp_tool, "builtin_objects", boom)
    result = invoke(["objects"])
    assert result.exit_code == 1
    line = one_line_error(result.stderr)
    assert "internal error" in line and "simulated bug" in line and "GRASP_TOOL_DEBUG" in line


def test_internal_error_as_a_process():
    code = ("import sys, grasp_tool, grasp_tool.cli\n"
            "def boom(*a, **k): raise RuntimeError('simulated bug')\n"
            "grasp_tool.builtin_objects = boom\n"
            "sys.argv = ['grasp-tool', 'objects']\n"
            "grasp_tool.cli.main()\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 1 and "simulated bug" in one_line_error(proc.stderr)
    env = {**os.environ, "GRASP_TOOL_DEBUG": "1"}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert proc.returncode == 1 and "Traceback" in proc.stderr  # debugging keeps the traceback


def test_mu_and_budget_types():
    mu = cli.MuList()
    assert mu.convert("0.3,0.5", None, None) == (0.3, 0.5)
    assert mu.convert([0.3, 0.5, 0.3], None, None) == (0.3, 0.5)
    assert mu.convert(0.5, None, None) == (0.5,)
    budget = cli.Budget()
    assert budget.convert("5000", None, None) == {"evaluations": 5000}
    assert budget.convert("1.5s", None, None) == {"seconds": 1.5}
    assert budget.convert(200, None, None) == {"evaluations": 200}


# ---------------------------------------------------------------------------------------------
# With the library: objects, optimize and evaluate on small problems

FAST = ["--samples", "200", "--budget", "3000", "--seed", "3"]


def _implemented(call) -> bool:
    """False while a library function is still the placeholder of a topic not landed yet."""
    try:
        call()
    except NotImplementedError:
        return False
    except RuntimeError as exc:
        return "not implemented" not in str(exc)
    except ValueError:
        pass
    return True


needs_quality = pytest.mark.skipif(
    not _implemented(lambda: grasp_tool.grasp_quality([[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0]],
                                                      [[0, 0, -1.0], [0, -1.0, 0], [-1.0, 0, 0]],
                                                      mu=0.5, torque_scale=1.0)),
    reason="grasp_tool.grasp_quality not implemented on this branch yet")
# Until the hull (issue 2) and the search (issue 5) land on main, the runs below cannot happen.
needs_search = pytest.mark.skipif(
    not (_implemented(lambda: grasp_tool.optimize(None))
         and _implemented(lambda: grasp_tool.grasp_quality([[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0]],
                                                           [[0, 0, -1.0], [0, -1.0, 0], [-1.0, 0, 0]],
                                                           mu=0.5, torque_scale=1.0))),
    reason="grasp_tool.optimize / grasp_quality not implemented on this branch yet")


def test_objects_lists_the_builtins():
    names = list(grasp_tool.builtin_objects())
    assert "screwdriver" in names
    result = invoke(["objects"])
    assert result.exit_code == 0
    assert [line.split()[0] for line in result.stdout.splitlines()] == names
    listed = json.loads(invoke(["objects", "--format", "json"]).stdout)["objects"]
    assert [o["name"] for o in listed] == names
    proc = run(["objects"])
    assert proc.returncode == 0 and proc.stdout == result.stdout and proc.stderr == ""


def test_bad_object_name_exits_2():
    result = invoke(["optimize", "--object", "spanner"])
    assert result.exit_code == 2 and "screwdriver" in one_line_error(result.stderr)


@pytest.mark.parametrize("content,name", [(b"", "empty.stl"), (b"this is not a mesh\n" * 5, "garbage.obj"),
                                          (b"solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\n", "cut.stl")])
def test_bad_mesh_exits_2_with_one_line(tmp_path, content, name):
    mesh = tmp_path / name
    mesh.write_bytes(content)
    out = tmp_path / "out"
    result = invoke(["optimize", "--mesh", str(mesh), "--out", str(out), *FAST])
    assert result.exit_code == 2 and name in one_line_error(result.stderr)
    proc = run(["optimize", "--mesh", str(mesh), "--out", str(out), *FAST])
    assert proc.returncode == 2 and name in one_line_error(proc.stderr)
    assert not out.exists()


@pytest.fixture(scope="module")
def json_run(tmp_path_factory):
    """One run without visuals, for the numbers."""
    out = tmp_path_factory.mktemp("run") / "out"
    result = invoke(["optimize", "--object", "screwdriver", "--mu", "0.3,0.5", "--grasp", "both",
                     "--out", str(out), "--no-visuals", "--format", "json", *FAST])
    return out, result


@needs_search
def test_optimize_json_matches_the_api(json_run):
    out, result = json_run
    assert result.exit_code == 0, result.output
    assert result.stderr == ""  # no progress or logs when stderr is not a terminal
    doc = json.loads(result.stdout)
    assert doc == json.loads((out / "result.json").read_text())
    from grasp_tool import results as R

    R.validate(doc)
    obj = grasp_tool.load_object("screwdriver", samples=200, seed=3)
    assert doc["object"]["center_of_mass"] == [float(x) for x in obj.center_of_mass]
    assert doc["object"]["radius"] == float(obj.radius)
    assert [(e["grasp"], e["mu"]) for e in doc["results"]] == [
        ("power", 0.3), ("power", 0.5), ("precision", 0.3), ("precision", 0.5)]
    for e in doc["results"]:
        # The command line's precision grasps keep a finger's width (0.01 m) between contacts.
        spacing = 0.01 if e["grasp"] == "precision" else None
        assert e["min_spacing"] == spacing
        res = grasp_tool.optimize(obj, contacts=3, mu=e["mu"], grasp=e["grasp"], seed=3,
                                  constraints={"min_spacing": spacing or 0.0}, budget={"evaluations": 3000})
        assert e["found"] and res.best.force_closure
        assert e["quality"]["value"] == float(res.best.quality)
        if res.best.refined:  # a refined grasp's contacts are mesh points: no sample index
            assert all("index" not in c for c in e["contacts"])
            assert e["refinement"]["nearest_samples"] == [int(i) for i in res.best.indices]
        else:
            assert [c["index"] for c in e["contacts"]] == [int(i) for i in res.best.indices]
        for c, p, n in zip(e["contacts"], res.best.points, res.best.normals):
            assert c["position"] == [float(x) for x in p] and c["normal"] == [float(x) for x in n]
        assert e["stats"]["evaluations"] == int(res.stats.evaluations)
        ell = grasp_tool.ellipsoids(res.best.points, center=obj.center_of_mass, torque_scale=obj.radius)
        assert e["jacobian"]["singular_values"] == [float(x) for x in ell.singular_values]
        # The quality is the library's own measure of the returned contacts.
        q = grasp_tool.grasp_quality(res.best.points, res.best.normals, mu=e["mu"],
                                     torque_scale=obj.radius, center=obj.center_of_mass)
        measured = q.epsilon if e["grasp"] == "power" else q.precision
        assert measured == pytest.approx(e["quality"]["value"], rel=1e-9)


@needs_search
def test_optimize_gws_and_min_spacing_reach_the_search(tmp_path):
    out = tmp_path / "o"
    result = invoke(["optimize", "--object", "screwdriver", "--gws", "Linf", "--min-spacing", "0.02",
                     "--out", str(out), "--no-visuals", "--format", "json", *FAST])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    from grasp_tool import results as R

    R.validate(doc)
    assert doc["parameters"]["gws"] == "Linf" and doc["parameters"]["gws_definition"] == 2
    assert doc["parameters"]["constraints"] == {"max_aperture": None, "min_spacing": 0.02}
    obj = grasp_tool.load_object("screwdriver", samples=200, seed=3)
    res = grasp_tool.optimize(obj, contacts=3, mu=0.5, grasp="power", seed=3, gws="Linf",
                              constraints={"min_spacing": 0.02}, budget={"evaluations": 3000})
    (e,) = doc["results"]
    assert e["quality"]["value"] == float(res.best.quality)
    p = res.best.points
    assert min(float(((p[i] - p[j]) ** 2).sum()) ** 0.5 for i in range(3) for j in range(i)) >= 0.02
    q = grasp_tool.grasp_quality(p, res.best.normals, mu=0.5, torque_scale=obj.radius,
                                 center=obj.center_of_mass, gws="Linf")
    assert q.epsilon == pytest.approx(e["quality"]["value"], rel=1e-9)
    # Not the L1 optimum's value: the option changed the measure.
    l1 = grasp_tool.optimize(obj, contacts=3, mu=0.5, grasp="power", seed=3,
                             constraints={"min_spacing": 0.02}, budget={"evaluations": 3000})
    assert l1.best.quality != res.best.quality


@needs_search
def test_optimize_text_table(tmp_path):
    result = invoke(["optimize", "--object", "screwdriver", "--out", str(tmp_path / "o"), "--no-visuals", *FAST])
    assert result.exit_code == 0, result.output
    doc = json.loads((tmp_path / "o" / "result.json").read_text())
    value = doc["results"][0]["quality"]["value"]
    assert f"{value:.6g}" in result.stdout and "epsilon" in result.stdout


@needs_search
def test_no_force_closure_exits_3(tmp_path):
    # With mu = 0 no grasp of 6 or fewer contacts is force closure (docs/conventions.md, issue 3).
    out = tmp_path / "out"
    result = invoke(["optimize", "--object", "screwdriver", "--mu", "0", "--out", str(out), *FAST])
    assert result.exit_code == 3, result.output
    assert "no force-closure grasp" in one_line_error(result.stderr)
    doc = json.loads((out / "result.json").read_text())
    assert doc["results"][0]["found"] is False and doc["results"][0]["contacts"] == []
    proc = run(["optimize", "--object", "screwdriver", "--mu", "0", "--out", str(tmp_path / "p"),
                "--no-visuals", *FAST])
    assert proc.returncode == 3


@needs_search
def test_second_run_needs_force(tmp_path):
    out = tmp_path / "out"
    args = ["optimize", "--object", "screwdriver", "--out", str(out), *FAST]
    assert invoke(args).exit_code == 0
    files = sorted(p for p in out.rglob("*") if p.is_file())
    before = {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in files}
    assert len(files) >= 6  # result.json, report.html, viewer.html, 2 PNGs, 1 GLB
    for result in (invoke(args), run(args)):
        code = getattr(result, "exit_code", getattr(result, "returncode", None))
        assert code == 2 and "--force" in one_line_error(result.stderr)
    assert sorted(p for p in out.rglob("*") if p.is_file()) == files
    assert {p: (p.read_bytes(), p.stat().st_mtime_ns) for p in files} == before
    assert invoke([*args, "--force", "--no-visuals"]).exit_code == 0
    assert json.loads((out / "result.json").read_text())["created"]


@needs_search
def test_config_file_and_overrides(tmp_path):
    config = tmp_path / "run.toml"
    config.write_text(f'object = "screwdriver"\nmu = [0.3, 0.5]\ngrasp = "precision"\nsamples = 200\n'
                      f'budget = 3000\nvisuals = false\nout = "{tmp_path / "cfg"}"\n')
    result = invoke(["optimize", "--config", str(config), "--mu", "0.4", "--format", "json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["parameters"]["mu"] == [0.4] and doc["parameters"]["grasp"] == ["precision"]
    assert doc["parameters"]["samples"] == 200 and doc["parameters"]["budget"] == {"evaluations": 3000}
    assert (tmp_path / "cfg" / "result.json").is_file() and not (tmp_path / "cfg" / "images").exists()


@needs_search
def test_evaluate_the_optimum_scores_one(json_run):
    out, _ = json_run
    result = invoke(["evaluate", "--object", "screwdriver", "--samples", "200", "--seed", "3",
                     "--grasp-file", str(out / "result.json"), "--format", "json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    best = json.loads((out / "result.json").read_text())["results"][0]
    assert doc["grasp"] == "power" and doc["mu"] == best["mu"]
    assert doc["measures"]["force_closure"] is True
    assert doc["measures"]["epsilon"] == pytest.approx(best["quality"]["value"], rel=1e-9)
    assert doc["value"] == pytest.approx(1.0, rel=1e-9)
    text = invoke(["evaluate", "--object", "screwdriver", "--samples", "200", "--seed", "3",
                   "--grasp-file", str(out / "result.json"), "--grasp", "precision", "--mu", "0.5"])
    assert text.exit_code == 0 and "value (precision)" in text.stdout


@needs_search
def test_evaluate_a_grasp_file_with_measured_forces(json_run, tmp_path):
    out, _ = json_run
    best = json.loads((out / "result.json").read_text())["results"][1]  # power, mu 0.5
    contacts = [{"position": c["position"], "normal": c["normal"], "force": 2.0} for c in best["contacts"]]
    grasp = tmp_path / "grasp.json"
    grasp.write_text(json.dumps({"format": "grasp-tool-grasp", "version": 1, "mu": 0.5, "contacts": contacts,
                                 "target": {"grasp": "power", "quality": best["quality"]["value"]}}))
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp), "--format", "json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    obj = grasp_tool.load_object("screwdriver")
    normals = np.array([c["normal"] for c in contacts], dtype=float)
    normals /= np.linalg.norm(normals, axis=1)[:, None]  # evaluate normalises file normals
    q = grasp_tool.grasp_quality([c["position"] for c in contacts], normals, mu=0.5,
                                 forces=[2.0] * len(contacts), torque_scale=obj.radius, center=obj.center_of_mass,
                                 volume=True)  # evaluate reports the volume: the full hull
    assert doc["measures"]["epsilon"] == float(q.epsilon)
    # Twice the planning force: the wrench space scales by 2, and so does epsilon (docs/conventions.md).
    assert doc["value"] == pytest.approx(2.0, rel=1e-6)
    # Normals omitted: taken from the mesh, still force closure.
    for c in contacts:
        del c["normal"]
    grasp.write_text(json.dumps({"contacts": contacts, "mu": 0.5}))
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp), "--format", "json"])
    assert result.exit_code in (0, 3) and json.loads(result.stdout)["normals_from_mesh"] is True


@needs_search
def test_evaluate_exit_codes(json_run, tmp_path):
    out, _ = json_run
    best = json.loads((out / "result.json").read_text())["results"][0]
    grasp = tmp_path / "g.json"
    grasp.write_text(json.dumps({"mu": 0.0, "contacts": best["contacts"]}))
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp)])
    assert result.exit_code == 3 and "not force closure" in one_line_error(result.stderr)
    for bad, needle in [("[1, 2]", "expected a JSON object"), ("{", "not valid JSON"),
                        ('{"contacts": [{"position": [0, 0]}, {"position": [0, 0, 1]}]}', "'position'"),
                        ('{"contacts": [{"position": [0, 0, 0]}]}', "2 to 16 contacts"),
                        ('{"format": "other", "contacts": []}', "grasp-tool-grasp")]:
        grasp.write_text(bad)
        result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp)])
        assert result.exit_code == 2 and needle in one_line_error(result.stderr), (bad, result.output)
    proc = run(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp)])
    assert proc.returncode == 2


@needs_search
def test_optimize_visuals_from_the_command(tmp_path):
    from test_visuals import URL, is_red, pixel_of, read_png

    out = tmp_path / "out"
    result = invoke(["optimize", "--object", "screwdriver", "--out", str(out), *FAST])
    assert result.exit_code == 0, result.output
    doc = json.loads((out / "result.json").read_text())
    entry = doc["results"][0]
    assert len(entry["visuals"]["images"]) >= 2
    for image in entry["visuals"]["images"]:
        img = read_png(out / image["path"])
        assert img.shape == (image["height"], image["width"], 3)
        for c in entry["contacts"]:
            col, row = pixel_of(c["position"], image["camera"], (image["width"], image["height"]))
            assert is_red(img[row, col])
    import trimesh

    scene = trimesh.load(out / entry["visuals"]["glb"], force="scene")
    n = len(entry["contacts"])
    assert {"object", *(f"{k}_{i}" for k in ("contact", "cone", "force") for i in range(1, n + 1))} <= set(
        scene.graph.nodes_geometry)
    assert "contact_0" not in scene.graph.nodes_geometry  # 1-based, as in the table and report
    for page in ("viewer.html", "report.html"):
        assert not URL.search((out / page).read_text())


def _stderr_on_a_terminal(args):
    """Run the command with stderr on a pseudo-terminal; (exit code, stdout, terminal output)."""
    import pty

    master, slave = pty.openpty()
    proc = subprocess.Popen([str(SCRIPT), *args], stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO once the child has closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    stdout = proc.stdout.read()
    proc.stdout.close()
    return proc.wait(), stdout.decode(), b"".join(chunks).decode(errors="replace")


@needs_search
def test_logs_and_progress_only_on_a_terminal(tmp_path):
    args = ["optimize", "--object", "screwdriver", "--no-visuals", *FAST]
    code, stdout, terminal = _stderr_on_a_terminal([*args, "--out", str(tmp_path / "a")])
    assert code == 0 and "epsilon" in stdout
    assert "[grasp-tool] loading screwdriver" in terminal and "[grasp-tool] wrote" in terminal
    assert "epsilon" not in terminal  # results stay on stdout
    code, stdout, terminal = _stderr_on_a_terminal([*args, "--out", str(tmp_path / "b"), "--quiet"])
    assert code == 0 and "epsilon" in stdout and terminal == ""


# Two contacts squeezing the built-in screwdriver's handle and one pushing on its end: a
# force-closure grasp found by the search (seed 0), written out so this needs no search.
HANDLE_GRASP = [
    {"position": [0.0145, -0.0037, 0.0430], "normal": [-0.981, 0.195, 0.0]},
    {"position": [-0.0148, 0.0022, 0.0442], "normal": [0.981, -0.195, 0.0]},
    {"position": [0.0016, -0.0050, -0.0536], "normal": [0.0, 0.0, 1.0]},
]


@needs_quality
def test_evaluate_matches_grasp_quality(tmp_path):
    import numpy as np

    contacts = [{**c, "force": f} for c, f in zip(HANDLE_GRASP, [2.0, 1.0, 1.5])]
    grasp = tmp_path / "grasp.json"
    grasp.write_text(json.dumps({"format": "grasp-tool-grasp", "version": 1, "mu": 0.4, "contacts": contacts,
                                 "target": {"grasp": "power", "quality": 0.01}}))
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp), "--format", "json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    obj = grasp_tool.load_object("screwdriver")
    points = [c["position"] for c in contacts]
    normals = [list(np.asarray(c["normal"]) / np.linalg.norm(c["normal"])) for c in contacts]
    q = grasp_tool.grasp_quality(points, normals, mu=0.4, forces=[2.0, 1.0, 1.5],
                                 torque_scale=obj.radius, center=obj.center_of_mass, volume=True)
    m = doc["measures"]
    assert m["force_closure"] is True and q.force_closure
    assert (m["epsilon"], m["precision"], m["volume"], m["rank"]) == (
        float(q.epsilon), float(q.precision), float(q.volume), int(q.rank))
    assert m["slipping"] == [False] * 3
    assert doc["value"] == pytest.approx(float(q.epsilon) / 0.01, rel=1e-12)
    ell = grasp_tool.ellipsoids(np.array(points), center=obj.center_of_mass, torque_scale=obj.radius)
    assert doc["jacobian"]["singular_values"] == [float(x) for x in ell.singular_values]
    text = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp), "--target", "0.02"])
    assert text.exit_code == 0 and "value (power)" in text.stdout
    assert f"{float(q.epsilon) / 0.02:.4f}" in text.stdout
    # Precision: V = Q_opt / Q_op.
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp), "--grasp", "precision",
                     "--target", "1.0", "--format", "json"])
    assert json.loads(result.stdout)["value"] == pytest.approx(1.0 / float(q.precision), rel=1e-12)
    # The value comes from the library's value_function: a target that is not a positive
    # number is bad input (exit 2), not an internal error.
    for bad in ("0", "-1", "nan", "inf"):
        for kind in ("power", "precision"):
            result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp),
                             "--grasp", kind, "--target", bad])
            assert result.exit_code == 2 and "--target" in one_line_error(result.stderr), (bad, kind)


@needs_quality
def test_evaluate_external_load_and_gws(tmp_path):
    import numpy as np

    grasp = tmp_path / "grasp.json"
    grasp.write_text(json.dumps({"format": "grasp-tool-grasp", "version": 1, "mu": 0.4,
                                 "contacts": HANDLE_GRASP}))
    obj = grasp_tool.load_object("screwdriver")
    points = [c["position"] for c in HANDLE_GRASP]
    normals = [list(np.asarray(c["normal"]) / np.linalg.norm(c["normal"])) for c in HANDLE_GRASP]
    rho, com = float(obj.radius), obj.center_of_mass
    base = ["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp), "--format", "json"]
    # A small load (weight of 10 g plus a push along x) is resisted; the margin is the API's.
    result = invoke([*base, "--mass", "0.01", "--load", "0.02,0,0,0,0,0.001"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    w = np.array([0.02, 0, 0, 0, 0, 0.001 / rho]) + grasp_tool.gravity_wrench(
        0.01, point=com, center=com, torque_scale=rho)
    q = grasp_tool.grasp_quality(points, normals, mu=0.4, torque_scale=rho, center=com, external_wrench=w)
    assert q.force_closure and q.external_ok
    assert doc["measures"]["external_ok"] is True
    assert doc["measures"]["external_margin"] == float(q.external_margin)
    assert doc["external_load"]["force"] == pytest.approx([0.02, 0.0, -0.0981], rel=1e-12)
    assert doc["external_load"]["torque"] == pytest.approx([0.0, 0.0, 0.001], rel=1e-12)
    # 100 N down is beyond 1 N per contact: exit 3, one line, the JSON still written.
    result = invoke([*base, "--load", "0,0,-100,0,0,0"])
    assert result.exit_code == 3
    assert "external load" in one_line_error(result.stderr)
    assert json.loads(result.stdout)["measures"]["external_ok"] is False
    # Not six numbers: a usage error.
    result = invoke([*base, "--load", "1,2,3"])
    assert result.exit_code == 2 and "FX,FY,FZ,TX,TY,TZ" in one_line_error(result.stderr)
    # No load: nothing about it in the output.
    plain = json.loads(invoke(base).stdout)
    assert plain["external_load"] is None and plain["measures"]["external_ok"] is None
    # --gws Linf scores in the L-infinity wrench space.
    linf = json.loads(invoke([*base, "--gws", "Linf"]).stdout)
    qi = grasp_tool.grasp_quality(points, normals, mu=0.4, torque_scale=rho, center=com, gws="Linf",
                                  volume=True)
    assert linf["gws"] == "Linf" and linf["measures"]["epsilon"] == float(qi.epsilon)
    assert linf["measures"]["epsilon"] != plain["measures"]["epsilon"]
    assert linf["gws_definition"] == 2
    # --load-gws Linf judges the load on the L-infinity set (each finger up to f_max): a load
    # 1.5 eps_L1 along the L1 grasp's weakest direction is beyond L1 but held under Linf.
    q1 = grasp_tool.grasp_quality(points, normals, mu=0.4, torque_scale=rho, center=com)
    w = -1.5 * q1.epsilon * np.asarray(q1.weakest_direction)
    assert 1.5 * q1.epsilon < qi.epsilon
    load = ",".join(repr(float(x)) for x in np.concatenate([w[:3], w[3:] * rho]))
    on_l1 = invoke([*base, "--load", load])
    assert on_l1.exit_code == 3 and json.loads(on_l1.stdout)["measures"]["external_ok"] is False
    on_linf = invoke([*base, "--load", load, "--load-gws", "Linf"])
    assert on_linf.exit_code == 0, on_linf.output
    doc = json.loads(on_linf.stdout)
    qm = grasp_tool.grasp_quality(points, normals, mu=0.4, torque_scale=rho, center=com,
                                  external_wrench=w, load_gws="Linf")
    assert doc["measures"]["external_ok"] is True and doc["external_load"]["gws"] == "Linf"
    assert doc["measures"]["external_margin"] == float(qm.external_margin)
    assert doc["measures"]["epsilon"] == plain["measures"]["epsilon"]  # still the L1 epsilon
    # --load-gws without a load: a usage error.
    bad = invoke([*base, "--load-gws", "Linf"])
    assert bad.exit_code == 2 and "--load-gws" in one_line_error(bad.stderr)


@needs_quality
def test_evaluate_not_force_closure_exits_3(tmp_path):
    grasp = tmp_path / "grasp.json"
    grasp.write_text(json.dumps({"mu": 0.0, "contacts": HANDLE_GRASP}))  # no friction: never FC
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp)])
    assert result.exit_code == 3 and "not force closure" in one_line_error(result.stderr)
    assert "force closure        no" in result.stdout
    proc = run(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp)])
    assert proc.returncode == 3
    # A slipping measured force vector is reported.
    forces = [[0.0, 0.0, 0.0]] * 3
    forces[2] = [2.0, 0.0, 1.0]  # tangential 2 > mu 0.5 x normal 1
    grasp.write_text(json.dumps({"mu": 0.5, "contacts": [{**c, "force": f} for c, f in zip(HANDLE_GRASP, forces)]}))
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp), "--format", "json"])
    assert json.loads(result.stdout)["measures"]["slipping"][2] is True
    grasp.write_text(json.dumps({"contacts": [{**c, "normal": [0.0, 0.0, 2.0]} for c in HANDLE_GRASP]}))
    result = invoke(["evaluate", "--object", "screwdriver", "--grasp-file", str(grasp)])
    assert result.exit_code == 2 and "contact 1: 'normal' expected a unit vector" in one_line_error(result.stderr)
