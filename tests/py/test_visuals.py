"""Target-grasp visuals: headless PNGs, the GLB scene, the offline HTML viewer and report.html.

Contacts are picked on a YCB test scan with trimesh (its own sampler and face normals), so these
tests need nothing from the search.
"""
import base64
import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import trimesh
from PIL import Image

from grasp_tool import results as R
from grasp_tool import visuals as V

from conftest import YCB
URL = re.compile(r"https?://", re.IGNORECASE)
SIZE = (320, 240)


@pytest.fixture(scope="module")
def scene():
    mesh = trimesh.load(YCB / "043_phillips_screwdriver.stl")
    c = mesh.center_mass
    points, faces = trimesh.sample.sample_surface(mesh, 3, seed=7)
    return V.GraspScene(mesh.vertices - c, mesh.faces, points - c, -mesh.face_normals[faces],
                        np.array([1.0, 0.5, 0.8]), 0.5, title="screwdriver: power grasp, mu 0.5",
                        lines=["epsilon = 0.0123"])


@pytest.fixture(scope="module")
def rendered(scene, tmp_path_factory):
    folder = tmp_path_factory.mktemp("png")
    paths = {v: folder / f"{v}.png" for v in V.DEFAULT_VIEWS}
    cameras = V.render_pngs(scene, paths, size=SIZE)
    return paths, cameras


def read_png(path):
    with Image.open(path) as img:
        return np.asarray(img.convert("RGB"))


def pixel_of(point, camera, size):
    """Project a world point with the camera's 4x4 matrices (VTK's: clip = P V x) to a pixel."""
    clip = np.asarray(camera["projection_matrix"]) @ np.asarray(camera["view_matrix"]) @ np.append(point, 1.0)
    ndc = clip[:3] / clip[3]
    x0, y0, x1, y1 = camera["viewport"]
    col = (x0 + (ndc[0] + 1) / 2 * (x1 - x0)) * size[0]
    row = (1 - (y0 + (ndc[1] + 1) / 2 * (y1 - y0))) * size[1]
    return int(col), int(row)


def is_red(rgb):
    r, g, b = (int(v) for v in rgb)
    return r > 150 and r > 1.5 * g and r > 1.5 * b


def test_png_size_and_not_blank(rendered):
    paths, _ = rendered
    assert len(paths) >= 2
    for path in paths.values():
        img = read_png(path)
        assert img.shape == (SIZE[1], SIZE[0], 3)
        view = img[: int(SIZE[1] * (1 - V.LEGEND_FRACTION))]
        background = np.all(view == 255, axis=2)
        assert 0.05 < 1 - background.mean() < 0.9  # the object covers part of the view
        assert img.std() > 20


def test_contacts_are_red_at_their_projected_pixels(scene, rendered):
    paths, cameras = rendered
    for view, path in paths.items():
        img = read_png(path)
        cam = cameras[view]
        for point, hidden in zip(scene.points, cam["hidden"]):
            col, row = pixel_of(point, cam, SIZE)
            assert 0 <= col < SIZE[0] and 0 <= row < SIZE[1] * (1 - V.LEGEND_FRACTION)
            assert is_red(img[row, col]), (view, point, img[row, col])
            # A contact the object hides is drawn light red, a visible one saturated.
            assert (img[row, col][1] > 80) == hidden, (view, img[row, col], hidden)


def test_red_only_at_the_contacts(scene, rendered):
    """Saturated red pixels in the 3-D view all lie within a marker's reach of a contact."""
    paths, cameras = rendered
    for view, path in paths.items():
        img = read_png(path).astype(int)
        view_rows = int(SIZE[1] * (1 - V.LEGEND_FRACTION))
        r, g, b = (img[:view_rows, :, k] for k in range(3))
        rows, cols = np.nonzero((r > 150) & (r > 1.5 * g) & (r > 1.5 * b))
        assert len(rows) > 0
        centers = np.array([pixel_of(p, cameras[view], SIZE) for p in scene.points])
        d = np.min(np.hypot(cols[:, None] - centers[None, :, 0], rows[:, None] - centers[None, :, 1]), axis=1)
        assert d.max() < 0.06 * SIZE[0]


def ray_hits(triangles, origin, direction):
    """Moeller-Trumbore over all triangles: how many the ray origin + t d (t > 0) crosses."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    e1, e2 = b - a, c - a
    p = np.cross(direction, e2)
    det = np.einsum("ij,ij->i", e1, p)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = origin - a
    u = np.einsum("ij,ij->i", s, p) * inv
    q = np.cross(s, e1)
    v = (q @ direction) * inv
    t = np.einsum("ij,ij->i", e2, q) * inv
    return int(np.count_nonzero(ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)))


def test_hidden_flags_agree_with_ray_casting(scene, rendered):
    _, cameras = rendered
    triangles = scene.vertices[scene.faces]
    for cam in cameras.values():
        direction = np.asarray(cam["position"]) - np.asarray(cam["focal_point"])
        direction /= np.linalg.norm(direction)
        for point, normal, hidden in zip(scene.points, scene.normals, cam["hidden"]):
            origin = point - 1e-3 * scene.size * normal
            assert (ray_hits(triangles, origin, direction) > 0) == hidden


def test_glb_loads_back_with_expected_nodes(scene, tmp_path):
    path = tmp_path / "scene.glb"
    path.write_bytes(V.glb_bytes(scene))
    loaded = trimesh.load(path, force="scene")
    n = len(scene.points)
    expected = {"object"} | {f"{k}_{i}" for k in ("contact", "cone", "force") for i in range(n)}
    assert set(loaded.graph.nodes_geometry) == expected
    obj = loaded.geometry[loaded.graph["object"][1]]
    assert np.allclose(obj.vertices, scene.vertices, atol=1e-6)
    for i in range(n):
        cone = loaded.geometry[loaded.graph[f"cone_{i}"][1]].visual.material
        assert cone.alphaMode == "BLEND" and cone.baseColorFactor[3] < 255
        marker = loaded.geometry[loaded.graph[f"contact_{i}"][1]]
        assert np.allclose(marker.vertices.mean(axis=0), scene.points[i], atol=1e-3 * scene.size)
        assert is_red(marker.visual.material.baseColorFactor[:3])


def test_glb_places_the_grasp_where_the_file_placed_the_mesh(scene, tmp_path):
    # Every node carries the translation from the object frame to the file's coordinates.
    placed = V.GraspScene(scene.vertices, scene.faces, scene.points, scene.normals, scene.forces,
                          scene.mu, frame_origin=[0.1, -0.2, 0.3])
    path = tmp_path / "placed.glb"
    path.write_bytes(V.glb_bytes(placed))
    loaded = trimesh.load(path, force="scene")
    for name in ("object", "contact_0"):
        transform, geometry = loaded.graph[name]
        world = trimesh.transform_points(loaded.geometry[geometry].vertices, transform)
        local = loaded.geometry[geometry].vertices
        np.testing.assert_allclose(world - local, np.tile([0.1, -0.2, 0.3], (len(local), 1)), atol=1e-6)


def test_viewer_html_is_offline_and_embeds_the_mesh(scene):
    page = V.viewer_html([scene, scene], ["power", "precision"], "screwdriver")
    assert not URL.search(page)
    assert "<script src" not in page and "<link" not in page
    data = json.loads(re.search(r'<script id="data" type="application/json">(.*?)</script>', page, re.S).group(1))
    vertices = np.frombuffer(base64.b64decode(data["object"]["v"]), "<f4").reshape(-1, 3)
    faces = np.frombuffer(base64.b64decode(data["object"]["f"]), "<u4").reshape(-1, 3)
    assert np.allclose(vertices, scene.vertices, atol=1e-6) and np.array_equal(faces, scene.faces)
    assert [g["label"] for g in data["grasps"]] == ["power", "precision"]
    names = [p["name"] for p in data["grasps"][0]["parts"]]
    assert "contact_0" in names and "cone_2" in names and "force_1" in names


def test_write_visuals_and_report(scene, tmp_path):
    obj = SimpleNamespace(vertices=scene.vertices, faces=scene.faces)
    found = {"grasp": "power", "mu": 0.5, "found": True, "quality": R.quality("power", 0.0123, True),
             "contacts": R.contacts(scene.points, scene.normals, scene.forces), "jacobian": None,
             "ggl": [], "stats": {"evaluations": 10, "force_closure": 2, "seconds": 0.1}, "history": [],
             "visuals": {"images": [], "glb": None}}
    missing = {**found, "mu": 0.0, "found": False, "quality": R.quality("power", None, False),
               "contacts": [], "visuals": {"images": [], "glb": None}}
    doc = {"object": {"name": "screwdriver", "builtin": True, "file": None, "vertices": len(scene.vertices),
                      "radius": 0.1, "center_of_mass": [0, 0, 0]},
           "parameters": {"strategy": "default", "contacts": 3, "seed": 0, "samples": 100},
           "tool": {"version": "0.1.0"}, "created": "now", "results": [found, missing],
           "files": {"result": "result.json", "report": None, "viewer": None}}
    stems = {("power", 0.5): "s_power_mu0.5", ("power", 0.0): "s_power_mu0"}
    V.write_visuals(tmp_path, obj, doc, stems, size=SIZE)
    assert doc["files"] == {"result": "result.json", "report": "report.html", "viewer": "viewer.html"}
    images = found["visuals"]["images"]
    assert [i["view"] for i in images] == list(V.DEFAULT_VIEWS)
    for i in images:
        assert read_png(tmp_path / i["path"]).shape == (SIZE[1], SIZE[0], 3)
    assert (tmp_path / found["visuals"]["glb"]).is_file() and missing["visuals"]["glb"] is None
    report = (tmp_path / "report.html").read_text()
    assert not URL.search(report) and not URL.search((tmp_path / "viewer.html").read_text())
    for i in images:
        assert f"src='{i['path']}'" in report
    assert "0.0123" in report and "No force-closure grasp found" in report
