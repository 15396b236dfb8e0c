"""Resource limits (issue 18): peak memory and time of `grasp-tool` on the largest inputs the
docs promise to handle, each in its own process (peak RSS from getrusage of that child).

Run from the repository root (it writes about 500 MB of temporary meshes under build/):

    .venv/bin/python bench/bench_limits.py [--write]

Cases: a binary STL of 5 million triangles (a finely tessellated sphere, read in-process) and
the same mesh as OBJ (read by the isolated reader); the built-in screwdriver with 200000 samples;
a result.json of 10000 grasps given to `evaluate`; and, for contrast, the same commands on the
small input (the built-in screwdriver, 2000 samples). --write puts the table into
docs/reliability.md and docs/benchmarks.md between their markers. The machine is shared, so the wall times are loaded ones (the load
average is recorded); the peak RSS does not depend on the load.
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from bench_doc import write_block

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = Path(sys.executable).with_name("grasp-tool")
BEGIN, END = "<!-- bench_limits:begin -->", "<!-- bench_limits:end -->"
FAST = ["--budget", "2000", "--no-visuals", "--threads", "1", "--force", "--format", "json"]


def sphere(triangles: int):
    """(vertices, faces) of a UV sphere of radius 0.05 m with about `triangles` faces, outward."""
    rings = int(np.sqrt(triangles / 2))
    segs = triangles // (2 * rings)
    th = np.linspace(0, np.pi, rings + 1)[1:-1]
    ph = np.linspace(0, 2 * np.pi, segs, endpoint=False)
    t, p = np.meshgrid(th, ph, indexing="ij")
    v = 0.05 * np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    v = np.vstack([v, [[0, 0, 0.05], [0, 0, -0.05]]])
    north, south = len(v) - 2, len(v) - 1
    idx = np.arange((rings - 1) * segs).reshape(rings - 1, segs)
    nxt = np.roll(idx, -1, axis=1)
    a, b, c, d = idx[:-1], nxt[:-1], idx[1:], nxt[1:]
    quads = np.concatenate([np.stack([a, c, b], -1).reshape(-1, 3), np.stack([b, c, d], -1).reshape(-1, 3)])
    caps = np.concatenate([np.stack([np.full(segs, north), idx[0], nxt[0]], -1),
                           np.stack([np.full(segs, south), nxt[-1], idx[-1]], -1)])
    return v, np.concatenate([quads, caps]).astype(np.int64)


def write_binary_stl(path: Path, v, f) -> None:
    tri = v[f].astype(np.float32)  # (n, 3, 3)
    rec = np.zeros(len(f), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tri
    with open(path, "wb") as out:
        out.write(b"bench_limits".ljust(80, b"\0"))
        out.write(np.uint32(len(f)).tobytes())
        out.write(rec.tobytes())


def write_obj(path: Path, v, f) -> None:
    with open(path, "w") as out:
        np.savetxt(out, v, fmt="v %.7g %.7g %.7g")
        np.savetxt(out, f + 1, fmt="f %d %d %d")


# A fresh wrapper per case: its RUSAGE_CHILDREN peak is that of grasp-tool or of the mesh
# reader it started, whichever was larger, and of no earlier case.
WRAP = ("import resource, subprocess, sys; r = subprocess.run(sys.argv[1:]); "
        "print('__RSS__', resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, file=sys.stderr); "
        "sys.exit(r.returncode)")


def measure(args, label):
    """Runs grasp-tool ARGS in a child; (exit code, wall s, peak RSS MiB, its error line)."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", WRAP, str(SCRIPT), *args], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    lines = proc.stderr.strip().splitlines()
    peak = int(lines.pop().split()[1])  # KiB
    note = lines[-1] if proc.returncode and lines else ""
    print(f"{label}: exit {proc.returncode}, {wall:.1f} s, peak {peak / 1024:.0f} MiB {note}", file=sys.stderr)
    return proc.returncode, wall, peak / 1024.0, note


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="write the table into docs/reliability.md")
    ap.add_argument("--triangles", type=int, default=5_000_000)
    a = ap.parse_args()
    work = ROOT / "build" / "bench_limits"
    work.mkdir(parents=True, exist_ok=True)
    load = os.getloadavg()
    started = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")

    v, f = sphere(a.triangles)
    stl, obj = work / "sphere_5M.stl", work / "sphere_5M.obj"
    write_binary_stl(stl, v, f)
    write_obj(obj, v, f)
    ntri = len(f)
    del v, f

    rows = []
    small = measure(["optimize", "--object", "screwdriver", "--samples", "2000", "--out",
                     str(work / "small"), *FAST], "reference: screwdriver, 2000 samples")
    rows.append(("reference: built-in screwdriver, 2000 samples", small))
    res = work / "small" / "result.json"
    doc = json.loads(res.read_text())
    many = dict(doc, results=[doc["results"][0]] * 10000)
    many_path = work / "result_10000.json"
    many_path.write_text(json.dumps(many))
    rows.append(("evaluate, a result.json of 10000 grasps (%.0f MB)" % (many_path.stat().st_size / 1e6),
                 measure(["evaluate", "--object", "screwdriver", "--grasp-file", str(many_path)],
                         "evaluate 10000 grasps")))
    rows.append(("optimize, screwdriver, 200000 samples",
                 measure(["optimize", "--object", "screwdriver", "--samples", "200000", "--out",
                          str(work / "dense"), *FAST], "200000 samples")))
    rows.append((f"optimize, binary STL of {ntri} triangles ({stl.stat().st_size / 1e6:.0f} MB), 2000 samples",
                 measure(["optimize", "--mesh", str(stl), "--samples", "2000", "--out", str(work / "stl"), *FAST],
                         "5M-triangle STL")))
    rows.append((f"optimize, the same mesh as OBJ ({obj.stat().st_size / 1e6:.0f} MB, isolated reader)",
                 measure(["optimize", "--mesh", str(obj), "--samples", "2000", "--out", str(work / "obj"), *FAST],
                         "5M-triangle OBJ")))

    table = [f"Measured {started} by `bench/bench_limits.py` on {platform.node() or 'this machine'} "
             f"({os.cpu_count()} cores shared with other developers; load average "
             f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} at the start, "
             f"{os.getloadavg()[0]:.1f} at the end); command `.venv/bin/python bench/bench_limits.py --write`; "
             "the optimize runs with `--budget 2000 --threads 1 --no-visuals`. Peak RSS: the largest resident set of the `grasp-tool` process or of the "
             "mesh reader it started (getrusage of a fresh parent per row).", "",
             "| input | exit | wall s | peak RSS MiB | ratio to the reference's RSS |", "|---|---|---|---|---|"]
    ref_rss = small[2]
    for label, (code, wall, rss, note) in rows:
        table.append(f"| {label} | {code} | {wall:.1f} | {rss:.0f} | {rss / ref_rss:.1f} |")
    text = "\n".join(table)
    print(text)
    if a.write:  # the same table in both documents
        write_block(ROOT / "docs" / "reliability.md", BEGIN, END, text, "## Limits")
        write_block(ROOT / "docs" / "benchmarks.md", BEGIN, END, text, "## Resource limits (issue 18)")


if __name__ == "__main__":
    main()
