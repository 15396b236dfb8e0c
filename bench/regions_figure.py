"""The picture of docs/regions.md: a run's back view, and a close-up of each finger's region (the
object cropped around the contact, so the regions are not hidden under the contact markers).

    grasp-tool optimize --mesh tests/data/ycb/048_hammer.stl --samples 20000 --regions 0.5 \\
        --seed 1 --out build/regions-pic
    .venv/bin/python bench/regions_figure.py build/regions-pic docs/images/regions_048_hammer.png
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

import grasp_tool as gt
from grasp_tool import visuals as V


def close_up(obj, entry, finger, radius, size):
    """The faces within `radius` of the contact, the finger's region, its contact as a point."""
    c = entry["contacts"][finger]
    p = np.asarray(c["position"])
    centroids = obj.vertices[obj.faces].mean(axis=1)
    faces = obj.faces[np.linalg.norm(centroids - p, axis=1) < radius]
    used, faces = np.unique(faces, return_inverse=True)  # only the cropped vertices: the camera frames them
    faces = faces.reshape(-1, 3)
    samples = entry["regions"]["fingers"][finger]["samples"]
    spacing = float(np.sqrt(obj.area / len(obj.samples.points)))
    regions = [(np.zeros((0, 3)), np.zeros((0, 3)))] * finger + [
        (obj.samples.points[samples], obj.samples.normals[samples])]
    area = entry["regions"]["fingers"][finger]["area"]
    scene = V.GraspScene(obj.vertices[used], faces, [p], [c["normal"]], None, 0.0,
                         title=f"finger {finger + 1}: {1e4 * area:.2f} cm^2, {len(samples)} samples",
                         regions=regions, region_radius=0.6 * spacing)
    scene.mu = 0.0  # no cone
    img = V.render_pngs(scene, {"back": None}, size=size)["back"]["image"][..., :3]
    img = Image.fromarray(np.ascontiguousarray(img[: int((1 - V.LEGEND_FRACTION) * img.shape[0])]))
    ImageDraw.Draw(img).text((8, 8), scene.title, fill=(0, 0, 0))  # the 3-D view without its legend
    return np.asarray(img)


def main(run, png):
    run = Path(run)
    doc = json.loads((run / "result.json").read_text())
    o, p = doc["object"], doc["parameters"]
    obj = gt.load_object(o["file"], samples=p["samples"], seed=p["seed"])
    entry = doc["results"][0]
    overview = np.asarray(Image.open(run / entry["visuals"]["images"][1]["path"]).convert("RGB"))
    w, h = overview.shape[1], overview.shape[0]
    tiles = [close_up(obj, entry, i, 0.02, (w // 3, h // 2)) for i in range(len(entry["contacts"]))]
    strip = np.concatenate(tiles, axis=1)
    strip = np.pad(strip, ((0, 0), (0, w - strip.shape[1]), (0, 0)), constant_values=255)
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.concatenate([overview, strip], axis=0)).save(png)


if __name__ == "__main__":
    main(*sys.argv[1:3])
