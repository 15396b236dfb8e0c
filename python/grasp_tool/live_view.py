"""A live view of an assist session in the browser (issue 14).

A small HTTP server (standard library only) serves one page from the package and pushes the
latest frame to every open page over Server-Sent Events. The assist loop only hands frames over
(:meth:`LiveView.publish` stores a reference and returns): a slow, stalled or closed page drops
updates, never frames. Each page gets at most ``rate`` updates per second, each the newest
frame, so frames arriving at 1 kHz are decimated on the server.

The server binds 127.0.0.1 unless another host is given explicitly (with a warning): the page
shows where an operator's fingers are and is not meant for a network.
"""
from __future__ import annotations

import base64
import json
import logging
import threading
import time
import warnings
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Optional

import numpy as np

_log = logging.getLogger("grasp_tool.live_view")

#: Updates per second sent to each page by default (display rate).
DEFAULT_RATE = 30.0
#: Quality/value samples kept for the scrolling plot (per page, in the browser).
PLOT_SECONDS = 10.0


def _b64(array, dtype) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


class _Handler(BaseHTTPRequestHandler):
    server: "_Server"
    protocol_version = "HTTP/1.1"

    def log_message(self, fmt, *args):  # the default writes every request to stderr
        _log.debug("%s " + fmt, self.address_string(), *args)

    def _send(self, body: bytes, ctype: str) -> None:
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def do_GET(self):  # noqa: N802 - the http.server API
        view = self.server.view
        path = self.path.split("?", 1)[0]
        if path in ("/", "/index.html"):
            self._send(view.page, "text/html; charset=utf-8")
        elif path == "/scene.json":
            self._send(view.scene, "application/json")
        elif path == "/frame.json":
            self._send(view.latest_json(), "application/json")
        elif path == "/events":
            self._events(view)
        elif path == "/favicon.ico":  # browsers ask; there is none
            self.send_response(HTTPStatus.NO_CONTENT)
            self.send_header("Content-Length", "0")
            self.end_headers()
        else:
            self.send_error(HTTPStatus.NOT_FOUND, "not found")

    def _events(self, view: "LiveView") -> None:
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True
        period = 1.0 / view.rate
        sent = -1
        due = time.monotonic()
        view._clients_changed(+1)
        try:
            while not view._closed.is_set():
                seq = view._wait_newer(sent, timeout=1.0)
                if seq == sent:  # nothing new: a comment keeps proxies and the page awake
                    self.wfile.write(b": idle\n\n")
                else:
                    sent = seq
                    self.wfile.write(b"data: " + view.latest_json() + b"\n\n")
                self.wfile.flush()
                # At most `rate` updates per second to this page, on a fixed schedule (a late
                # update does not push the next ones back).
                now = time.monotonic()
                due = max(due + period, now - period)
                if due > now:
                    time.sleep(due - now)
        except (BrokenPipeError, ConnectionResetError, OSError):
            pass  # the page went away
        finally:
            view._clients_changed(-1)


class _Server(ThreadingHTTPServer):
    daemon_threads = True  # a stalled page never keeps the process alive
    allow_reuse_address = True

    def __init__(self, address, view: "LiveView"):
        self.view = view
        super().__init__(address, _Handler)


class LiveView:
    """Serves the live view of one assist session.

    Args:
        session: an :class:`grasp_tool.AssistSession` (its object's mesh and its target are drawn).
        host: interface to bind; ``"127.0.0.1"`` unless given explicitly (another value warns).
        port: TCP port, 0 for any free one (see :attr:`url`).
        rate: updates per second per page (decimation), > 0.
        title: shown in the page header.

    Use :meth:`publish` with each frame (the session does this itself after
    ``session.serve_view()``), :meth:`close` to stop.
    """

    def __init__(self, session, *, host: str = "127.0.0.1", port: int = 0, rate: float = DEFAULT_RATE,
                 title: str = "grasp-tool live view"):
        if not (isinstance(rate, (int, float)) and 0 < rate <= 1000):
            raise ValueError(f"rate: expected updates per second in (0, 1000], got {rate!r}")
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise ValueError(f"port: expected an integer 0..65535, got {port!r}")
        if host not in ("127.0.0.1", "localhost", "::1"):
            warnings.warn(f"the live view listens on {host}, not only on this machine: anyone who can "
                          "reach it sees the operator's grasp", stacklevel=2)
        self.rate = float(rate)
        self.page = (Path(__file__).parent / "viewer" / "live.html").read_text(encoding="utf-8") \
            .replace("__TITLE__", _html_escape(title)).encode("utf-8")
        self.scene = json.dumps(scene_data(session), separators=(",", ":")).encode("utf-8")
        self._cond = threading.Condition()
        self._frame = None
        self._seq = 0
        self._json_seq = -1
        self._json = b"null"
        self._clients = 0
        self._closed = threading.Event()
        self._server = _Server((host, port), self)
        self._thread = threading.Thread(target=self._server.serve_forever, name="grasp-tool-live-view",
                                        daemon=True)
        self._thread.start()

    @property
    def address(self) -> tuple:
        return self._server.server_address[:2]

    @property
    def url(self) -> str:
        host, port = self.address
        return f"http://{'[' + host + ']' if ':' in host else host}:{port}/"

    @property
    def clients(self) -> int:
        """Pages connected to the event stream now."""
        return self._clients

    def publish(self, frame) -> None:
        """Hand over the newest frame (an AssistFrame or its dict). Returns at once: the
        pages' threads convert it to JSON at display rate."""
        with self._cond:
            self._frame = frame
            self._seq += 1
            self._cond.notify_all()

    def latest_json(self) -> bytes:
        """The newest frame as JSON (converted once per new frame, whichever page asks)."""
        with self._cond:
            frame, seq = self._frame, self._seq
            if seq == self._json_seq:
                return self._json
        data = frame if isinstance(frame, dict) or frame is None else frame.to_dict()
        text = json.dumps(data, separators=(",", ":"), allow_nan=False).encode("utf-8")
        with self._cond:
            if seq > self._json_seq:
                self._json_seq, self._json = seq, text
            return self._json if self._json_seq == seq else text

    def _wait_newer(self, seen: int, timeout: float) -> int:
        with self._cond:
            if self._seq == seen:
                self._cond.wait(timeout)
            return self._seq

    def _clients_changed(self, delta: int) -> None:
        with self._cond:
            self._clients += delta

    def close(self) -> None:
        """Stop serving (open pages see the stream end)."""
        if self._closed.is_set():
            return
        self._closed.set()
        with self._cond:
            self._cond.notify_all()
        self._server.shutdown()
        self._server.server_close()
        self._thread.join(timeout=5)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _html_escape(text: str) -> str:
    import html

    return html.escape(text)


def scene_data(session) -> dict:
    """What the page draws that does not change: the mesh (object frame, float32 vertices,
    uint32 faces, base64) and the target contacts with their normals."""
    obj = session.object
    if obj is None:
        raise ValueError("the assist session has no object mesh to draw")
    return {
        "object": {"v": _b64(obj.vertices, "<f4"), "f": _b64(obj.faces, "<u4")},
        "target": {"points": np.asarray(session.target_points, float).tolist(),
                   "normals": np.asarray(session.target_normals, float).tolist(),
                   "quality": float(session.target_quality)},
        "regions": [] if getattr(session, "regions", None) is None else
                   [np.asarray(r.points, float).tolist() for r in session.regions.regions],
        "grasp": session.parameters().get("grasp", "power"),
        "plot_seconds": PLOT_SECONDS,
    }


def wait_for_clients(view: LiveView, count: int = 1, timeout: float = 10.0) -> bool:
    """True once `count` pages are connected (for scripts and tests)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if view.clients >= count:
            return True
        time.sleep(0.02)
    return False


def replay(session, frames, view: Optional[LiveView] = None, *, speed: float = 1.0, out=None,
           sleep=time.sleep, clock=time.monotonic) -> list:
    """Replay logged frames (``read_log``'s records) through `session` at their recorded pace
    (``received`` timestamps, divided by `speed`; 0 or inf: as fast as possible), publishing
    each result to `view` and writing it to `out` as a JSON line. Returns the results.
    (`sleep` and `clock` are there for tests.)"""
    from . import assist_stream

    if not (speed >= 0):
        raise ValueError(f"speed: expected a number >= 0, got {speed!r}")
    results = []
    start_wall, start_log = clock(), None
    for record in frames:
        when = _timestamp(record.get("received"))
        if when is not None and speed not in (0, float("inf")):
            if start_log is None:
                start_log = when
            delay = (when - start_log) / speed - (clock() - start_wall)
            if delay > 0:
                sleep(delay)
        line = record.get("input") or {}
        text = line["raw"] if "raw" in line else json.dumps(line)
        _, result = assist_stream.process_line(session, text)
        results.append(result)
        if view is not None and view not in getattr(session, "_views", ()):
            view.publish(result)  # a view the session does not feed itself
        if out is not None:
            out.write(assist_stream.dumps(result) + "\n")
            out.flush()
    return results


def _timestamp(text) -> Optional[float]:
    import datetime as dt

    if not isinstance(text, str):
        return None
    try:
        return dt.datetime.strptime(text, "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=dt.timezone.utc).timestamp()
    except ValueError:
        return None


def session_from_log(header: dict, obj):
    """The assist session a log was recorded with, rebuilt from its header for `obj` (which
    must be the logged object: its sha256 is compared)."""
    from .assist import AssistSession

    logged = (header.get("object") or {}).get("sha256")
    if logged and getattr(obj, "sha256", None) and logged != obj.sha256:
        raise ValueError(f"the log was recorded on another object (sha256 {logged[:12]}..., "
                         f"this mesh {obj.sha256[:12]}...)")
    p = dict(header.get("parameters") or {})
    contacts = np.asarray(header["target"]["contacts"], dtype=float)
    return AssistSession(obj, contacts, grasp=p.get("grasp"), mu=p.get("mu"), f_max=p.get("f_max"),
                         torque_scale=p.get("torque_scale"), cone_edges=p.get("cone_edges"),
                         external_wrench=p.get("external_wrench"),
                         contact_tolerance=p.get("contact_tolerance", 0.003), step=p.get("step", 0.002),
                         fingers=p.get("fingers"))


def replay_command(log_path, *, obj=None, view=False, host="127.0.0.1", port=0, speed=1.0,
                   hold=True, stdout=None, stderr=None) -> int:
    """`grasp-tool assist --replay LOG [--view]`: replays a session log through a session
    rebuilt from its header, writing each frame's result as a JSON line (the same as the live
    run's); with `view`, shows it in the browser and (with `hold`) keeps serving the last
    frame until Ctrl-C. `obj`: the object (default: the log's built-in object or mesh file)."""
    import sys

    from . import load_object
    from .assist_stream import read_log

    out, err = stdout or sys.stdout, stderr or sys.stderr
    header, frames = read_log(log_path)
    if obj is None:
        o = header.get("object") or {}
        if o.get("builtin"):
            obj = load_object(o["name"], samples=10)
        elif o.get("file"):
            obj = load_object(o["file"], scale=o.get("scale") if not o.get("units") else None,
                              units=o.get("units"), samples=10)
        else:
            raise ValueError(f"{log_path}: the header names no object to load: give --mesh or --object")
    session = session_from_log(header, obj)
    live = None
    try:
        if view:
            live = session.serve_view(host=host, port=port)
            err.write(f"grasp-tool: live view at {live.url}\n")
            err.flush()
        replay(session, frames, live, speed=speed, out=out)
        if live is not None and hold:
            err.write("grasp-tool: replay finished; the view shows the last frame (Ctrl-C to stop)\n")
            err.flush()
            while True:
                time.sleep(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        if live is not None:
            live.close()
    return 0
