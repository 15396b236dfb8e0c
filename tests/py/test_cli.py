"""The `grasp-tool` command: every exit code, through click's CliRunner and as a real process."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import grasp_tool
from grasp_tool import cli

SHARED = Path(__file__).resolve().parents[2].parent / "shared"
YCB = SHARED / "meshes" / "ycb"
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
