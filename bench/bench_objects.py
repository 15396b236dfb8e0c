"""Benchmark (issue 4): load + validate + mass properties + 2000 samples of a 16k-triangle YCB
scan with grasp_tool.load_object, against trimesh's load + sample in the same run.

    .venv/bin/python bench/bench_objects.py [--repeats 31] [--write]

Each repetition times every case once, in turn, so that machine noise hits them alike; the
table reports medians. --write puts the table into docs/benchmarks.md between the
bench_objects markers.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import platform
import statistics
import subprocess
import sys
import time

import numpy as np
import trimesh

import grasp_tool

ROOT = pathlib.Path(__file__).resolve().parents[1]
YCB = ROOT / "tests" / "data" / "ycb"
BEGIN, END = "<!-- bench_objects:begin -->", "<!-- bench_objects:end -->"
K = 2000


def trimesh_load_sample(path):
    mesh = trimesh.load(path, force="mesh")
    points, faces = trimesh.sample.sample_surface(mesh, K, seed=0)
    normals = -mesh.face_normals[faces]
    return points, normals


def trimesh_load_mass_sample(path):
    mesh = trimesh.load(path, force="mesh")
    _ = mesh.mass_properties  # volume, centre of mass, inertia
    _ = mesh.is_watertight
    points, faces = trimesh.sample.sample_surface(mesh, K, seed=0)
    return points, -mesh.face_normals[faces]


def machine():
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}, numpy {np.__version__}, "
            f"trimesh {trimesh.__version__}, grasp_tool {grasp_tool.__version__}; "
            f"load average {os.getloadavg()[0]:.1f} at the start (a shared machine)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=31)
    ap.add_argument("--write", action="store_true", help="update docs/benchmarks.md")
    args = ap.parse_args(argv)

    stl = YCB / "048_hammer.stl"
    obj = YCB / "044_flat_screwdriver.obj"
    cases = {
        "grasp_tool.load_object(stl), 2000 samples": lambda: grasp_tool.load_object(stl, samples=K),
        "trimesh.load(stl) + sample_surface(2000)": lambda: trimesh_load_sample(stl),
        "trimesh.load(stl) + mass_properties + sample_surface(2000)":
            lambda: trimesh_load_mass_sample(stl),
        "grasp_tool.load_object(obj), 2000 samples": lambda: grasp_tool.load_object(obj, samples=K),
        "grasp_tool.load_object(stl), 2000 even samples":
            lambda: grasp_tool.load_object(stl, samples=K, even=True),
    }
    for f in cases.values():  # warm-up: imports, page cache, first-call costs
        f()
    times = {name: [] for name in cases}
    for _ in range(args.repeats):
        for name, f in cases.items():
            t0 = time.perf_counter()
            f()
            times[name].append(time.perf_counter() - t0)
    med = {name: statistics.median(t) * 1e3 for name, t in times.items()}
    ref = med["trimesh.load(stl) + sample_surface(2000)"]

    lines = [
        BEGIN,
        f"Machine: {machine()}.",
        "",
        f"Command: `.venv/bin/python bench/bench_objects.py --repeats {args.repeats} --write` "
        f"(mesh: `048_hammer`, 16,384 triangles; medians of {args.repeats} interleaved runs).",
        "",
        "| case | median (ms) | ratio vs trimesh load + sample |",
        "|---|---:|---:|",
    ]
    for name in cases:
        lines.append(f"| {name} | {med[name]:.2f} | {med[name] / ref:.2f} |")
    lines += [
        "",
        "grasp_tool's figure includes reading the file, welding, validation (winding, boundary, "
        "degenerate and duplicate faces), exact mass properties and the samples with inward "
        "normals; trimesh's load merges vertices, and its mass properties are lazy, so the "
        "second trimesh row adds them for a like-for-like comparison. The OBJ is read by "
        "assimp in a forked child process (crash isolation, docs/objects.md); a well-formed "
        "binary STL is read in-process.",
        END,
    ]
    table = "\n".join(lines)
    print(table)
    if args.write:
        doc = ROOT / "docs" / "benchmarks.md"
        text = doc.read_text()
        if BEGIN in text and END in text:
            head, rest = text.split(BEGIN, 1)
            text = head + table + rest.split(END, 1)[1]
        else:
            marker = "## Objects (issue 4)\n"
            if marker not in text:
                sys.exit("docs/benchmarks.md has no '## Objects (issue 4)' section")
            text = text.replace(marker, marker + "\n" + table + "\n", 1)
        doc.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
