"""The offline viewer (viewer/viewer.html) in headless Chromium: the first view frames the
object below the header bar, contact markers show through the object, and without WebGL the
page links the PNGs. Skipped when Chromium is not installed (scripts/setup.sh --tests installs
it)."""
import shutil
import subprocess

import numpy as np
import pytest

import grasp_tool
from grasp_tool import visuals as V

from test_cli import HANDLE_GRASP

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="headless Chromium is not installed "
                                "(Debian package chromium; scripts/setup.sh --tests installs it)")
SIZE = (1000, 750)
GL = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader"]  # software WebGL, no GPU


def chromium(args, url, timeout=120):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-dev-shm-usage", "--hide-scrollbars",
                           f"--window-size={SIZE[0]},{SIZE[1]}", "--virtual-time-budget=5000", *args, url],
                          capture_output=True, text=True, timeout=timeout)


def screenshot(page, tmp_path, view=None):
    png = tmp_path / f"shot{'' if view is None else '_' + '_'.join(f'{x:.2f}' for x in view)}.png"
    url = page.as_uri() + ("" if view is None else "#view=" + ",".join(f"{x:.6f}" for x in view))
    proc = chromium([*GL, f"--screenshot={png}"], url)
    assert png.is_file(), proc.stderr[-2000:]
    from PIL import Image

    return np.asarray(Image.open(png).convert("RGB")).astype(int)


@pytest.fixture(scope="module")
def scene():
    obj = grasp_tool.load_object("screwdriver", samples=0)
    points = np.array([c["position"] for c in HANDLE_GRASP])
    normals = np.array([c["normal"] for c in HANDLE_GRASP])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return V.GraspScene(obj.vertices, obj.faces, points, normals, normals, 0.5, title="screwdriver: power grasp",
                        lines=["a line of text", "another line"])


@pytest.fixture(scope="module")
def page(scene, tmp_path_factory):
    folder = tmp_path_factory.mktemp("viewer")
    path = folder / "viewer.html"
    path.write_text(V.viewer_html([scene], ["power grasp, mu 0.5"], "grasp-tool: screwdriver",
                                  [["images/s_front.png", "images/s_back.png"]]))
    return path


def bar_bottom(img) -> int:
    """The row of the header bar's bottom border (#ccc) at the left edge."""
    rows = [r for r in range(img.shape[0] // 2) if all(abs(img[r, 5] - 204) <= 3)]
    assert rows, "no header bar border found"
    return max(rows)


def red(img):
    """Pixels of a visible contact marker (red), not the amber cones."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 60) & (g < 0.3 * r) & (abs(g - b) < 25)


def light_red(img):
    """Pixels of a marker the object hides (light red, as in the PNGs)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 80) & (g > 0.4 * r) & (g < 0.75 * r) & (abs(g - b) < 25)


def _mesh(name):
    if name == "box":  # compact: its bounding sphere is nearly full
        import trimesh

        m = trimesh.creation.box((0.10, 0.08, 0.12))
        return np.asarray(m.vertices), np.asarray(m.faces)
    obj = grasp_tool.load_object(name, samples=0)
    return obj.vertices, obj.faces


@pytest.mark.parametrize("name", ["screwdriver", "hammer", "box"])
def test_first_view_frames_the_object_below_the_bar(name, tmp_path):
    vertices, faces = _mesh(name)
    points = vertices[:3]
    normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    scene = V.GraspScene(vertices, faces, points, normals, normals, 0.5, title=name, lines=["one", "two"])
    page = tmp_path / "viewer.html"
    page.write_text(V.viewer_html([scene], ["power"], f"grasp-tool: {name}"))
    img = screenshot(page, tmp_path)
    top = bar_bottom(img)
    below = img[top + 1:]
    drawn = np.any(below < 235, axis=2)  # the object and its grasp on the white background
    rows, cols = np.nonzero(drawn)
    assert len(rows) > 2000, "nothing drawn"
    # Inside the canvas with a margin on every side, and not cut by the bar.
    assert rows.min() > 3 and rows.max() < below.shape[0] - 4
    assert cols.min() > 3 and cols.max() < below.shape[1] - 4
    # And large enough to see: at least a third of the view's smaller side.
    assert max(rows.max() - rows.min(), cols.max() - cols.min()) > min(below.shape[:2]) / 3


def test_markers_show_through_the_object(scene, tmp_path):
    # Contact 1 alone, so no other marker (or its anti-aliased edge) can be counted for it.
    one = V.GraspScene(scene.vertices, scene.faces, scene.points[:1], scene.normals[:1], scene.forces[:1],
                       scene.mu, title=scene.title, lines=scene.lines)
    page = tmp_path / "one.html"
    page.write_text(V.viewer_html([one], ["contact 1"], "grasp-tool: screwdriver"))
    obj_part = V.scene_parts(one)[0]
    # A view from behind contact 1 (the camera on the far side of the handle): the object hides it.
    view = np.asarray(one.normals[0], float)
    hidden = V._occluded(obj_part, view, one.points, one.normals, one.size)
    assert hidden[0], "the chosen view does not hide contact 1"
    img = screenshot(page, tmp_path, view)
    assert red(img[bar_bottom(img) + 1:]).sum() < 10  # hidden: light red, not red
    assert light_red(img[bar_bottom(img) + 1:]).sum() >= 30, "the hidden contact marker is not drawn"
    # From the front it is in view: red.
    assert not V._occluded(obj_part, -view, one.points, one.normals, one.size)[0]
    front = screenshot(page, tmp_path, -view)
    assert red(front[bar_bottom(front) + 1:]).sum() >= 30


def test_without_webgl_the_page_links_the_pngs(page):
    proc = chromium(["--disable-webgl", "--disable-3d-apis", "--dump-dom"], page.as_uri())
    dom = proc.stdout
    assert 'id="nogl" style="display: block;"' in dom, dom[-2000:]
    assert '<a href="images/s_front.png">' in dom and '<a href="images/s_back.png">' in dom
    proc = chromium([*GL, "--dump-dom"], page.as_uri())  # with WebGL: the canvas, no links
    assert 'id="nogl">' in proc.stdout and '<a href="images/s_front.png">' not in proc.stdout
    assert '">1</div><div class="num"' in proc.stdout  # the contact numbers, from 1
