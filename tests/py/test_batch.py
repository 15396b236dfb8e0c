"""grasp-tool batch / grasp_tool.batch: pool and Dask runs, resume after SIGKILL, failures,
and the same results as single `optimize` calls (docs/batch.md)."""
import csv
import fcntl
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import trimesh
from click.testing import CliRunner

import grasp_tool
from grasp_tool import cli
from grasp_tool.batch import BatchError, read_journal

from conftest import YCB

SCRIPT = Path(sys.executable).with_name("grasp-tool")
#: Small searches: the batch machinery is the point, not the grasps.
OPTIONS = {"samples": 150, "budget": 200, "visuals": False}
ARGS = ["--samples", "150", "--budget", "200", "--no-visuals"]


@pytest.fixture(scope="module")
def meshes(tmp_path_factory) -> list:
    """Five meshes: two built-ins exported to STL, a YCB scan, two made with trimesh."""
    folder = tmp_path_factory.mktemp("meshes")
    for name in ("screwdriver", "tweezers"):
        obj = grasp_tool.load_object(name, samples=0)
        trimesh.Trimesh(obj.vertices, obj.faces, process=False).export(folder / f"{name}.stl")
    shutil.copy(YCB / "048_hammer.stl", folder / "048_hammer.stl")
    trimesh.creation.box(extents=(0.06, 0.04, 0.03)).export(folder / "box.ply")
    trimesh.creation.capsule(height=0.05, radius=0.015).export(folder / "capsule.obj")
    return sorted(str(p) for p in folder.iterdir())


def comparable(results: list) -> list:
    """result.json's results without what depends on the clock or the thread count."""
    out = []
    for r in results:
        r = json.loads(json.dumps(r))
        for key in ("seconds", "threads", "time_limited"):
            r["stats"].pop(key, None)
        if r.get("refinement"):
            r["refinement"].pop("seconds", None)
        out.append(r)
    return out


@pytest.fixture(scope="module")
def reference(meshes, tmp_path_factory) -> dict:
    """Each mesh through a single `grasp-tool optimize` (all cores, same seed): file -> results."""
    out = {}
    for k, mesh in enumerate(meshes):
        folder = tmp_path_factory.mktemp("single") / str(k)
        result = CliRunner().invoke(cli.main, ["optimize", "--mesh", mesh, "--out", str(folder), *ARGS])
        assert result.exit_code == 0, result.output
        out[mesh] = comparable(json.loads((folder / "result.json").read_text())["results"])
    return out


def results_of(out: Path, row: dict) -> list:
    return comparable(json.loads((out / row["folder"] / "result.json").read_text())["results"])


def check_summary(out: Path, doc: dict, files: list) -> None:
    """summary.json is `doc`, summary.csv has the same rows, and both agree with result.json."""
    assert json.loads((out / "summary.json").read_text())["objects"] == json.loads(json.dumps(doc["objects"]))
    assert [row["file"] for row in doc["objects"]] == files
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["file"] for r in rows] == files
    for row, line in zip(doc["objects"], rows):
        assert line["status"] == row["status"] and line["sha256"] == (row["sha256"] or "")
        if row["status"] == "failed":
            assert row["error"] and line["error"] == row["error"]
            continue
        result = json.loads((out / row["folder"] / "result.json").read_text())
        assert row["sha256"] == result["object"]["sha256"]
        for r in result["results"]:
            value = r["quality"]["value"]
            assert line[f"{r['grasp']}_mu{r['mu']:g}"] == ("" if value is None else repr(value))
        assert int(line["evaluations"]) == row["evaluations"] == sum(r["stats"]["evaluations"] for r in result["results"])


@pytest.fixture(scope="module")
def pool_run(meshes, tmp_path_factory):
    out = tmp_path_factory.mktemp("pool")
    return out, grasp_tool.batch(meshes, out, workers=2, **OPTIONS)


def test_process_pool_gives_the_single_optimize_results(meshes, reference, pool_run):
    out, doc = pool_run
    assert doc["counts"] == {"done": len(meshes), "skipped": 0, "failed": 0, "no_grasp": 0}
    assert doc["parameters"]["threads"] == 1 and doc["scheduler"] == "pool"
    check_summary(out, doc, meshes)
    for row in doc["objects"]:
        assert results_of(out, row) == reference[row["file"]], row["file"]
    assert sorted(p.name for p in (out / "objects").iterdir()) == sorted(Path(r["folder"]).name for r in doc["objects"])
    assert not (out / ".tmp").exists()


def test_rerun_skips_by_content_and_parameters(meshes, pool_run, tmp_path):
    out, first = pool_run
    renamed = tmp_path / "renamed_hammer.stl"  # same bytes, another name: the same key
    shutil.copy(meshes[0], renamed)
    lines = len((out / "journal.jsonl").read_text().splitlines())
    again = grasp_tool.batch([*meshes, str(renamed)], out, **OPTIONS)
    assert [r["status"] for r in again["objects"]] == ["skipped"] * (len(meshes) + 1)
    assert again["objects"][-1]["folder"] == first["objects"][0]["folder"]
    assert [r["results"] for r in again["objects"][:-1]] == [r["results"] for r in first["objects"]]
    assert len((out / "journal.jsonl").read_text().splitlines()) == lines  # nothing ran
    other = grasp_tool.batch(meshes[:1], out, **{**OPTIONS, "mu": "0.3"})  # new parameters: a new key
    assert other["objects"][0]["status"] == "done"
    assert other["objects"][0]["folder"] != first["objects"][0]["folder"]
    assert other["objects"][0]["results"][0]["mu"] == 0.3


def test_dask_local_cluster_gives_the_pool_results(meshes, pool_run, tmp_path):
    pytest.importorskip("distributed")
    pool_out, pool_doc = pool_run
    start = time.monotonic()
    doc = grasp_tool.batch(meshes[:3], tmp_path, scheduler="local", workers=2, **OPTIONS)
    assert time.monotonic() - start < 240
    assert doc["counts"]["done"] == 3 and doc["scheduler"] == "local"
    check_summary(tmp_path, doc, meshes[:3])
    for row, pool_row in zip(doc["objects"], pool_doc["objects"]):
        assert results_of(tmp_path, row) == results_of(pool_out, pool_row)


def test_dask_scheduler_address_on_loopback(meshes, reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp", host="127.0.0.1",
                                  dashboard_address=":0") as cluster:
        doc = grasp_tool.batch(meshes[3:], tmp_path, scheduler=cluster.scheduler_address, **OPTIONS)
    assert doc["counts"]["done"] == len(meshes) - 3 and doc["scheduler"].startswith("tcp://127.0.0.1:")
    for row in doc["objects"]:
        assert results_of(tmp_path, row) == reference[row["file"]]


def test_killed_run_loses_only_the_objects_in_flight(meshes, reference, tmp_path):
    out = tmp_path / "out"
    listing = tmp_path / "meshes.txt"
    listing.write_text("# the test set\n" + "\n".join(meshes) + "\n\n")
    stderr = tmp_path / "stderr.txt"
    with open(stderr, "wb") as err:
        proc = subprocess.Popen([str(SCRIPT), "batch", str(listing), "--out", str(out), "--workers", "1", *ARGS,
                                 "-q"], stdout=subprocess.DEVNULL, stderr=err)
    deadline = time.monotonic() + 240
    while not any(r["status"] == "done" for r in read_journal(out).values()):
        assert proc.poll() is None, stderr.read_text()
        assert time.monotonic() < deadline, "no object finished in time"
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    finished = {r["file"] for r in read_journal(out).values() if r["status"] == "done"}
    assert 1 <= len(finished) < len(meshes), "the run ended before it was killed"
    # Only recorded objects have a folder (one may be renamed into place but not yet recorded).
    recorded = {r["folder"] for r in read_journal(out).values()}
    unrecorded = [p for p in (out / "objects").iterdir() if f"objects/{p.name}" not in recorded]
    assert len(unrecorded) <= 1
    time.sleep(0.5)  # the killed run's worker dies with it (PR_SET_PDEATHSIG)

    doc = grasp_tool.batch(str(listing), out, **OPTIONS)
    statuses = {r["file"]: r["status"] for r in doc["objects"]}
    assert statuses == {m: "skipped" if m in finished else "done" for m in meshes}
    lines = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]
    assert sorted(r["file"] for r in lines) == sorted(meshes)  # each object ran exactly once
    check_summary(out, doc, meshes)
    for row in doc["objects"]:
        assert results_of(out, row) == reference[row["file"]], row["file"]
    assert not (out / ".tmp").exists()


def test_broken_meshes_are_recorded_and_the_rest_done(meshes, tmp_path):
    broken = tmp_path / "broken.stl"
    broken.write_bytes(b"solid nothing\nthis is not an STL file\n")
    empty = tmp_path / "empty.obj"
    empty.write_text("# no faces\n")
    listing = tmp_path / "set.txt"
    listing.write_text(f"{meshes[1]}\n{broken}\nmissing.stl\n{empty}\n{meshes[2]}\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(cli.main, ["batch", str(listing), "--out", str(out), *ARGS, "--format", "json"])
    assert result.exit_code == 2, result.output  # some object failed
    assert result.stderr == ""  # no progress bar off a terminal
    doc = json.loads(result.stdout)
    files = [meshes[1], str(broken), str(tmp_path / "missing.stl"), str(empty), meshes[2]]
    assert [r["status"] for r in doc["objects"]] == ["done", "failed", "failed", "failed", "done"]
    check_summary(out, doc, files)
    for row in doc["objects"][1:4]:
        assert Path(row["file"]).name in row["error"], row["error"]
        assert "internal error" not in row["error"]
    assert doc["objects"][2]["sha256"] is None and "No such file" in doc["objects"][2]["error"]
    assert "failed" in (out / "index.html").read_text()

    # A rerun redoes the failed ones only: once repaired, the broken file is done.
    shutil.copy(meshes[0], broken)
    again = grasp_tool.batch(str(listing), out, **OPTIONS)
    assert [r["status"] for r in again["objects"]] == ["skipped", "done", "failed", "failed", "skipped"]


def test_output_folders_are_the_optimize_folders_and_the_index_links_them(meshes, tmp_path):
    doc = grasp_tool.batch(meshes[2], tmp_path / "out", samples=150, budget=200)  # visuals on
    index = (tmp_path / "out" / "index.html").read_text()
    for row in doc["objects"]:
        assert row["report"] == "report.html" and f'href="{row["folder"]}/report.html"' in index
        assert (tmp_path / "out" / row["folder"] / "report.html").is_file()
    row = doc["objects"][0]  # its folder holds what `optimize --out` writes, the same files
    folder, single = tmp_path / "out" / row["folder"], tmp_path / "single"
    result = CliRunner().invoke(cli.main, ["optimize", "--mesh", row["file"], "--out", str(single),
                                           "--samples", "150", "--budget", "200", "--threads", "1"])
    assert result.exit_code == 0, result.output
    assert sorted(str(p.relative_to(folder)) for p in folder.rglob("*")) == \
        sorted(str(p.relative_to(single)) for p in single.rglob("*"))
    ours, theirs = (json.loads((f / "result.json").read_text()) for f in (folder, single))
    assert comparable(ours["results"]) == comparable(theirs["results"])


def test_bad_input(meshes, tmp_path):
    runner = CliRunner()
    for args, needle in [
        (["batch", str(tmp_path / "nope"), "--out", str(tmp_path / "o")], "no such folder or list file"),
        (["batch", str(tmp_path), "--out", str(tmp_path / "o")], "no mesh files in this folder"),
        (["batch", meshes[0], "--out", str(tmp_path / "o"), "--scale", "2", "--units", "mm"], "scale and units"),
        (["batch", meshes[0], "--out", meshes[0]], "is a file"),
        (["batch", meshes[0], "--out", str(tmp_path / "o"), "--mu", "-1"], "'--mu'"),
        (["batch", "--out", str(tmp_path / "o")], "Missing argument"),
    ]:
        result = runner.invoke(cli.main, args)
        assert result.exit_code == 2, (args, result.output)
        assert needle in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr
    with pytest.raises(ValueError, match="mu"):
        grasp_tool.batch(meshes[0], tmp_path / "o", mu=-1)
    with pytest.raises(TypeError, match="unknown option"):
        grasp_tool.batch(meshes[0], tmp_path / "o", contact=3)
    with pytest.raises(ValueError, match="workers"):
        grasp_tool.batch(meshes[0], tmp_path / "o", workers=0)
    busy = tmp_path / "busy"
    busy.mkdir()
    with open(busy / ".lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(BatchError, match="another batch is running"):
            grasp_tool.batch(meshes[0], busy, **OPTIONS)
    assert not (busy / "journal.jsonl").exists()


def test_config_torn_journal_and_output_inside_the_input_folder(meshes, tmp_path):
    folder = tmp_path / "set"
    folder.mkdir()
    shutil.copy(meshes[1], folder)
    out = folder / "out"  # with visuals it holds scenes/*.glb: a rerun must not take them as input
    config = tmp_path / "run.toml"
    config.write_text("[batch]\nsamples = 150\nbudget = 200\nvisuals = false\n")
    result = CliRunner().invoke(cli.main, ["batch", str(folder), "--out", str(out), "--config", str(config)])
    assert result.exit_code == 0, result.output
    trimesh.creation.box().export(out / "objects" / "scene.glb")
    with open(out / "journal.jsonl", "a") as f:
        f.write('{"key": "0123", "status": "do')  # a record torn by a kill
    again = grasp_tool.batch(folder, out, **OPTIONS)  # the config's options: the same key
    assert [(Path(r["file"]).name, r["status"]) for r in again["objects"]] == [("box.ply", "skipped")]
    shutil.copy(meshes[2], folder)
    third = grasp_tool.batch(folder, out, **OPTIONS)
    assert [r["status"] for r in third["objects"]] == ["skipped", "done"]
    assert [Path(r["file"]).name for r in read_journal(out).values()] == ["box.ply", "capsule.obj"]
