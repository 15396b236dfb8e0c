"""Live assistance through Python and the `grasp-tool assist` stream: the API's names, the
target forms, the same frame through C++ (the raw binding), Python and the stream, bad
frames, the session log's round trip, and the ZeroMQ transport on loopback."""
import json
import math
import socket
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import grasp_tool
from grasp_tool import assist_stream, cli
from grasp_tool.assist import AssistFrame, Suggestion

SCRIPT = Path(sys.executable).with_name("grasp-tool")


@pytest.fixture(scope="module")
def obj():
    return grasp_tool.load_object("screwdriver", samples=400, seed=3)


@pytest.fixture(scope="module")
def results(obj):
    # The seed of result_json's run: the same (refined) targets.
    return grasp_tool.optimize(obj, grasp="both", budget=3000, seed=3, threads=1)


@pytest.fixture(scope="module")
def result_json(tmp_path_factory):
    out = tmp_path_factory.mktemp("assist") / "run"
    r = CliRunner().invoke(cli.main, ["optimize", "--object", "screwdriver", "--out", str(out), "--no-visuals",
                                      "--samples", "400", "--budget", "3000", "--seed", "3", "--grasp", "both"])
    assert r.exit_code == 0, r.output
    return out / "result.json"


def walk(session, p, length, rng):
    """`length` metres along the surface from p in a random tangent direction."""
    q, n, _, _ = session._core.nearest(p)
    t = rng.normal(size=3)
    for _ in range(int(length / 5e-4)):
        t -= t.dot(n) * n
        t /= np.linalg.norm(t)
        q, n, _, _ = session._core.nearest(q + 5e-4 * t)
    return q


def test_api_names_and_types(obj, results):
    power = results[0]
    session = grasp_tool.AssistSession(obj, power, grasp="power", mu=0.5)
    frame = session.update(power.best.points, np.ones(3), pose=None, t=2.0)
    assert isinstance(frame, AssistFrame) and frame.error == "" and frame.t == 2.0
    assert frame.force_closure and frame.value == pytest.approx(1.0, abs=1e-12)
    assert frame.placement_value == pytest.approx(1.0, abs=1e-12)
    assert frame.quality == pytest.approx(power.best.quality, rel=1e-9)  # the search's epsilon
    for name in ("quality", "value", "placement_quality", "placement_value"):
        assert isinstance(getattr(frame, name), float)
    assert frame.slipping.shape == (3,) and frame.slipping.dtype == bool
    assert frame.in_contact.all() and frame.distance.shape == (3,)
    assert frame.weakest_direction.shape == (6,)
    assert abs(np.linalg.norm(frame.weakest_direction) - 1) < 1e-9
    assert len(frame.suggestions) == 3 and isinstance(frame.suggestions[0], Suggestion)
    s = frame.suggestions[1]
    assert s.target_index == 1 and s.displacement.shape == (3,) and s.direction.shape == (3,)
    assert isinstance(s.predicted_gain, float) and isinstance(s.force_change, float)
    assert np.allclose(session.target_points, power.best.points, atol=1e-12)


def test_forces_scale_epsilon_placement_does_not(obj, results):
    """The issue's example: forces (1, 0.5, 2) N against f_max 1 N move epsilon; the
    placement quality stays the target's."""
    session = grasp_tool.AssistSession(obj, results[0])
    f = session.update(results[0].best.points, [1.0, 0.5, 2.0])
    q = grasp_tool.grasp_quality(results[0].best.points, results[0].best.normals, mu=0.5,
                                 torque_scale=obj.radius, forces=[1.0, 0.5, 2.0])
    assert f.epsilon == pytest.approx(q.epsilon, rel=1e-9) and f.epsilon != pytest.approx(f.placement_epsilon)
    assert f.placement_value == pytest.approx(1.0, abs=1e-12)


def test_target_forms_agree(obj, results, result_json):
    power = results[0]
    doc = json.loads(result_json.read_text())
    row = next(r for r in doc["results"] if r["grasp"] == "power")
    pts = np.array([c["position"] for c in row["contacts"]])
    forms = [grasp_tool.AssistSession(obj, result_json, grasp="power"),
             grasp_tool.AssistSession(obj, doc, grasp="power"),
             grasp_tool.AssistSession(obj, str(result_json), grasp="power", mu=0.5),
             grasp_tool.AssistSession(obj, pts)]
    for s in forms:
        assert np.allclose(s.target_points, pts, atol=1e-12)
        assert s.target_quality == pytest.approx(row["quality"]["value"], rel=1e-9)
    assert forms[0].grasp == "power" and forms[0].mu == 0.5
    prec = grasp_tool.AssistSession(obj, results, grasp="precision")
    assert prec.grasp == "precision"
    assert prec.target_quality == pytest.approx(results[1].best.precision, rel=1e-9)
    spec = grasp_tool.read_grasps(result_json, grasp="power")[0]  # the library's reader
    from_spec = grasp_tool.AssistSession(obj, spec)
    assert np.allclose(from_spec.target_points, pts, atol=1e-12)
    assert (from_spec.grasp, from_spec.mu) == ("power", 0.5)
    with pytest.raises(ValueError, match="several results"):
        grasp_tool.AssistSession(obj, result_json)
    with pytest.raises(ValueError, match="no force-closure result"):
        grasp_tool.AssistSession(obj, result_json, grasp="power", mu=0.9)


def test_bad_targets_raise(obj, results):
    with pytest.raises(ValueError, match="target contact 0"):
        grasp_tool.AssistSession(obj, results[0].best.points + 1.0)
    with pytest.raises(ValueError, match=r"\(n, 3\)"):
        grasp_tool.AssistSession(obj, np.zeros((3, 2)))
    with pytest.raises(ValueError, match="not force closure"):
        grasp_tool.AssistSession(obj, results[0].best.points[:2])
    with pytest.raises(ValueError, match="grasp"):
        grasp_tool.AssistSession(obj, results[0], grasp="strong")
    hammer = grasp_tool.load_object("hammer", samples=50)
    doc = {"object": {"name": "screwdriver", "sha256": obj.sha256}, "results": []}
    with pytest.raises(ValueError, match="not this one"):
        grasp_tool.AssistSession(hammer, doc)


@pytest.mark.parametrize("points, forces, pose, t, word", [
    (np.zeros((2, 3)), np.ones(2), None, None, "points: expected 3 x 3"),
    (np.zeros(9), np.ones(3), None, None, "points"),
    ("abc", np.ones(3), None, None, "points"),
    ([[0, 0, 0], [1, 1]], np.ones(3), None, None, "points"),
    (None, np.ones(3), None, None, "points"),
    ("target", np.ones((3, 2)), None, None, "forces"),
    ("target", [1, -1, 1], None, None, "forces: expected normal forces >= 0"),
    ("target", [1, math.nan, 1], None, None, "NaN"),
    ("nan", np.ones(3), None, None, "finger 0"),
    ("target", np.ones(3), [0, 0, 0, 0, 0, 0, 0], None, "pose"),
    ("target", np.ones(3), [1, 2], None, "pose"),
    ("target", np.ones(3), {"position": [0, 0, 0]}, None, "pose"),
    ("target", np.ones(3), None, "soon", "t: expected a number"),
])
def test_bad_frames_give_an_error_and_the_session_goes_on(obj, results, points, forces, pose, t, word):
    session = grasp_tool.AssistSession(obj, results[0])
    target = results[0].best.points
    if isinstance(points, str) and points == "target":
        points = target
    elif isinstance(points, str) and points == "nan":
        points = target.copy()
        points[0, 0] = np.nan
    f = session.update(points, forces, pose=pose, t=t)
    assert word in f.error and not f.force_closure and f.value == 0.0
    assert session.update(target, np.ones(3)).value == pytest.approx(1.0, abs=1e-12)


def test_world_frame_pose_set_once_or_per_frame(obj, results):
    from scipy.spatial.transform import Rotation

    session = grasp_tool.AssistSession(obj, results[0])
    rng = np.random.default_rng(4)
    p = np.array([walk(session, q, 0.012, rng) for q in results[0].best.points])
    a = session.update(p, [1.0, 0.7, 1.3]).to_dict()
    rot = Rotation.from_rotvec([0.3, -1.1, 0.4])
    t = np.array([0.5, 0.2, -0.3])
    world = rot.apply(p + obj.frame_origin) + t
    pose = list(t) + list(rot.as_quat())  # scipy: scalar last, like the session
    for b in (session.update(world, [1.0, 0.7, 1.3], pose=pose).to_dict(),
              session.update(world, [1.0, 0.7, 1.3], pose={"position": t, "quaternion": rot.as_quat()}).to_dict()):
        for key in ("epsilon", "placement_epsilon", "value", "contacts", "force_closure"):
            assert b[key] == pytest.approx(a[key], rel=1e-9, abs=1e-12), key
        assert np.allclose(b["points"], a["points"], atol=1e-9)
    session.set_pose(pose)
    assert session.update(world, [1.0, 0.7, 1.3]).epsilon == pytest.approx(a["epsilon"], rel=1e-9)
    with pytest.raises(ValueError, match="pose"):
        session.set_pose([0, 0, 0])


def test_perturbed_grasp_converges_python(ycb_dir):
    """The C++ tests run this on the screwdriver and a YCB scan in both grasp types; here once
    through the Python API on the YCB flat screwdriver."""
    obj = grasp_tool.load_object(ycb_dir / "044_flat_screwdriver.stl", samples=800, seed=2)
    res = grasp_tool.optimize(obj, budget=3000, seed=2, threads=1)
    session = grasp_tool.AssistSession(obj, res)
    rng = np.random.default_rng(8)
    p = np.array([walk(session, q, rng.uniform(0.01, 0.03), rng) for q in res.best.points[[2, 0, 1]]])
    for _ in range(40):
        f = session.update(p, np.ones(3))
        p = np.array([session._core.nearest(f.points[i] + f.suggestions[i].displacement / 3)[0] for i in range(3)])
    end = session.update(p, np.ones(3))
    assert end.force_closure and end.quality == pytest.approx(session.target_quality, rel=0.01)


# ---- the stream ------------------------------------------------------------------------------

def frames_for(results, session):
    target = results[0].best.points
    rng = np.random.default_rng(5)
    moved = np.array([walk(session, q, 0.015, rng) for q in target])
    return [
        {"points": target.tolist(), "forces": [1, 1, 1], "t": 0.0, "id": "a"},
        {"points": moved.tolist(), "forces": [0.4, 1.2, 0.9], "t": 0.001},
        {"points": moved.tolist(), "forces": (session.target_normals * 0.8).tolist(), "t": 0.002},
    ]


def test_same_frame_through_cpp_python_and_stream(obj, results, result_json, tmp_path):
    session = grasp_tool.AssistSession(obj, result_json, grasp="power")
    frames = frames_for(results, session)
    lines = "\n".join(json.dumps(f) for f in frames) + "\n"
    proc = subprocess.run([str(SCRIPT), "assist", "--object", "screwdriver", "--target", str(result_json),
                           "--grasp", "power"], input=lines, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(out) == len(frames)
    for f, o in zip(frames, out):
        raw = session._core.update(np.array(f["points"]), np.array(f["forces"], float), None, f["t"])  # C++
        py = session.update(f["points"], f["forces"], t=f["t"]).to_dict()  # Python
        assert o.pop("id", "a") == f.get("id", "a")
        assert o == py  # the stream: the same JSON, number for number
        for key in ("epsilon", "quality", "value", "placement_quality"):
            assert py[key] == raw[key]
        assert np.array_equal(np.array([s["direction"] for s in py["suggestions"]]), raw["direction"])
        assert [s["target_index"] for s in py["suggestions"]] == raw["target_index"].tolist()
    assert out[0]["value"] == pytest.approx(1.0, abs=1e-12)


def test_stream_bad_lines_log_round_trip(obj, results, result_json, tmp_path):
    session = grasp_tool.AssistSession(obj, result_json, grasp="power")
    good = frames_for(results, session)
    target = results[0].best.points
    far = (target * 10).tolist()
    lines = [json.dumps(good[0]), "{not json", "", "[1, 2, 3]", '{"points": [[0, 0, 0]]}',
             '{"points": [[NaN, 0, 0], [0, 0, 0], [0, 0, 0]], "forces": [1, 1, 1]}',
             json.dumps({"points": [far[0], far[1], target[2].tolist()], "forces": [1, 1, 1]}),
             json.dumps({"points": target.tolist(), "forces": [1, 1, 1], "colour": "red"}),
             json.dumps({"points": target[:2].tolist(), "forces": [1, 1]}),
             json.dumps(good[1])]
    log = tmp_path / "session.jsonl"
    r = CliRunner().invoke(cli.main, ["assist", "--object", "screwdriver", "--target", str(result_json),
                                      "--grasp", "power", "--log", str(log)], input="\n".join(lines) + "\n")
    assert r.exit_code == 0, r.output
    out = [json.loads(line) for line in r.stdout.splitlines()]
    assert len(out) == len(lines)
    assert out[0]["error"] == "" and out[0]["value"] == pytest.approx(1.0, abs=1e-12)
    assert out[1] == {"error": out[1]["error"]} and "not valid JSON" in out[1]["error"]
    assert "empty line" in out[2]["error"]
    assert "expected a JSON object" in out[3]["error"]
    assert "missing key(s) ['forces']" in out[4]["error"]
    assert "NaN or Inf at finger 0" in out[5]["error"] and out[5]["force_closure"] is False
    assert out[6]["error"] == "" and out[6]["force_closure"] is False
    assert "1 finger in contact, force closure needs at least 3" in out[6]["reason"]
    assert "unknown key(s) ['colour']" in out[7]["error"]
    assert "points: expected 3 x 3 (fingers x xyz, m), got 2 x 3" in out[8]["error"]
    assert out[9]["error"] == "" and out[9]["contacts"] == 3
    # The log: a header, then one record per line with the input and the very same output.
    header, records = assist_stream.read_log(log)
    assert header["schema"] == assist_stream.LOG_SCHEMA and header["object"]["name"] == "screwdriver"
    assert header["parameters"]["grasp"] == "power" and header["parameters"]["mu"] == 0.5
    assert np.allclose(header["target"]["points"], session.target_points)
    assert [rec["output"] for rec in records] == out
    assert [rec["line"] for rec in records] == list(range(1, len(lines) + 1))
    assert records[1]["input"] == {"raw": "{not json"}
    assert records[5]["input"]["points"][0][0] is None  # NaN logged as null
    # Replaying the logged inputs through a session built from the header reproduces it.
    p = header["parameters"]
    again = grasp_tool.AssistSession(obj, np.array(header["target"]["contacts"]), grasp=p["grasp"], mu=p["mu"],
                                     f_max=p["f_max"], torque_scale=p["torque_scale"], cone_edges=p["cone_edges"],
                                     contact_tolerance=p["contact_tolerance"], step=p["step"])
    for rec in records:
        if "points" in rec["input"] and rec["output"]["error"] == "":
            frame = again.update(rec["input"]["points"], rec["input"]["forces"], rec["input"].get("pose"),
                                 rec["input"].get("t")).to_dict()
            frame.update({"id": rec["output"]["id"]} if "id" in rec["output"] else {})
            assert frame == rec["output"]


def test_stream_empty_input_and_bad_target(tmp_path, result_json):
    r = CliRunner().invoke(cli.main, ["assist", "--object", "screwdriver", "--target", str(result_json),
                                      "--grasp", "power"], input="")
    assert r.exit_code == 0 and r.stdout == ""
    proc = subprocess.run([str(SCRIPT), "assist", "--object", "screwdriver", "--target", str(result_json)],
                          input="", capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "several results" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    proc = subprocess.run([str(SCRIPT), "assist", "--object", "hammer", "--target", str(result_json),
                           "--grasp", "power"], input="", capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2 and "not this one" in proc.stderr


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_zmq_request_reply_on_loopback(obj, results, result_json):
    zmq = pytest.importorskip("zmq")
    session = grasp_tool.AssistSession(obj, result_json, grasp="power")
    frames = frames_for(results, session)
    address = f"tcp://127.0.0.1:{free_port()}"
    served = {}
    server = threading.Thread(target=lambda: served.update(n=assist_stream.serve_zmq(session, address, "rep")))
    server.start()
    ctx = zmq.Context()
    req = ctx.socket(zmq.REQ)
    req.setsockopt(zmq.RCVTIMEO, 20000)
    req.connect(address)
    try:
        replies = []
        for f in frames + [{"bad": 1}]:
            req.send_string(json.dumps(f))
            replies.append(json.loads(req.recv_string()))
        req.send_string(json.dumps({"stop": True}))
        assert json.loads(req.recv_string()) == {"stopped": True, "frames": len(frames) + 1}
    finally:
        req.close(linger=0)
        ctx.term()
        server.join(30)
    assert served["n"] == len(frames) + 1
    check = grasp_tool.AssistSession(obj, result_json, grasp="power")
    for f, r in zip(frames, replies):
        expected = check.update(f["points"], f["forces"], t=f["t"]).to_dict()
        r.pop("id", None)
        assert r == expected
    assert "unknown key(s) ['bad']" in replies[-1]["error"]


def test_zmq_push_publish_on_loopback(obj, results, result_json):
    zmq = pytest.importorskip("zmq")
    session = grasp_tool.AssistSession(obj, result_json, grasp="power")
    frames = frames_for(results, session)
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    server = threading.Thread(target=assist_stream.serve_zmq, args=(session, address, "pub"),
                              kwargs={"max_frames": len(frames)})
    server.start()
    ctx = zmq.Context()
    sub = ctx.socket(zmq.SUB)
    sub.setsockopt_string(zmq.SUBSCRIBE, "")
    sub.setsockopt(zmq.RCVTIMEO, 20000)
    sub.connect(f"tcp://127.0.0.1:{port + 1}")
    push = ctx.socket(zmq.PUSH)
    push.connect(address)
    try:
        import time
        time.sleep(0.3)  # let the subscription reach the publisher (pub/sub drops earlier messages)
        for f in frames:
            push.send_string(json.dumps(f))
        got = [json.loads(sub.recv_string()) for _ in frames]
    finally:
        push.close(linger=0)
        sub.close(linger=0)
        ctx.term()
        server.join(30)
    assert [g["t"] for g in got] == [f["t"] for f in frames]
    assert got[0]["value"] == pytest.approx(1.0, abs=1e-12)
