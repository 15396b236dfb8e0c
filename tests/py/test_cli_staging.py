"""`optimize` output staging (issue 16): an unwritable --out fails before the search, an
interrupted run leaves nothing and exits 130, --force replaces only this tool's files."""
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from grasp_tool.staging import Staging

from test_cli import FAST, SCRIPT, invoke, one_line_error

SLOW = ["--samples", "2000", "--budget", "60s", "--seed", "3"]  # a search that runs until stopped


def files_under(folder: Path) -> list:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


def start(args):
    # Ctrl-C's default action in the child even when this test runs as a background job (whose
    # shell ignores SIGINT, which Python would then keep ignoring).
    return subprocess.Popen([str(SCRIPT), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def test_a_file_in_the_way_fails_before_the_search(tmp_path):
    (tmp_path / "file").write_text("mine")
    for out in (tmp_path / "file", tmp_path / "file" / "sub"):
        began = time.monotonic()
        result = invoke(["optimize", "--object", "screwdriver", "--out", str(out), *SLOW])
        assert result.exit_code == 2 and "is a file" in one_line_error(result.stderr)
        assert time.monotonic() - began < 20  # not after a 60 s search
    assert files_under(tmp_path) == ["file"]


def test_an_unwritable_folder_fails_before_the_search(tmp_path):
    # /proc takes no new folders, not even from root (for whom chmod would not stop a write).
    began = time.monotonic()
    result = invoke(["optimize", "--object", "screwdriver", "--out", "/proc/grasp-tool-out/x", *SLOW])
    assert result.exit_code == 2 and "cannot write there" in one_line_error(result.stderr)
    assert time.monotonic() - began < 20
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        try:
            result = invoke(["optimize", "--object", "screwdriver", "--out", str(ro), *SLOW])
            assert result.exit_code == 2 and "cannot write there" in one_line_error(result.stderr)
        finally:
            ro.chmod(0o755)


def _interrupt(proc, when):
    """Wait until when() is true (polling), then send SIGINT; the process's (code, stderr)."""
    deadline = time.monotonic() + 120
    while not when():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the moment to interrupt never came"
        time.sleep(0.002)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    return proc.returncode, stderr


def test_ctrl_c_during_the_search_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    proc = start(["optimize", "--object", "screwdriver", "--out", str(out), *SLOW])
    began = time.monotonic()
    # The staging folder exists from the start; give the search a moment to be under way.
    code, stderr = _interrupt(proc, lambda: list(tmp_path.glob(".out.staging-*")) and time.monotonic() - began > 3)
    assert code == 130
    assert one_line_error(stderr) == "grasp-tool: error: interrupted; nothing was written"
    assert files_under(tmp_path) == []


def test_ctrl_c_while_images_render_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    args = ["optimize", "--object", "screwdriver", "--grasp", "both", "--out", str(out), *FAST]
    proc = start(args)
    code, stderr = _interrupt(proc, lambda: any((s / "images").exists() for s in tmp_path.glob(".out.staging-*")))
    assert code == 130, stderr
    assert "interrupted" in one_line_error(stderr)
    assert files_under(tmp_path) == []
    # The next run to that folder is not refused.
    assert invoke(args).exit_code == 0
    assert (out / "result.json").is_file() and not list(tmp_path.glob(".out.staging-*"))


def test_force_replaces_only_this_tools_files(tmp_path):
    out = tmp_path / "out"
    args = ["optimize", "--object", "screwdriver", "--out", str(out), *FAST]
    assert invoke(args).exit_code == 0
    first = set(files_under(out))
    assert {"report.html", "viewer.html", "result.json"} <= first and any(f.endswith(".glb") for f in first)
    (out / "notes.txt").write_text("my own notes")
    (out / "images" / "mine.png").write_bytes(b"not ours")
    result = invoke([*args, "--force", "--no-visuals"])
    assert result.exit_code == 0, result.output
    assert files_under(out) == ["images", "images/mine.png", "notes.txt", "result.json"]
    assert (out / "notes.txt").read_text() == "my own notes"
    assert json.loads((out / "result.json").read_text())["files"]["report"] is None
    assert not list(tmp_path.glob(".out.staging-*"))


def test_staging_discards_on_error_and_keeps_foreign_files(tmp_path):
    out = tmp_path / "a" / "b" / "out"
    with pytest.raises(RuntimeError):
        with Staging(out) as stage:
            (stage.path / "result.json").write_text("{}")
            raise RuntimeError("boom")
    assert files_under(tmp_path) == []  # the parents it made are gone too
    stage = Staging(out)
    (stage.path / "result.json").write_text("{}")
    stage.commit(["result.json"])
    assert files_under(tmp_path / "a" / "b") == ["out", "out/result.json"]
    # A result.json listing a path outside the folder never makes --force delete it.
    (tmp_path / "precious").write_text("x")
    (out / "result.json").write_text(json.dumps({"schema": "urn:grasp-tool:result-2",
                                                 "files": {"report": "../../../precious"}, "results": []}))
    stage = Staging(out, force=True)
    (stage.path / "result.json").write_text("{}")
    stage.commit(["result.json"])
    assert (tmp_path / "precious").read_text() == "x"
