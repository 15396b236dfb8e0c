"""The ``grasp-tool assist`` stream: frames as JSON Lines in, frame results as JSON Lines out.

Each input line is ``{"points": [[x, y, z], ...], "forces": [f, ...] or [[fx, fy, fz], ...]}``
with optional ``"pose"`` (7 numbers or ``{"position", "quaternion"}``), ``"t"`` and ``"id"``
(echoed). Each output line holds the frame result's fields by the names of
:class:`grasp_tool.assist.AssistFrame` (NaN as null). A line that is not such an object gets
``{"error": "..."}`` and the stream goes on; end of input ends it. The optional session
log (docs/assist.md) is JSON Lines too: a header record, then one record per input line.
"""
from __future__ import annotations

import datetime as _dt
import json
from typing import IO, Iterable, Optional

from .assist import AssistSession
from . import safe_json

__all__ = ["run", "process_line", "read_log", "LOG_SCHEMA"]

LOG_SCHEMA = "urn:grasp-tool:assist-log-1"
FRAME_KEYS = {"points", "forces", "pose", "t", "id"}


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%fZ")


def dumps(record: dict) -> str:
    """One JSON line; NaN/Inf never appear (the frame dicts already hold None instead)."""
    return json.dumps(record, separators=(",", ":"), allow_nan=False)


def _parse(line: str):
    """(frame dict, None) or (None, error message)."""
    text = line.strip()
    if not text:
        return None, "empty line: expected a JSON object with points and forces"
    try:
        # NaN/Infinity literals are accepted here so that the session names them per finger.
        data = safe_json.loads(text)
    except json.JSONDecodeError as exc:
        return None, f"not valid JSON: {exc.msg} at column {exc.colno}"
    if not isinstance(data, dict):
        return None, f"expected a JSON object with points and forces, got {type(data).__name__}"
    unknown = sorted(set(data) - FRAME_KEYS)
    if unknown:
        return None, f"unknown key(s) {unknown}: expected points, forces, pose, t, id"
    missing = [k for k in ("points", "forces") if k not in data]
    if missing:
        return None, f"missing key(s) {missing}: a frame needs points and forces"
    t = data.get("t")
    if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float))):
        return None, f"t: expected a number or null, got {t!r:.40}"
    return data, None


def process_line(session: AssistSession, line: str):
    """(input record or None, output record) for one input line."""
    data, error = _parse(line)
    if error is not None:
        return None, {"error": error}
    try:
        frame = session.update(data["points"], data["forces"], data.get("pose"), data.get("t"))
        out = frame.to_dict()
    except (TypeError, ValueError) as exc:  # e.g. ragged nested lists numpy cannot read
        out = {"error": f"frame: {' '.join(str(exc).split())}"}
    if "id" in data:
        out["id"] = data["id"]
    return data, out


def _safe_input(data: Optional[dict], line: str):
    """The input as logged: the parsed frame (NaN kept as null), or the raw line."""
    if data is None:
        return {"raw": line.rstrip("\n")}
    try:
        dumps(data)
        return data
    except ValueError:  # NaN or Infinity in the input
        return json.loads(json.dumps(data), parse_constant=lambda _: None)


def run(session: AssistSession, lines: Iterable[str], out: IO[str], log: Optional[IO[str]] = None,
        header: Optional[dict] = None, flush: bool = True) -> int:
    """Processes every line; writes one output line each (and a log record). Returns the
    number of frames processed. `header` is the log's header record (see header())."""
    if log is not None:
        log.write(dumps(header or {}) + "\n")
    count = 0
    for number, line in enumerate(lines, start=1):
        data, result = process_line(session, line)
        out.write(dumps(result) + "\n")
        if flush:
            out.flush()
        if log is not None:
            log.write(dumps({"record": "frame", "line": number, "received": _now(),
                             "input": _safe_input(data, line), "output": result}) + "\n")
        count += 1
    if log is not None:
        log.flush()
    return count


def header(session: AssistSession, obj_entry: dict, target: str, version: str) -> dict:
    """The log's header record: the object, the target and the session's parameters."""
    return {"record": "header", "schema": LOG_SCHEMA, "tool": {"name": "grasp-tool", "version": version},
            "created": _now(), "units": {"length": "m", "force": "N", "quality": "N"},
            "frame": "object frame (origin at the centre of mass, mesh file axes); "
                     "poses are of the mesh file's frame",
            "object": obj_entry,
            "target": {"source": target, "contacts": session.target_contacts.tolist(),
                       "points": session.target_points.tolist(),
                       "normals": session.target_normals.tolist(), "quality": session.target_quality},
            "parameters": session.parameters()}


def read_log(path) -> tuple:
    """(header, [frame records]) of a session log; raises ValueError naming the line for a
    log that is not one."""
    records = []
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, start=1):
            try:
                records.append(safe_json.loads(line))
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}:{number}: not a JSON line ({exc.msg})") from exc
            if not isinstance(records[-1], dict):
                raise ValueError(f"{path}:{number}: expected a JSON object, got {type(records[-1]).__name__}")
    if not records or records[0].get("record") != "header" or records[0].get("schema") != LOG_SCHEMA:
        raise ValueError(f"{path}: expected a header record with schema {LOG_SCHEMA!r} on line 1")
    frames = records[1:]
    for number, r in enumerate(frames, start=2):
        if r.get("record") != "frame":
            raise ValueError(f"{path}:{number}: expected a frame record, got {r.get('record')!r}")
    return records[0], frames


def serve_zmq(session: AssistSession, address: str, pattern: str, log: Optional[IO[str]] = None,
              header: Optional[dict] = None, max_frames: Optional[int] = None) -> int:
    """The same protocol over ZeroMQ (the optional extra ``pyzmq``). ``rep``: a REP socket
    bound at `address` answers each request (one JSON frame) with its result. ``pub``: frames
    arrive on a PULL socket bound at `address`, results are published on a PUB socket bound
    at the next port. The message ``{"stop": true}`` (or `max_frames` frames) ends it."""
    try:
        import zmq
    except ImportError as exc:  # the optional extra is not installed
        raise ValueError("--zmq needs pyzmq: pip install 'grasp-tool[zmq]'") from exc
    ctx = zmq.Context.instance()
    if log is not None:
        log.write(dumps(header or {}) + "\n")
    count = 0
    if pattern == "rep":
        sock = ctx.socket(zmq.REP)
        sock.bind(address)
        send = sock.send_string
        recv = sock
    else:
        recv = ctx.socket(zmq.PULL)
        recv.bind(address)
        pub_address = _next_port(address)
        sock = ctx.socket(zmq.PUB)
        sock.bind(pub_address)
        send = sock.send_string
    try:
        while max_frames is None or count < max_frames:
            line = recv.recv_string()
            if _is_stop(line):
                if pattern == "rep":
                    send(dumps({"stopped": True, "frames": count}))
                break
            count += 1
            data, result = process_line(session, line)
            send(dumps(result))
            if log is not None:
                log.write(dumps({"record": "frame", "line": count, "received": _now(),
                                 "input": _safe_input(data, line), "output": result}) + "\n")
                log.flush()
    finally:
        sock.close(linger=0)
        if recv is not sock:
            recv.close(linger=0)
    return count


def _is_stop(line: str) -> bool:
    try:
        return safe_json.loads(line) == {"stop": True}
    except ValueError:
        return False


def _next_port(address: str) -> str:
    head, _, port = address.rpartition(":")
    if not port.isdigit():
        raise ValueError(f"--zmq {address}: expected tcp://HOST:PORT")
    return f"{head}:{int(port) + 1}"



def command(obj, obj_entry: dict, target, *, grasp=None, mu=None, contact_tolerance=0.003,
            log_path=None, zmq_address=None, zmq_pattern="rep", version="", stdin=None,
            stdout=None, view=False, host="127.0.0.1", port=0) -> int:
    """`grasp-tool assist`: builds the session (ValueError for a bad target), then serves
    stdin/stdout (or ZeroMQ) until the end of input. Returns the exit code 0."""
    import sys

    session = AssistSession(obj, str(target), grasp=grasp, mu=mu, contact_tolerance=contact_tolerance)
    head = header(session, obj_entry, str(target), version)
    log = open(log_path, "w", encoding="utf-8") if log_path else None
    live = None
    try:
        if view:  # the live view (issue 14): every frame below is shown there
            live = session.serve_view(host=host, port=port)
            sys.stderr.write(f"grasp-tool: live view at {live.url}\n")
            sys.stderr.flush()
        if zmq_address:
            serve_zmq(session, zmq_address, zmq_pattern, log=log, header=head)
        else:
            run(session, stdin or sys.stdin, stdout or sys.stdout, log=log, header=head)
    finally:
        if live is not None:
            live.close()
        if log is not None:
            log.close()
    return 0
