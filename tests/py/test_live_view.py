"""The live view (issue 14): served on 127.0.0.1, decimated, never slowing the frame loop,
replaying logs, and drawn by a real browser (headless Chromium)."""
import io
import json
import os
import shutil
import socket
import subprocess
import sys
import threading
import time
import urllib.request
import warnings

import numpy as np
import pytest

import grasp_tool as gt
from grasp_tool import live_view

CHROMIUM = shutil.which("chromium")
CHROMEDRIVER = shutil.which("chromedriver")


@pytest.fixture(scope="module")
def setup():
    obj = gt.load_object("screwdriver", samples=400, seed=0)
    res = gt.optimize(obj, budget=600, seed=0)
    assert res.found
    session = gt.AssistSession(obj, res)
    return obj, res, session


def frame_points(session, moved=None):
    p = np.array(session.target_points, dtype=float)
    if moved is not None:
        p[0] = moved
    return p


def test_serves_page_scene_and_events_on_loopback(setup):
    obj, _, session = setup
    with session.serve_view() as view:
        assert view.address[0] == "127.0.0.1"
        page = urllib.request.urlopen(view.url, timeout=5).read().decode()
        assert "EventSource" in page
        # Nothing from the network: no absolute URL, no external script or style sheet.
        assert "http://" not in page and "https://" not in page
        assert "<script src" not in page and "<link" not in page
        scene = json.loads(urllib.request.urlopen(view.url + "scene.json", timeout=5).read())
        assert len(scene["target"]["points"]) == 3
        assert np.frombuffer(__import__("base64").b64decode(scene["object"]["f"]), "<u4").size == 3 * len(obj.faces)
        frame = session.update(frame_points(session), [1.0, 1.0, 1.0])
        got = json.loads(urllib.request.urlopen(view.url + "frame.json", timeout=5).read())
        assert got["quality"] == pytest.approx(frame.quality) and got["force_closure"] == frame.force_closure
    with pytest.warns(UserWarning, match="not only on this machine"):
        other = live_view.LiveView(session, host="0.0.0.0")
    other.close()


def feed(session, seconds, hz=1000.0):
    """Frames at about `hz` for `seconds`; returns the frames per second achieved."""
    p = frame_points(session)
    n, start = 0, time.monotonic()
    while time.monotonic() - start < seconds:
        session.update(p, [1.0, 1.0, 1.0], t=n)
        n += 1
        wait = start + n / hz - time.monotonic()  # read the clock once: it moves between reads
        if wait > 0:
            time.sleep(wait)
    return n / (time.monotonic() - start)


READER = """
import sys, time, urllib.request
stamps = []
with urllib.request.urlopen(sys.argv[1] + "events", timeout=10) as r:
    end = time.monotonic() + float(sys.argv[2])
    for line in r:
        if line.startswith(b"data: "):
            stamps.append(time.monotonic())
        if time.monotonic() > end:
            break
print(len(stamps), stamps[-1] - stamps[0] if len(stamps) > 1 else 0.0)
"""


def test_pages_get_display_rate_updates_of_fast_frames(setup):
    _, _, session = setup
    with session.serve_view(rate=60) as view:
        # The page is another process (as a browser is): its reading does not share our GIL.
        reader = subprocess.Popen([sys.executable, "-c", READER, view.url, "2.5"],
                                  stdout=subprocess.PIPE, text=True)
        try:
            assert live_view.wait_for_clients(view)
            fps = feed(session, 3.0)
            count, span = reader.communicate(timeout=30)[0].split()
        finally:  # never leave the reader running into later tests, whatever failed
            if reader.poll() is None:
                reader.kill()
            reader.communicate()
    assert fps > 100  # the loop itself was fast
    rate = (int(count) - 1) / float(span)
    assert 30 <= rate <= 61, (rate, count)  # decimated to <= 60/s, and at least 30/s


def test_stalled_or_closed_pages_do_not_slow_the_frame_loop(setup):
    _, _, session = setup
    with session.serve_view(rate=60) as view:
        base = feed(session, 1.0, hz=1e9)
        # A page that connects and never reads, and one that closes at once.
        host, port = view.address
        stalled = socket.create_connection((host, port))
        stalled.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        stalled.sendall(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
        closed = socket.create_connection((host, port))
        closed.sendall(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
        closed.close()
        assert live_view.wait_for_clients(view)
        time.sleep(0.5)
        with_stalled = feed(session, 1.0, hz=1e9)
        stalled.close()
    # The frame loop only hands a reference over: a stalled reader costs it nothing but
    # scheduling noise on a 2-core machine.
    assert with_stalled >= 0.6 * base, (base, with_stalled)


def make_log(setup, tmp_path, frames=40):
    from grasp_tool import assist_stream
    from grasp_tool import results as R

    obj, res, session = setup
    target = tmp_path / "result.json"
    entry = R.result_entry(obj, res, "power", 0.5, obj.radius)
    doc = R.document(object_=R.object_entry(obj, name="screwdriver"), parameters={}, results=[entry],
                     files={"result": "result.json", "report": None, "viewer": None}, version="0")
    target.write_text(json.dumps(doc))
    rng = np.random.default_rng(0)
    lines = []
    for k in range(frames):
        p = frame_points(session) + rng.normal(0, 0.002, (3, 3))
        lines.append(json.dumps({"points": p.tolist(), "forces": [1.0, 0.8, 1.2], "t": k * 0.01}))
    lines.insert(5, "not json")
    log = tmp_path / "session.jsonl"
    out = io.StringIO()
    with open(log, "w") as f:
        head = assist_stream.header(session, {"name": "screwdriver", "builtin": True, "sha256": obj.sha256},
                                    str(target), "0")
        assist_stream.run(session, lines, out, log=f, header=head)
    return log, [json.loads(x) for x in out.getvalue().splitlines()]


def test_replay_gives_the_live_results(setup, tmp_path):
    log, live = make_log(setup, tmp_path)
    out = io.StringIO()
    assert live_view.replay_command(log, speed=0, stdout=out, stderr=io.StringIO()) == 0
    replayed = [json.loads(x) for x in out.getvalue().splitlines()]
    assert replayed == live and any("error" in r and len(r) == 1 for r in replayed)
    # At the recorded pace: the log's frames span their receive times.
    from grasp_tool.assist_stream import read_log

    _, frames = read_log(log)
    now = [0.0]  # a fake clock that only the replay's sleeps advance
    slept = []

    def sleep(dt):
        slept.append(dt)
        now[0] += dt

    again = live_view.replay(live_view.session_from_log(read_log(log)[0], setup[0]), frames,
                             speed=0.5, sleep=sleep, clock=lambda: now[0])
    stamps = [live_view._timestamp(f["received"]) for f in frames]
    assert sum(slept) == pytest.approx((stamps[-1] - stamps[0]) / 0.5, rel=1e-6, abs=1e-6)
    assert again == live


def test_replay_from_the_command_line(setup, tmp_path):
    log, live = make_log(setup, tmp_path, frames=10)
    proc = subprocess.run([sys.executable, "-m", "grasp_tool.cli", "assist", "--replay", str(log),
                           "--speed", "0"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert [json.loads(x) for x in proc.stdout.splitlines()] == live


# ---- a real browser ------------------------------------------------------------------------

def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=900,700",
              "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu-sandbox"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)


def png(driver):
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(driver.get_screenshot_as_png())).convert("RGB")).astype(int)


def mask(img, rgb, tol=40):
    return np.all(np.abs(img - np.array(rgb)) <= tol, axis=2)


@pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER), reason="needs Debian's chromium and chromium-driver")
def test_browser_draws_targets_and_follows_a_moving_finger(setup):
    pytest.importorskip("selenium")
    obj, _, session = setup
    # Finger 0 on its target, then moved to the sample point farthest from it.
    target = frame_points(session)
    far = obj.samples.points[np.argmax(np.linalg.norm(obj.samples.points - target[0], axis=1))]
    with session.serve_view(rate=30) as view:
        driver = browser()
        try:
            driver.get(view.url)
            shots = []
            for p0 in (target[0], far):
                seen = driver.execute_script("return window.liveFrames || 0")
                deadline = time.monotonic() + 20
                while time.monotonic() < deadline:
                    session.update(frame_points(session, p0), [1.0, 1.0, 1.0])
                    time.sleep(0.05)
                    if driver.execute_script("return window.liveFrames || 0") > seen + 3:
                        break
                time.sleep(0.3)  # a few display frames for the draw
                shots.append(png(driver))
            logs = driver.get_log("browser")
        finally:
            driver.quit()
    errors = [e for e in logs if e.get("level") == "SEVERE"]
    assert not errors, errors
    h = shots[0].shape[0]
    canvas = slice(60, h - 130)  # below the header, above the plot and key
    for shot in shots:
        assert mask(shot[canvas], (230, 0, 0)).sum() > 40  # red target markers
    blue = [np.argwhere(mask(s[canvas], (26, 77, 242), tol=45)) for s in shots]
    assert len(blue[0]) > 40 and len(blue[1]) > 40
    moved = np.linalg.norm(blue[0].mean(axis=0) - blue[1].mean(axis=0))
    assert moved > 5, moved  # the finger markers' pixels moved with the finger
    changed = np.any(shots[0][canvas] != shots[1][canvas], axis=2)
    assert changed.sum() > 40
    from PIL import Image

    if os.environ.get("GRASP_TOOL_SCREENSHOT"):  # docs/assist.md's picture
        Image.fromarray(shots[1].astype(np.uint8)).save(os.environ["GRASP_TOOL_SCREENSHOT"])


def test_assist_command_serves_the_view(setup, tmp_path):
    log, live = make_log(setup, tmp_path, frames=3)
    target = tmp_path / "result.json"
    proc = subprocess.Popen([sys.executable, "-m", "grasp_tool.cli", "assist", "--object", "screwdriver",
                             "--target", str(target), "--view"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        assert "live view at http://127.0.0.1:" in line, line
        url = line.split(" at ", 1)[1].strip()
        scene = json.loads(urllib.request.urlopen(url + "scene.json", timeout=10).read())
        assert len(scene["target"]["points"]) == 3
        frame = {"points": np.asarray(setup[2].target_points).tolist(), "forces": [1, 1, 1]}
        out, err = proc.communicate(json.dumps(frame) + "\n", timeout=60)
    finally:  # never leave the command running into later tests, whatever failed
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert json.loads(out.splitlines()[0])["force_closure"] is True
