"""The hostile-input corpus (tests/data/hostile, README.md there) through every entry point.

Each case runs `grasp-tool` as a process with a timeout and must give its documented exit code
and, for an error, one line on stderr starting `grasp-tool: error:` that names the problem
(never a traceback, a crash or a hang); nothing may be written on failure, and the output
folder of an earlier run (given with --force where the command has it) keeps every byte.
Where the Python API has the same entry point, it must raise ValueError (or OSError) naming
the file or field. The processes run a few at a time (their cost is mostly start-up).
"""
from __future__ import annotations

import concurrent.futures as cf
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

import grasp_tool
from conftest import DATA, YCB

H = DATA / "hostile"
SCRIPT = Path(sys.executable).with_name("grasp-tool")
TIMEOUT = 120  # s: far above any case's time on a loaded machine; a hang fails the case
FAST = ["--samples", "200", "--budget", "200", "--no-visuals", "--seed", "0"]
OPT = ["optimize", *FAST, "--out", "{OUT}", "--force", "--mesh"]  # + the mesh
ERROR = "grasp-tool: error: "


@dataclass
class Case:
    id: str
    args: list
    code: int
    needle: str  # regex the error line (or, for exit 0, stdout) must match
    stdin: str | None = None


def mesh(name, needle, code=2, *extra):
    """optimize --mesh NAME; a case that writes a result (exit 0 or 3) writes a fresh folder, not
    the earlier run's that the other cases read."""
    args = [*OPT, f"{{H}}/{name}", *extra]
    return Case(f"mesh:{name}", args if code == 2 else [a.replace("{OUT}", "{FRESH}") for a in args], code,
                needle)


def grasp_file(name, needle):
    return Case(f"grasp:{name}", ["evaluate", "--object", "screwdriver", "--samples", "200",
                                  "--grasp-file", f"{{H}}/{name}"], 2, needle)


def config(name, needle):
    # No --samples on the command line: it would win over the file's (docs/cli.md).
    return Case(f"config:{name}", ["optimize", "--config", f"{{H}}/{name}", "--budget", "200", "--no-visuals",
                                   "--out", "{OUT}", "--force"], 2, needle)


def trials(name, needle):
    return Case(f"trials:{name}", ["study", "analyze", f"{{H}}/{name}", "--out", "{OUT}", "--force"], 2,
                needle)


def option(id_, extra, needle, code=2):
    return Case(f"option:{id_}", ["optimize", "--object", "screwdriver", *FAST, "--out", "{OUT}", "--force",
                                  *extra], code, needle)


GOOD_FRAME = '{"points": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], "forces": [1, 1, 1]}'
BAD_FRAMES = "\n".join([
    '{"points": [[0.01, 0, 0], [0, 0.01, 0]], "forces": [1, 1, 1]}',      # 2 points, 3 forces
    '{"points": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], "forces": [1, NaN, 1]}',
    '{"points": [[0.01, 0, 0], [0, 0.01], [0, 0, 0.01]], "forces": [1, 1, 1]}',  # ragged
    '{"points": "here", "forces": [1, 1, 1]}',
    '{"points": [[1e400, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], "forces": [1, 1, 1]}',
    '{"points": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], "forces": [1, -1, 1]}',
    '{"points": [], "forces": []}',
    '{"points": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], "forces": [1, 1, 1], "pose": [0, 0, 0, 0, 0, 0, 0]}',
    '{"points": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], "forces": [1, 1, 1], "t": "now"}',
    '{"points": [[0.01, 0, 0]], "forcez": [1]}',
    "not json at all",
    "[1, 2, 3]",
    "",
    "{" * 100000,                                        # deep nesting
    "[" * 100000 + "]" * 100000,
    '{"points": [' + ",".join(["[0.01, 0, 0]"] * 200000) + '], "forces": [1]}',  # ~2.6 MB, 200000 fingers
    '{"points": "' + "x" * 20_000_000 + '", "forces": [1]}',                     # a 20 MB line
    GOOD_FRAME,
])

CASES = [
    # Meshes, every format assimp reads that users send
    mesh("stl_count_too_large.stl", r"header declares 1000 triangles"),
    mesh("stl_count_2e32.stl", r"header declares 4294967295 triangles"),
    mesh("stl_count_too_small.stl", r"stl_count_too_small\.stl: .*(STL|stl)"),
    mesh("stl_header_only.stl", r"no facets|no triangles"),
    mesh("stl_empty.stl", r"the file is empty"),
    mesh("stl_ascii_truncated.stl", r"stl_ascii_truncated\.stl: cannot be read"),
    mesh("stl_ascii_nan.stl", r"non-finite coordinate"),
    mesh("stl_ascii_inf.stl", r"non-finite coordinate"),
    mesh("stl_binary_nan.stl", r"non-finite coordinate"),
    mesh("stl_zero_area.stl", r"zero area"),
    mesh("png_named.stl", r"png_named\.stl: "),
    mesh("a_folder.stl", r"is a directory"),
    mesh("obj_index_out_of_range.obj", r"index out of range"),
    mesh("obj_index_zero.obj", r"obj_index_zero\.obj: .*(index|face)"),
    mesh("obj_negative_index.obj", r"index out of range"),
    mesh("obj_text.obj", r"no triangles"),
    mesh("ply_ascii_truncated.ply", r"no 'end_header'"),
    mesh("ply_binary_truncated.ply", r"ply_binary_truncated\.ply: .*(truncated|crashed|cannot be read)"),
    mesh("ply_vertex_count_huge.ply", r"declares 4294967295 vertex"),
    mesh("ply_face_index_out_of_range.ply", r"index is out of range"),
    mesh("ply_list_count_huge.ply", r"needs more memory than a file of its size may"),
    mesh("off_truncated.off", r"off_truncated\.off: "),
    mesh("off_count_huge.off", r"declares 2000000000 vertices"),
    mesh("off_face_index_out_of_range.off", r"face 4 .*index 77.*4 vertices"),
    mesh("gltf_broken_json.gltf", r"gltf_broken_json\.gltf: cannot be read"),
    mesh("gltf_missing_buffer.gltf", r"no_such_buffer\.bin"),
    mesh("gltf_remote_buffer.gltf", r"never\.bin"),
    mesh("glb_length_huge.glb", r"glb_length_huge\.glb: .*GLB"),
    mesh("glb_chunk_length_huge.glb", r"glb_chunk_length_huge\.glb: .*GLB"),
    mesh("dae_truncated.dae", r"malformed XML"),
    mesh("3mf_not_a_zip.3mf", r"3mf_not_a_zip\.3mf: cannot be read"),
    mesh("no_such_mesh.stl", r"no_such_mesh\.stl"),
    mesh("mesh.unknown", r"mesh\.unknown"),
    # Handled by design: a missing .mtl is fine; a non-manifold, open mesh loads with warnings
    # (exit 3 here: no force-closure grasp among 200 evaluations on its thin fin).
    mesh("obj_missing_mtl.obj", r"power\s+0\.5\s+epsilon", code=0),
    mesh("obj_nonmanifold.obj", r"(?s)non-manifold.*no force-closure grasp", 3, "--format", "json"),
    # Grasp and result files (evaluate --grasp-file)
    grasp_file("grasp_not_json.json", r"grasp_not_json\.json: not valid JSON"),
    grasp_file("grasp_empty.json", r"grasp_empty\.json: not valid JSON"),
    grasp_file("grasp_array.json", r"expected a JSON object, got list"),
    grasp_file("grasp_binary.json", r"grasp_binary\.json: not valid JSON"),
    grasp_file("grasp_unknown_key.json", r"unknown key 'targett'"),
    grasp_file("grasp_one_contact.json", r"expected a list of 2 to 16 contacts"),
    grasp_file("grasp_position_2d.json", r"'position' expected 3 numbers"),
    grasp_file("grasp_position_text.json", r"'position' must hold numbers"),
    grasp_file("grasp_nan.json", r"'position' has a value that is not finite"),
    grasp_file("grasp_overflow.json", r"'position' has a value that is not finite"),
    grasp_file("grasp_normal_not_unit.json", r"contact 1: 'normal' expected a unit vector, got length 3"),
    grasp_file("grasp_negative_force.json", r"contact 1: 'force' expected a normal force >= 0"),
    grasp_file("grasp_mu_negative.json", r"mu: expected a number >= 0, got -0\.5"),
    grasp_file("result_version_99.json", r"schema 'urn:grasp-tool:result-99' is not one this version reads"),
    grasp_file("grasp_deep.json", r"grasp_deep\.json: not valid JSON .*nest"),
    grasp_file("grasp_10000_contacts.json", r"expected a list of 2 to 16 contacts"),
    grasp_file("result_missing_results.json", r"results"),
    grasp_file("result_wrong_shape.json", r"results/0/contacts/0/position"),
    grasp_file("result_nan.json", r"result_nan\.json: contacts: 'position' has a value that is not finite"),
    grasp_file("result_1000_results.json", r"contact 1 is .* from the mesh surface"),
    Case("grasp:a directory", ["evaluate", "--object", "screwdriver", "--grasp-file", "{H}"], 2,
         r"is a directory"),
    # Config files
    config("config_not_toml.toml", r"not valid TOML"),
    config("config_unknown_key.toml", r"unknown key 'samplez'"),
    config("config_wrong_type.toml", r"'--samples'.*'many'"),
    config("config_negative_samples.toml", r"'--samples'.*-5"),
    config("config_nested_table.toml", r"unknown key 'mu'"),
    config("config_binary.toml", r"config_binary\.toml: not valid TOML"),
    # Study trial files
    trials("trials_bad_assisted.csv", r"trials_bad_assisted\.csv:3: field 'assisted'.*'maybe'"),
    trials("trials_missing_column.csv", r"trials_missing_column\.csv:1: field 'mu': missing"),
    trials("trials_nan_quality.csv", r"trials_nan_quality\.csv:2: field 'quality'"),
    trials("trials_short_row.csv", r"trials_short_row\.csv:2: expected 9 fields, got 3"),
    trials("trials_empty.csv", r"trials_empty\.csv:1: empty file"),
    trials("trials_binary.csv", r"trials_binary\.csv: .*UTF-8"),
    trials("trials_not_object.jsonl", r"trials_not_object\.jsonl:1: expected a JSON object"),
    trials("trials_not_json.jsonl", r"trials_not_json\.jsonl:1: not a JSON line"),
    trials("trials_huge_field.csv", r"trials_huge_field\.csv:2: "),
    # Assist: bad targets exit 2 before any frame; bad frames get {"error"} and the stream goes on
    Case("assist:target not a result", ["assist", "--object", "screwdriver", "--target",
                                        "{H}/grasp_not_json.json"], 2, r"grasp_not_json\.json"),
    Case("assist:target of another object", ["assist", "--object", "hammer", "--target", "{RESULT}"], 2,
         r"sha256|another|not .*object"),
    Case("assist:bad frames", ["assist", "--object", "screwdriver", "--target", "{RESULT}"], 0,
         r"^$", stdin=BAD_FRAMES),
    Case("assist:replay a log line that is not an object", ["assist", "--replay", "{H}/log_not_object.jsonl"],
         2, r"log_not_object\.jsonl:1: expected a JSON object, got list"),
    Case("assist:replay a log that is not JSON", ["assist", "--replay", "{H}/log_not_json.jsonl"],
         2, r"log_not_json\.jsonl:1: not a JSON line"),
    # Batch lists
    Case("batch:list with missing meshes", ["batch", "{H}/list_missing_meshes.txt", "--out", "{FRESH}",
                                            *FAST], 2, r"2 failed|failed"),
    Case("batch:empty list", ["batch", "{H}/list_empty.txt", "--out", "{FRESH}", *FAST], 2,
         r"no meshes given"),
    Case("batch:binary list", ["batch", "{H}/list_binary.txt", "--out", "{FRESH}", *FAST], 2,
         r"list_binary\.txt: expected a folder, a mesh file .* got a binary file"),
    Case("batch:out is a file", ["batch", "{H}/stl_empty.stl", "--out", "{H}/stl_empty.stl", *FAST], 2,
         r"stl_empty\.stl"),
    # Command-line options
    option("samples 0", ["--samples", "0"], r"'--samples'"),
    option("samples -5", ["--samples", "-5"], r"'--samples'"),
    option("samples 10^12", ["--samples", "1000000000000"], r"'--samples'.*1000000000000"),
    option("samples 2000000", ["--samples", "2000000"], r"'--samples'.*10<=x<=1000000"),
    option("samples 2^64", ["--samples", str(2 ** 64)], r"'--samples'"),
    option("mu -1", ["--mu", "-1"], r"'--mu'.*-1"),
    option("mu nan", ["--mu", "nan"], r"'--mu'.*nan"),
    option("mu inf", ["--mu", "inf"], r"'--mu'.*inf"),
    option("grasp pinch", ["--grasp", "pinch"], r"'--grasp'.*'pinch'"),
    option("contacts 0", ["--contacts", "0"], r"'--contacts'"),
    option("threads 0", ["--threads", "0"], r"'--threads'"),
    option("threads 10^6", ["--threads", "1000000"], r"'--threads'.*1000000"),
    option("seed 2^70", ["--seed", str(2 ** 70)], r"'--seed'"),
    option("seed -1", ["--seed", "-1"], r"'--seed'"),
    option("budget 10^30", ["--budget", str(10 ** 30)], r"'--budget'"),
    option("budget -1s", ["--budget", "-1s"], r"'--budget'"),
    option("scale nan", ["--scale", "nan"], r"'--scale'|scale"),
    option("max-aperture nan", ["--max-aperture", "nan"], r"'--max-aperture'"),
    option("min-spacing inf", ["--min-spacing", "inf"], r"'--min-spacing'"),
    option("regions nan", ["--regions", "nan"], r"'--regions'"),
    option("mass inf", ["--mass", "inf"], r"'--mass'"),
    option("mass nan", ["--mass", "nan"], r"'--mass'"),
    option("load nan", ["--load", "nan,0,0,0,0,0"], r"'--load'"),
    option("f-max 0", ["--f-max", "0"], r"'--f-max'"),
    option("certify-seconds nan", ["--certify", "--certify-seconds", "nan"], r"'--certify-seconds'"),
    Case("option:mesh missing", ["optimize", "--mesh", "{H}/no_such_mesh.stl", *FAST, "--out", "{OUT}", "--force"],
         2, r"no_such_mesh\.stl.*does not exist"),
    Case("option:out into a file", ["optimize", "--object", "screwdriver", *FAST, "--out", "{RESULT}"], 2,
         r"result\.json"),
    Case("option:out below a file", ["optimize", "--object", "screwdriver", *FAST, "--out", "{RESULT}/sub"],
         2, r"result\.json"),
    Case("option:read-only out", ["optimize", "--object", "screwdriver", *FAST, "--out", "{RO}/out"], 2,
         r"cannot be (created|written)|[Pp]ermission|not permitted|[Rr]ead-only"),
    Case("option:evaluate target nan", ["evaluate", "--object", "screwdriver", "--grasp-file", "{RESULT}",
                                        "--target", "nan"], 2, r"--target"),
    Case("option:evaluate cone edges 0", ["evaluate", "--object", "screwdriver", "--grasp-file", "{RESULT}",
                                          "--cone-edges", "0"], 2, r"'--cone-edges'"),
    Case("option:evaluate cone edges 10^9", ["evaluate", "--object", "screwdriver", "--grasp-file",
                                             "{RESULT}", "--cone-edges", "1000000000"], 2, r"'--cone-edges'"),
    Case("option:evaluate surface tolerance -1", ["evaluate", "--object", "screwdriver", "--grasp-file",
                                                  "{RESULT}", "--surface-tolerance", "-1"], 2,
         r"'--surface-tolerance'"),
    Case("option:unknown command", ["fly"], 2, r"No such command 'fly'"),
]


def _generated(d: Path) -> dict:
    """Cases too large or too coupled to an earlier run to commit as files."""
    contact = {"position": [0.01, 0.0, 0.0]}
    return {
        "grasp_deep.json": "[" * 100000 + "]" * 100000,
        "grasp_10000_contacts.json": json.dumps({"contacts": [contact] * 10000}),
        "trials_huge_field.csv": ("participant,object,grasp,mu,assisted,trial,quality,value,duration\n"
                                  + "P" * 200000 + ",hammer,power,0.5,0,1,0.01,0.8,12\n"),
    }


def _digest(folder: Path) -> dict:
    """Every file below `folder` (relative path -> sha256), and every folder."""
    out = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        out[rel] = hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "dir"
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Every case, run once (a few at a time), with the earlier output's digest before and after."""
    base = tmp_path_factory.mktemp("hostile")
    earlier = base / "earlier"
    subprocess.run([str(SCRIPT), "optimize", "--object", "screwdriver", *FAST, "--out", str(earlier)],
                   check=True, capture_output=True, timeout=TIMEOUT)
    result = earlier / "result.json"
    doc = json.loads(result.read_text())
    gen = base / "generated"
    gen.mkdir()
    for name, text in _generated(gen).items():
        (gen / name).write_text(text)
    # result.json variants: from the earlier run, each broken in one place.
    missing = {k: v for k, v in doc.items() if k != "results"}
    wrong_shape = json.loads(result.read_text())
    wrong_shape["results"][0]["contacts"][0]["position"] = [0.1, 0.2]
    nan = result.read_text().replace(json.dumps(doc["results"][0]["contacts"][0]["position"][0]), "NaN", 1)
    many = json.loads(result.read_text())
    far = json.loads(result.read_text())["results"][0]
    far["contacts"][0]["position"] = [1.0, 1.0, 1.0]
    # 1000 grasps (the schema check costs about 1.6 ms of CPU each; 10000 are measured by
    # bench/bench_limits.py); the first one picked is 1.7 m off the surface.
    many["results"] = [far] * 1000
    (gen / "result_missing_results.json").write_text(json.dumps(missing))
    (gen / "result_wrong_shape.json").write_text(json.dumps(wrong_shape))
    (gen / "result_nan.json").write_text(nan)
    (gen / "result_1000_results.json").write_text(json.dumps(many))
    ro = base / "read-only"
    ro.mkdir()
    ro.chmod(0o555)
    if os.geteuid() == 0:  # root writes anywhere it may chmod: a folder of sysfs it may not
        ro = Path("/sys")
    before = _digest(earlier)

    def run(case: Case):
        fresh = base / f"fresh-{abs(hash(case.id))}"
        subst = {"H": str(H), "OUT": str(earlier), "RESULT": str(result), "FRESH": str(fresh), "RO": str(ro)}
        args = []
        for a in case.args:
            a = a.format(**subst)
            if a.startswith(str(H) + "/") and not Path(a).exists() and (gen / Path(a).name).exists():
                a = str(gen / Path(a).name)
            args.append(a)
        try:
            proc = subprocess.run([str(SCRIPT), *args], input=case.stdin if case.stdin is not None else "",
                                  capture_output=True, text=True, timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            return case, None, fresh
        return case, proc, fresh

    workers = min(4, len(CASES))
    with cf.ThreadPoolExecutor(workers) as pool:
        done = {case.id: (proc, fresh) for case, proc, fresh in pool.map(run, CASES)}
    leftovers = sorted(p.name for p in base.iterdir() if ".staging" in p.name)
    return {"done": done, "before": before, "after": _digest(earlier), "leftovers": leftovers,
            "earlier": earlier}


def test_corpus_is_large_enough():
    files = [p for p in H.iterdir() if p.name not in ("README.md", "make_corpus.py")]
    assert len(files) >= 40 and len(CASES) >= 40


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_input_through_the_command(runs, case):
    proc, fresh = runs["done"][case.id]
    assert proc is not None, f"no answer within {TIMEOUT} s (a hang)"
    assert proc.returncode == case.code, (proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    if case.code == 2:
        lines = [line for line in proc.stderr.splitlines() if line.strip()]
        errors = [line for line in lines if line.startswith(ERROR)]
        if case.id.startswith("batch:list with"):  # failed objects: the errors are in the summary
            assert re.search(case.needle, proc.stdout) and (fresh / "summary.json").exists()
            summary = json.loads((fresh / "summary.json").read_text())
            assert [o["status"] for o in summary["objects"]] == ["failed", "failed"]
            assert "no_such_mesh.stl" in summary["objects"][0]["error"]
            return
        assert len(errors) == 1 and lines[-1] == errors[0], proc.stderr
        assert re.search(case.needle, errors[0]), errors[0]
        if case.id.startswith(("mesh:", "option:", "config:")) or case.id == "batch:empty list":
            assert proc.stdout == "", proc.stdout[:500]
        if not case.id.startswith("batch:list with"):
            assert not fresh.exists(), f"{fresh} was written on failure"
    elif case.stdin is not None:  # the assist stream: one answer per line, bad ones with an error
        out = [json.loads(line) for line in proc.stdout.splitlines()]
        assert len(out) == len(case.stdin.split("\n")), len(out)
        assert all(o["error"] for o in out[:-1]), [o for o in out if not o["error"]]
        assert out[-1]["error"] == "" and out[-1]["fingers"] == 3
        assert all(len(json.dumps(o)) < 20000 for o in out), "an error echoes a huge input back"
        assert re.search(case.needle, proc.stderr), proc.stderr
    else:
        assert re.search(case.needle, proc.stdout + proc.stderr), proc.stdout[-2000:] + proc.stderr[-2000:]


def test_earlier_output_is_untouched(runs):
    """Every case that wrote with --force into the earlier run's folder failed without harm."""
    assert not [c.id for c in CASES if c.code != 2 and "{OUT}" in c.args]  # those write on purpose
    assert runs["after"] == runs["before"]
    assert runs["leftovers"] == []
    assert not [p for p in runs["earlier"].parent.iterdir() if p.name.startswith(".")]


# --- the same inputs through the Python API -------------------------------------------------

MESH_FILES = [c.args[-1].split("/", 1)[1] for c in CASES if c.id.startswith("mesh:") and c.code == 2]


@pytest.mark.parametrize("name", MESH_FILES)
def test_hostile_mesh_through_load_object(name):
    path = H / name
    with pytest.raises((ValueError, OSError)) as info:
        grasp_tool.load_object(str(path), samples=50)
    assert name in str(info.value)


GRASP_FILES = [c.args[-1].split("/", 1)[1] for c in CASES if c.id.startswith("grasp:grasp_")
               and (H / c.args[-1].split("/", 1)[1]).exists()]


@pytest.mark.parametrize("name", GRASP_FILES)
def test_hostile_grasp_file_through_read_grasps(name):
    with pytest.raises(ValueError) as info:
        grasp_tool.read_grasps(H / name)
    assert name in str(info.value)


TRIAL_FILES = [c.args[2].split("/", 1)[1] for c in CASES if c.id.startswith("trials:")
               and (H / c.args[2].split("/", 1)[1]).exists()]


@pytest.mark.parametrize("name", TRIAL_FILES)
def test_hostile_trials_through_read_trials(name):
    from grasp_tool.study_analysis import read_trials

    with pytest.raises(ValueError) as info:
        read_trials(H / name)
    assert name in str(info.value)


@pytest.mark.parametrize("name", ["list_missing_meshes.txt", "list_empty.txt", "list_binary.txt"])
def test_hostile_batch_lists_through_collect_meshes(name):
    from grasp_tool.batch import collect_meshes

    if name == "list_missing_meshes.txt":  # a missing listed mesh is a failed object, not an error
        assert [Path(p).name for p in collect_meshes([H / name])] == ["no_such_mesh.stl", "stl_empty.stl"]
        return
    with pytest.raises(ValueError) as info:
        collect_meshes([H / name])
    assert name in str(info.value) or "no meshes" in str(info.value)


def test_hostile_frames_through_the_session(runs):
    obj = grasp_tool.load_object("screwdriver", samples=200)
    session = grasp_tool.AssistSession(obj, str(runs["earlier"] / "result.json"))
    from grasp_tool.assist_stream import process_line

    lines = BAD_FRAMES.split("\n")
    for line in lines[:-1]:
        _, out = process_line(session, line)
        assert out["error"], line[:80]
    assert process_line(session, lines[-1])[1]["error"] == ""
