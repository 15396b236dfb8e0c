"""Target-grasp visuals: PNG images (VTK offscreen), GLB scenes (trimesh), an offline HTML viewer.

Every format is built from the same parts (:func:`scene_parts`): the object shaded grey, a red
sphere per contact (as in the paper's figures), a semi-transparent friction cone per contact and
an arrow per contact force. Conventions (docs/conventions.md): positions in the object frame,
normals point *into* the object, a contact force pushes into the object. A friction cone is drawn
outside the object with its apex at the contact, around the outward normal: the set of directions
a finger may push from. A force arrow ends at its contact and points along the force.

PNG rendering needs no display: VTK picks its EGL window (Mesa's libEGL) when told to, which this
module does before VTK is imported unless ``VTK_DEFAULT_OPENGL_WINDOW`` is already set.
"""
from __future__ import annotations

import base64
import html
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

# Headless rendering through EGL, unless the user chose another VTK window class.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

#: Colours (RGBA, 0..1) shared by every output format.
COLORS = {
    "object": (0.78, 0.78, 0.80, 1.0),
    "contact": (0.90, 0.0, 0.0, 1.0),
    "contact_hidden": (1.0, 0.55, 0.55, 1.0),
    "cone": (1.0, 0.75, 0.15, 0.35),
    "force": (0.10, 0.30, 0.95, 1.0),
}

#: Viewpoints of the PNG images: direction from the object towards the camera, in the object's
#: principal frame (x: longest extent, y: middle, z: smallest), so the object fills the image.
VIEWS = {
    "front": (0.0, 0.35, 1.0),
    "back": (0.0, -0.35, -1.0),  # the antipode of front: a convex object shows every point once
    "top": (0.0, 1.0, 0.15),
}
DEFAULT_VIEWS = ("front", "back")

#: Fraction of the image height below the 3-D view that holds the legend.
LEGEND_FRACTION = 0.2


@dataclass
class GraspScene:
    """One grasp on one object, ready to draw.

    vertices: (V, 3) mesh vertices, faces: (F, 3) triangle indices; points: (n, 3) contact
    positions, normals: (n, 3) inward unit normals, forces: (n, 3) force vectors (N) or (n,)
    normal-force magnitudes; mu: friction coefficient; title and lines: legend text. Everything
    is in the object frame (origin at the centre of mass); frame_origin: (3,) where that origin
    lies in the mesh file's coordinates, scaled to metres (the GLB places the scene there).
    """

    vertices: np.ndarray
    faces: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    forces: np.ndarray | None
    mu: float
    title: str = ""
    lines: list[str] = field(default_factory=list)
    frame_origin: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        self.frame_origin = np.asarray(self.frame_origin, dtype=float).reshape(3)
        self.vertices = np.asarray(self.vertices, dtype=float).reshape(-1, 3)
        self.faces = np.asarray(self.faces, dtype=np.int64).reshape(-1, 3)
        self.points = np.asarray(self.points, dtype=float).reshape(-1, 3)
        self.normals = np.asarray(self.normals, dtype=float).reshape(-1, 3)
        n = len(self.points)
        if len(self.normals) != n:
            raise ValueError(f"normals: expected {n} rows like points, got {len(self.normals)}")
        if self.forces is None:
            self.forces = self.normals.copy()
        else:
            f = np.asarray(self.forces, dtype=float)
            if f.shape == (n,):
                f = f[:, None] * self.normals
            if f.shape != (n, 3):
                raise ValueError(f"forces: expected shape ({n},) or ({n}, 3), got {f.shape}")
            self.forces = f

    @property
    def size(self) -> float:
        """Diagonal of the object's bounding box: the length every marker is scaled by."""
        return float(np.linalg.norm(np.ptp(self.vertices, axis=0))) or 1.0


@dataclass
class Part:
    """A named triangle mesh with one colour: what each output format draws."""

    name: str
    kind: str
    vertices: np.ndarray
    faces: np.ndarray
    color: tuple


def _rotation_z_to(d: np.ndarray) -> np.ndarray:
    """A rotation matrix taking +z to the unit vector d."""
    d = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, d)
    c = float(z @ d)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c)


def _sphere(center, radius, subdivisions=2):
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return s.vertices + np.asarray(center), s.faces


def _cone(apex, axis, height, radius, sections=32):
    """A closed cone, apex at `apex`, opening along the unit vector `axis`."""
    ring = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    base = np.stack([radius * np.cos(ring), radius * np.sin(ring), np.full(sections, height)], 1)
    local = np.vstack([[0.0, 0.0, 0.0], base, [0.0, 0.0, height]])
    i = np.arange(sections)
    j = (i + 1) % sections
    side = np.stack([np.zeros(sections, int), 1 + j, 1 + i], 1)
    cap = np.stack([np.full(sections, sections + 1), 1 + i, 1 + j], 1)
    verts = local @ _rotation_z_to(np.asarray(axis, float)).T + np.asarray(apex)
    return verts, np.vstack([side, cap])


def _arrow(tip, direction, length, radius, sections=16):
    """An arrow whose head ends at `tip`, pointing along the unit vector `direction`."""
    head_len = min(0.35 * length, 4.0 * radius)
    ring = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    c, s = np.cos(ring), np.sin(ring)
    shaft = length - head_len
    rows = [
        np.stack([radius * c, radius * s, np.zeros(sections)], 1),
        np.stack([radius * c, radius * s, np.full(sections, shaft)], 1),
        np.stack([2.2 * radius * c, 2.2 * radius * s, np.full(sections, shaft)], 1),
    ]
    local = np.vstack(rows + [[[0.0, 0.0, 0.0]], [[0.0, 0.0, length]]])
    bottom, tip_i = 3 * sections, 3 * sections + 1
    i = np.arange(sections)
    j = (i + 1) % sections
    faces = [
        np.stack([np.full(sections, bottom), j, i], 1),
        np.stack([i, j, sections + j], 1),
        np.stack([i, sections + j, sections + i], 1),
        np.stack([sections + i, sections + j, 2 * sections + j], 1),
        np.stack([sections + i, 2 * sections + j, 2 * sections + i], 1),
        np.stack([2 * sections + i, 2 * sections + j, np.full(sections, tip_i)], 1),
    ]
    d = np.asarray(direction, float)
    verts = local @ _rotation_z_to(d).T + (np.asarray(tip) - length * d / np.linalg.norm(d))
    return verts, np.vstack(faces)


def scene_parts(scene: GraspScene) -> list[Part]:
    """The object, then per contact i: `contact_i` (sphere), `cone_i`, `force_i` (arrow)."""
    size = scene.size
    marker = 0.02 * size
    cone_h = 0.12 * size
    parts = [Part("object", "object", scene.vertices, scene.faces, COLORS["object"])]
    fmax = max(float(np.max(np.linalg.norm(scene.forces, axis=1), initial=0.0)), 1e-300)
    for i, (p, n, f) in enumerate(zip(scene.points, scene.normals, scene.forces)):
        n = n / np.linalg.norm(n)
        v, fc = _sphere(p, marker)
        parts.append(Part(f"contact_{i}", "contact", v, fc, COLORS["contact"]))
        v, fc = _cone(p, -n, cone_h, scene.mu * cone_h)
        parts.append(Part(f"cone_{i}", "cone", v, fc, COLORS["cone"]))
        fn = float(np.linalg.norm(f))
        if fn > 0.0:
            length = 0.2 * size * max(fn / fmax, 0.15)
            v, fc = _arrow(p - 1.1 * marker * f / fn, f / fn, length, 0.006 * size)
            parts.append(Part(f"force_{i}", "force", v, fc, COLORS["force"]))
    return parts


def principal_frame(vertices: np.ndarray) -> np.ndarray:
    """Rows: the principal axes of the vertices, largest extent first (right-handed)."""
    x = np.asarray(vertices, float)
    _, _, vt = np.linalg.svd(x - x.mean(axis=0), full_matrices=False)
    axes = vt.copy()
    if np.linalg.det(axes) < 0:
        axes[2] = -axes[2]
    return axes


# ---------------------------------------------------------------------------------------------
# PNG (VTK offscreen)


def _polydata(part: Part):
    import pyvista as pv

    faces = np.hstack([np.full((len(part.faces), 1), 3), part.faces]).astype(np.int64)
    return pv.PolyData(np.asarray(part.vertices, float), faces.ravel())


def _occluded(obj_part: Part, direction, points, normals, size) -> list[bool]:
    """Whether the object hides each contact from a parallel camera looking along -direction
    (a segment test with an OBB tree)."""
    import vtk

    tree = vtk.vtkOBBTree()
    tree.SetDataSet(_polydata(obj_part))
    tree.BuildLocator()
    hidden = []
    for p, n in zip(points, normals):
        q = p - 1e-3 * size * n / np.linalg.norm(n)  # just outside the surface
        hits = vtk.vtkPoints()
        eye = q + 4.0 * size * np.asarray(direction)
        tree.IntersectWithLine(list(map(float, eye)), list(map(float, q)), hits, None)
        hidden.append(hits.GetNumberOfPoints() > 0)
    return hidden


def render_pngs(scene: GraspScene, paths: dict, size=(960, 720)) -> dict:
    """Render one PNG per view; `paths` maps a view name (keys of VIEWS) to a file path.

    Returns, per view, the camera: `view_matrix` and `projection_matrix` (4x4, VTK's, world to
    clip coordinates for the 3-D viewport's aspect), `viewport` ([x0, y0, x1, y1] as fractions
    of the image, y up), `position`, `focal_point`, `view_up`, and which contacts the object
    hides (`hidden`). Contact markers are drawn over everything so that none disappears behind
    the object, a cone or an arrow; a hidden one is light red. A legend strip below the 3-D view
    holds the title, the quality lines and the colour key.
    """
    import pyvista as pv
    import vtk

    width, height = int(size[0]), int(size[1])
    parts = scene_parts(scene)
    obj = parts[0]
    frame = principal_frame(obj.vertices)
    extent = scene.size

    plotter = pv.Plotter(off_screen=True, window_size=(width, height), lighting="light_kit")
    try:
        plotter.set_background("white")
        main = plotter.renderer
        main.SetViewport(0.0, LEGEND_FRACTION, 1.0, 1.0)
        for part in parts:
            if part.kind == "contact":
                continue
            rgba = part.color
            plotter.add_mesh(
                _polydata(part), color=rgba[:3], opacity=rgba[3], smooth_shading=part.kind != "cone",
                specular=0.2 if part.kind == "object" else 0.0, name=part.name,
            )
        ren_win = plotter.ren_win
        ren_win.SetNumberOfLayers(2)
        overlay = vtk.vtkRenderer()
        overlay.SetLayer(1)
        overlay.SetViewport(0.0, LEGEND_FRACTION, 1.0, 1.0)
        overlay.SetActiveCamera(main.GetActiveCamera())
        overlay.InteractiveOff()
        ren_win.AddRenderer(overlay)
        markers = []
        for part in parts:
            if part.kind != "contact":
                continue
            mapper = vtk.vtkPolyDataMapper()
            mapper.SetInputData(_polydata(part))
            actor = vtk.vtkActor()
            actor.SetMapper(mapper)
            actor.GetProperty().SetAmbient(0.45)
            actor.GetProperty().SetDiffuse(0.55)
            overlay.AddActor(actor)
            markers.append(actor)

        legend = vtk.vtkRenderer()
        legend.SetViewport(0.0, 0.0, 1.0, LEGEND_FRACTION)
        legend.SetBackground(0.95, 0.95, 0.95)
        legend.InteractiveOff()
        ren_win.AddRenderer(legend)
        strip = LEGEND_FRACTION * height
        text_lines = ([scene.title] if scene.title else []) + list(scene.lines)
        font = max(10, int(strip / (len(text_lines) + 1.6) * 0.75))
        for k, line in enumerate(text_lines):
            _text(legend, line, (8, strip - (k + 1) * font * 1.25), font, (0.0, 0.0, 0.0), bold=k == 0)
        key = [("red: contacts", COLORS["contact"]), ("light red: hidden contact", COLORS["contact_hidden"]),
               ("amber: friction cones", (0.85, 0.55, 0.0)), ("blue: forces", COLORS["force"])]
        for k, (label, rgba) in enumerate(key):
            _text(legend, label, (width - 8, strip - (k + 1) * font * 1.25), font, rgba[:3], right=True)

        cameras = {}
        for view, path in paths.items():
            if view not in VIEWS:
                raise ValueError(f"view: expected one of {sorted(VIEWS)}, got {view!r}")
            direction = np.asarray(VIEWS[view], float) @ frame
            direction /= np.linalg.norm(direction)
            up = frame[1] - (frame[1] @ direction) * direction
            if np.linalg.norm(up) < 1e-6:
                up = frame[2]
            camera = _fit_camera(main.GetActiveCamera(), parts, direction, up,
                                 width / ((1.0 - LEGEND_FRACTION) * height))
            plotter.camera_set = True
            main.ResetCameraClippingRange()
            hidden = _occluded(obj, direction, scene.points, scene.normals, extent)
            for actor, h in zip(markers, hidden):
                actor.GetProperty().SetColor(*COLORS["contact_hidden" if h else "contact"][:3])
            ren_win.Render()
            img = plotter.screenshot(filename=None, return_img=True)
            if path is not None:
                _write_png(path, img)
            aspect = width / ((1.0 - LEGEND_FRACTION) * height)
            near, far = camera.GetClippingRange()
            cameras[view] = {
                "position": list(map(float, camera.GetPosition())),
                "focal_point": list(map(float, camera.GetFocalPoint())),
                "view_up": list(map(float, camera.GetViewUp())),
                "parallel_scale": float(camera.GetParallelScale()),
                "clipping_range": [float(near), float(far)],
                "view_matrix": _matrix(camera.GetViewTransformMatrix()),
                "projection_matrix": _matrix(camera.GetProjectionTransformMatrix(aspect, -1.0, 1.0)),
                "viewport": [0.0, LEGEND_FRACTION, 1.0, 1.0],
                "hidden": [bool(h) for h in hidden],
                "image": img if path is None else None,
            }
        return cameras
    finally:
        plotter.close()


def _fit_camera(camera, parts, direction, up, aspect, margin=1.08):
    """Parallel projection along -direction that frames every part's vertices exactly."""
    pts = np.vstack([p.vertices for p in parts])
    right = np.cross(direction, up)
    right /= np.linalg.norm(right)
    up = np.cross(right, direction)
    u, v, w = pts @ right, pts @ up, pts @ direction
    mid = 0.5 * (u.min() + u.max()) * right + 0.5 * (v.min() + v.max()) * up
    focal = mid + 0.5 * (w.min() + w.max()) * direction
    depth = float(np.ptp(w)) + 1e-12
    camera.ParallelProjectionOn()
    camera.SetFocalPoint(*focal)
    camera.SetPosition(*(focal + 2.0 * depth * direction))
    camera.SetViewUp(*up)
    half_h = 0.5 * max(np.ptp(v), np.ptp(u) / aspect) * margin
    camera.SetParallelScale(float(half_h) or 1.0)
    return camera


def _text(renderer, text, pos, size, rgb, bold=False, right=False):
    import vtk

    actor = vtk.vtkTextActor()
    actor.SetInput(text)
    prop = actor.GetTextProperty()
    prop.SetFontSize(int(size))
    prop.SetColor(*rgb)
    prop.SetBold(bool(bold))
    prop.SetJustificationToRight() if right else prop.SetJustificationToLeft()
    actor.SetDisplayPosition(int(pos[0]), int(pos[1]))
    renderer.AddViewProp(actor)


def _matrix(m) -> list:
    return [[float(m.GetElement(i, j)) for j in range(4)] for i in range(4)]


def _write_png(path, img: np.ndarray) -> None:
    from PIL import Image
    import io

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img[..., :3])).save(buf, format="PNG")
    from .results import write_bytes_atomic

    write_bytes_atomic(path, buf.getvalue())


def project(points, camera: dict, size) -> np.ndarray:
    """Pixel coordinates (column, row from the top) of world points in an image of `size`."""
    width, height = size
    x0, y0, x1, y1 = camera["viewport"]
    m = np.asarray(camera["projection_matrix"]) @ np.asarray(camera["view_matrix"])
    p = np.hstack([np.asarray(points, float).reshape(-1, 3), np.ones((len(points), 1))]) @ m.T
    ndc = p[:, :3] / p[:, 3:4]
    col = (x0 + (ndc[:, 0] + 1.0) / 2.0 * (x1 - x0)) * width
    row = (1.0 - (y0 + (ndc[:, 1] + 1.0) / 2.0 * (y1 - y0))) * height
    return np.stack([col, row], 1)


# ---------------------------------------------------------------------------------------------
# GLB (trimesh)


def glb_bytes(scene: GraspScene) -> bytes:
    """A binary glTF scene with one node per part (`object`, `contact_i`, `cone_i`, `force_i`);
    the cones are semi-transparent (alphaMode BLEND). The geometry is in the object frame and
    each node is translated by `frame_origin`, so a viewer shows the grasp on the mesh where
    the file placed it (file axes and origin, metres)."""
    import trimesh
    from trimesh.visual.material import PBRMaterial

    place = np.eye(4)
    place[:3, 3] = scene.frame_origin
    out = trimesh.Scene()
    for part in scene_parts(scene):
        rgba = [float(c) for c in part.color]
        material = PBRMaterial(
            name=part.kind, baseColorFactor=rgba, metallicFactor=0.0, roughnessFactor=0.7,
            alphaMode="BLEND" if rgba[3] < 1.0 else "OPAQUE", doubleSided=part.kind == "cone",
        )
        mesh = trimesh.Trimesh(part.vertices, part.faces, process=False)
        mesh.visual = trimesh.visual.TextureVisuals(material=material)
        out.add_geometry(mesh, node_name=part.name, geom_name=part.name, transform=place)
    return out.export(file_type="glb")


# ---------------------------------------------------------------------------------------------
# Offline HTML viewer (inline WebGL, no external resource)


def _b64(array, dtype) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


def viewer_html(scenes: list[GraspScene], labels: list[str], title: str) -> str:
    """One HTML file that shows every grasp of a run (a menu picks one) with an inline WebGL
    viewer: drag to rotate, wheel to zoom. The meshes are embedded as base64 little-endian
    arrays; the file loads nothing from anywhere."""
    if not scenes:
        raise ValueError("viewer_html: expected at least one grasp scene, got none")
    grasps = []
    for scene, label in zip(scenes, labels):
        parts = []
        for part in scene_parts(scene)[1:]:
            parts.append({"name": part.name, "color": list(part.color),
                          "v": _b64(part.vertices, "<f4"), "f": _b64(part.faces, "<u4")})
        grasps.append({"label": label, "title": scene.title, "lines": scene.lines, "parts": parts})
    obj = scenes[0]
    data = {
        "object": {"v": _b64(obj.vertices, "<f4"), "f": _b64(obj.faces, "<u4"),
                   "color": list(COLORS["object"])},
        "grasps": grasps,
    }
    template = (Path(__file__).parent / "viewer" / "viewer.html").read_text(encoding="utf-8")
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    return template.replace("__TITLE__", html.escape(title)).replace("__DATA__", payload)


# ---------------------------------------------------------------------------------------------
# All visuals of a run, and report.html


def scene_from_entry(obj, entry: dict, object_name: str) -> GraspScene:
    """The GraspScene of one element of result.json's `results` (a found grasp)."""
    q = entry["quality"]
    c = entry["contacts"]
    lines = [f"{q['metric']} = {q['value']:.6g} ({q['better']} is better), force closure: "
             f"{'yes' if q['force_closure'] else 'no'}",
             f"{len(c)} contacts; {entry['stats']['evaluations']} grasps evaluated"]
    origin = np.asarray(getattr(obj, "frame_origin", np.zeros(3)), dtype=float).reshape(3)
    lines.append("shown in the object frame: origin at the centre of mass, which is at "
                 f"({', '.join(f'{x:+.4f}' for x in origin)}) m in the mesh file's axes")
    return GraspScene(
        obj.vertices, obj.faces, [k["position"] for k in c], [k["normal"] for k in c],
        [k["force"] for k in c], entry["mu"],
        title=f"{object_name}: {entry['grasp']} grasp, mu {entry['mu']:g}", lines=lines,
        frame_origin=origin)


def write_visuals(out_dir, obj, doc: dict, stems: dict, views=DEFAULT_VIEWS, size=(960, 720)) -> None:
    """Write per found grasp PNGs (images/STEM_VIEW.png) and a GLB (scenes/STEM.glb), then
    viewer.html and report.html; record their paths (relative to out_dir) in `doc`."""
    from .results import write_bytes_atomic, write_text_atomic

    out_dir = Path(out_dir)
    name = doc["object"]["name"]
    scenes, labels = [], []
    for entry in doc["results"]:
        if not entry["found"]:
            continue
        stem = stems[(entry["grasp"], entry["mu"])]
        scene = scene_from_entry(obj, entry, name)
        paths = {v: out_dir / "images" / f"{stem}_{v}.png" for v in views}
        cameras = render_pngs(scene, paths, size=size)
        entry["visuals"]["images"] = [
            {"view": v, "path": f"images/{stem}_{v}.png", "width": int(size[0]), "height": int(size[1]),
             "camera": {k: val for k, val in cameras[v].items() if k != "image"}}
            for v in views]
        glb = f"scenes/{stem}.glb"
        write_bytes_atomic(out_dir / glb, glb_bytes(scene))
        entry["visuals"]["glb"] = glb
        scenes.append(scene)
        labels.append(f"{entry['grasp']} grasp, mu {entry['mu']:g}")
    if scenes:
        write_text_atomic(out_dir / "viewer.html", viewer_html(scenes, labels, f"grasp-tool: {name}"))
        doc["files"]["viewer"] = "viewer.html"
    write_text_atomic(out_dir / "report.html", report_html(doc))
    doc["files"]["report"] = "report.html"


def _fmt(x, spec=".6g") -> str:
    return "-" if x is None else format(x, spec)


def report_html(doc: dict) -> str:
    """A self-contained page with every grasp of the run: its images, contacts and numbers."""
    e = html.escape
    o, p = doc["object"], doc["parameters"]
    rows = []
    for r in doc["results"]:
        q, s = r["quality"], r["stats"]
        rows.append(f"<tr><td>{e(r['grasp'])}</td><td>{r['mu']:g}</td><td>{e(q['metric'])}</td>"
                    f"<td>{_fmt(q['value'])}</td><td>{'yes' if r['found'] else 'no'}</td>"
                    f"<td>{s['evaluations']}</td><td>{s['force_closure']}</td><td>{_fmt(s['seconds'], '.3f')}</td></tr>")
    sections = []
    for r in doc["results"]:
        head = f"<h2>{e(r['grasp'])} grasp, mu {r['mu']:g}</h2>"
        if not r["found"]:
            sections.append(head + "<p class=bad>No force-closure grasp found.</p>")
            continue
        imgs = "".join(f"<figure><img src='{e(i['path'])}' width={i['width'] // 2} alt='{e(i['view'])} view'>"
                       f"<figcaption>{e(i['view'])}</figcaption></figure>" for i in r["visuals"]["images"])
        contacts = "".join(
            f"<tr><td>{k + 1}</td><td>{c.get('index', '-')}</td>"
            + "".join(f"<td>{', '.join(_fmt(v, '+.4f') for v in c[key])}</td>" for key in ("position", "normal", "force"))
            + "</tr>" for k, c in enumerate(r["contacts"]))
        j = r["jacobian"] or {}
        jac = (f"<p>Grasp matrix: singular values {', '.join(_fmt(v, '.4g') for v in j.get('singular_values', []))}; "
               f"minimum {_fmt(j.get('min_singular_value'), '.4g')}, ellipsoid volume {_fmt(j.get('volume'), '.4g')}, "
               f"isotropy {_fmt(j.get('isotropy'), '.4g')}.</p>") if j else ""
        glb = r["visuals"].get("glb")
        links = f"<p>3-D scene: <a href='{e(glb)}'>{e(glb)}</a> (glTF)</p>" if glb else ""
        q = r["quality"]
        sections.append(
            head + f"<p><b>{e(q['metric'])} = {_fmt(q['value'])}</b> ({e(q['better'])} is better), force closure.</p>"
            + f"<div class=imgs>{imgs}</div>"
            + "<table><tr><th>#</th><th>sample</th><th>position (m)</th><th>inward normal</th><th>force (N)</th></tr>"
            + contacts + "</table>" + jac + links)
    viewer = doc["files"].get("viewer")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>grasp-tool report: {e(o['name'])}</title>
<style>
body {{ font-family: sans-serif; margin: 24px; color: #222; }}
table {{ border-collapse: collapse; margin: 8px 0; }}
td, th {{ border: 1px solid #ccc; padding: 3px 8px; text-align: right; font-variant-numeric: tabular-nums; }}
th {{ background: #f2f2f2; }}
.imgs {{ display: flex; flex-wrap: wrap; gap: 12px; }}
figure {{ margin: 0; }} figcaption {{ text-align: center; color: #666; }}
.bad {{ color: #b00; font-weight: bold; }}
</style></head><body>
<h1>grasp-tool report: {e(o['name'])}</h1>
<p>Object: {e(o['name'])}{' (built-in)' if o['builtin'] else ' from ' + e(str(o['file']))}, {o['vertices']} vertices,
radius {_fmt(o['radius'], '.4g')} m, centre of mass ({', '.join(_fmt(v, '.4g') for v in o['center_of_mass'])}).
Search: {e(p['strategy'])} strategy, {p['contacts']} contacts, seed {p['seed']}, {p['samples']} surface samples.
grasp-tool {e(doc['tool']['version'])}, {e(doc['created'])}.</p>
{f"<p>Interactive view: <a href='{e(viewer)}'>{e(viewer)}</a></p>" if viewer else ""}
<table><tr><th>grasp</th><th>mu</th><th>metric</th><th>quality</th><th>force closure</th><th>evaluations</th><th>FC found</th><th>seconds</th></tr>
{''.join(rows)}</table>
{''.join(sections)}
</body></html>
"""
