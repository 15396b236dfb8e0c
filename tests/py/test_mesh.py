"""Loading, validation and mass properties, checked against trimesh (an independent reference)."""
import hashlib
import json
import logging
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import trimesh

import grasp_tool
from grasp_tool import MeshError, load_object

from conftest import YCB
STEMS = ["043_phillips_screwdriver", "044_flat_screwdriver", "048_hammer"]


def rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("stem", STEMS)
def test_mass_properties_match_trimesh(stem):
    path = YCB / f"{stem}.stl"
    obj = load_object(path, samples=0)
    ref = trimesh.load(path, force="mesh")
    assert ref.is_watertight and obj.is_closed
    ref.density = obj.density
    assert obj.volume == pytest.approx(ref.volume, rel=1e-6)
    assert obj.mass == pytest.approx(ref.mass, rel=1e-6)
    # Centre of mass: relative to the object's size (it may be near the file's origin).
    assert np.abs(obj.frame_origin - ref.center_mass).max() <= 1e-6 * obj.radius
    assert rel(obj.inertia, ref.moment_inertia) <= 1e-6
    assert obj.area == pytest.approx(ref.area, rel=1e-9)
    # Object frame: centre of mass at the origin; vertices are the file's, shifted.
    assert np.all(obj.center_of_mass == 0)
    assert obj.radius == pytest.approx(
        np.linalg.norm(ref.vertices - ref.center_mass, axis=1).max(), rel=1e-9)
    assert len(obj.vertices) == len(ref.vertices) and len(obj.faces) == len(ref.faces)
    assert obj.warnings == ()


def test_stl_and_obj_give_the_same_closed_object():
    stem = "044_flat_screwdriver"  # the one textured OBJ kept in tests/data/ycb
    stl = load_object(YCB / f"{stem}.stl", samples=0)
    obj = load_object(YCB / f"{stem}.obj", samples=0)  # its textured.mtl is missing
    assert stl.is_closed and obj.is_closed
    assert len(obj.vertices) == len(stl.vertices)  # UV seams welded
    np.testing.assert_allclose(np.sort(obj.vertices, axis=0), np.sort(stl.vertices, axis=0),
                               atol=1e-6)
    assert obj.volume == pytest.approx(stl.volume, rel=1e-6)
    assert np.abs(obj.frame_origin - stl.frame_origin).max() <= 1e-6 * stl.radius
    assert rel(obj.inertia, stl.inertia) <= 1e-6


@pytest.mark.parametrize("ext", ["ply", "off", "glb", "dae", "gltf"])
def test_format_round_trip_in_millimetres(tmp_path, ext):
    src = YCB / "048_hammer.stl"
    ref = load_object(src, samples=0)
    mesh = trimesh.load(src, force="mesh")
    mesh.apply_scale(1000.0)
    out = tmp_path / f"hammer_mm.{ext}"
    if ext == "gltf":  # JSON plus separate .bin buffers
        for name, data in mesh.export(file_type="gltf").items():
            (tmp_path / name).write_bytes(data)
        out = tmp_path / "model.gltf"
    else:
        mesh.export(out)
    obj = load_object(out, units="mm", samples=0)
    assert obj.is_closed, obj.warnings
    assert obj.warnings == ()
    assert obj.units == "mm" and obj.scale == 0.001
    assert len(obj.faces) == 16384
    assert obj.volume == pytest.approx(ref.volume, rel=1e-6)
    assert np.abs(obj.frame_origin - ref.frame_origin).max() <= 1e-6 * ref.radius
    assert rel(obj.inertia, ref.inertia) <= 1e-6
    # Read as metres it is 300 m long: a warning names the unit it looks like.
    big = load_object(out, samples=0)
    assert any("units='mm'" in w for w in big.warnings), big.warnings


def test_scene_with_node_transforms_is_merged(tmp_path):
    a = trimesh.creation.box(extents=(0.1, 0.02, 0.02))
    b = trimesh.creation.box(extents=(0.02, 0.05, 0.03))
    scene = trimesh.Scene()
    scene.add_geometry(a, transform=trimesh.transformations.translation_matrix((0.0, 0.0, 0.0)))
    rot = trimesh.transformations.rotation_matrix(0.3, (0, 0, 1))
    rot[:3, 3] = (0.2, 0.1, 0.0)
    scene.add_geometry(b, transform=rot)
    out = tmp_path / "two.glb"
    scene.export(out)
    obj = load_object(out, samples=0)
    ref = scene.to_mesh()
    ref.density = obj.density
    assert obj.is_closed and obj.report["components"] == 2
    assert obj.volume == pytest.approx(ref.volume, rel=1e-6)
    assert np.abs(obj.frame_origin - ref.center_mass).max() <= 1e-6
    assert rel(obj.inertia, ref.moment_inertia) <= 1e-6
    from_scene = load_object(scene, samples=0)
    assert from_scene.volume == pytest.approx(obj.volume, rel=1e-6)
    assert np.abs(from_scene.frame_origin - obj.frame_origin).max() <= 1e-6


def test_trimesh_and_path_inputs_agree():
    path = YCB / "044_flat_screwdriver.stl"
    from_str = load_object(str(path), samples=100, seed=3)
    from_path = load_object(path, samples=100, seed=3)
    from_mesh = load_object(trimesh.load(path, force="mesh"), samples=100, seed=3)
    np.testing.assert_array_equal(from_str.samples.points, from_path.samples.points)
    assert from_mesh.volume == pytest.approx(from_path.volume, rel=1e-12)
    np.testing.assert_allclose(from_mesh.frame_origin, from_path.frame_origin, atol=1e-12)
    assert from_path.source == path.resolve() and from_mesh.source is None
    assert from_path.name == "044_flat_screwdriver"
    assert from_path.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert len(from_mesh.sha256) == 64


def test_arrays_are_read_only_and_shaped():
    obj = load_object(YCB / "048_hammer.stl", samples=10)
    assert obj.vertices.shape == (8194, 3) and obj.vertices.dtype == np.float64
    assert obj.faces.shape == (16384, 3)
    assert obj.inertia.shape == (3, 3) and obj.center_of_mass.shape == (3,)
    assert obj.samples.points.shape == (10, 3) and obj.samples.normals.shape == (10, 3)
    with pytest.raises(ValueError):
        obj.vertices[0, 0] = 1.0


def test_units_and_scale():
    path = YCB / "048_hammer.stl"
    m = load_object(path, samples=0)
    cm = load_object(path, units="cm", samples=0)
    s = load_object(path, scale=2.0, samples=0)
    assert cm.volume == pytest.approx(m.volume * 1e-6, rel=1e-12)
    assert s.volume == pytest.approx(m.volume * 8, rel=1e-12)
    assert s.units == "" and s.scale == 2.0
    with pytest.raises(ValueError, match="not both"):
        load_object(path, scale=0.001, units="mm")
    with pytest.raises(ValueError, match="unknown unit"):
        load_object(path, units="furlong")
    with pytest.raises(ValueError, match="scale"):
        load_object(path, scale=-1.0)
    with pytest.raises(ValueError, match="density or mass"):
        load_object(path, density=1000.0, mass=1.0)
    with pytest.raises(ValueError, match="samples"):
        load_object(path, samples=-5)
    with pytest.raises(ValueError, match="seed"):
        load_object(path, seed=-1)
    small = load_object(path, units="mm", samples=0)  # 0.3 mm across
    assert any("units='m'" in w for w in small.warnings), small.warnings


def test_density_and_mass():
    path = YCB / "043_phillips_screwdriver.stl"
    d = load_object(path, density=2000.0, samples=0)
    m = load_object(path, mass=0.5, samples=0)
    base = load_object(path, samples=0)
    assert base.density == 1000.0
    assert d.mass == pytest.approx(2 * base.mass, rel=1e-12)
    np.testing.assert_allclose(d.inertia, 2 * base.inertia, rtol=1e-12)
    assert m.mass == 0.5 and m.density == pytest.approx(0.5 / base.volume, rel=1e-12)
    np.testing.assert_allclose(m.inertia, base.inertia * 0.5 / base.mass, rtol=1e-12)


def test_open_mesh_falls_back_to_area_centroid(caplog):
    box = trimesh.creation.box(extents=(0.1, 0.06, 0.04))
    box.update_faces(np.arange(len(box.faces)) != 0)  # drop one triangle
    box.remove_unreferenced_vertices()
    with caplog.at_level(logging.WARNING, logger="grasp_tool.objects"):
        obj = load_object(box, samples=50)
    assert not obj.is_closed
    assert any("open boundary" in w for w in obj.warnings)
    assert any("area centroid" in w for w in obj.warnings)
    assert "open boundary" in caplog.text
    # Reference: the area-weighted mean of the triangle centroids.
    np.testing.assert_allclose(obj.frame_origin,
                               (box.triangles_center * box.area_faces[:, None]).sum(0) / box.area,
                               atol=1e-15)


def test_inconsistent_winding_is_fixed():
    box = trimesh.creation.box(extents=(0.1, 0.06, 0.04))
    faces = box.faces.copy()
    faces[[1, 5, 8]] = faces[[1, 5, 8]][:, ::-1]
    obj = load_object(trimesh.Trimesh(box.vertices, faces, process=False), samples=0)
    assert obj.is_closed and obj.report["flipped_faces"] == 3
    assert any("inconsistent winding" in w for w in obj.warnings)
    assert obj.volume == pytest.approx(0.1 * 0.06 * 0.04, rel=1e-12)
    inside_out = load_object(trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False),
                             samples=0)
    assert inside_out.volume == pytest.approx(0.1 * 0.06 * 0.04, rel=1e-12)
    assert any("reversed" in w for w in inside_out.warnings)


def test_duplicate_and_degenerate_faces_removed():
    box = trimesh.creation.box(extents=(0.1, 0.06, 0.04))
    faces = np.vstack([box.faces, box.faces[:2], [[0, 0, 1]]])
    obj = load_object(trimesh.Trimesh(box.vertices, faces, process=False), samples=0)
    assert obj.is_closed and len(obj.faces) == 12
    assert obj.report["duplicate_faces"] == 2 and obj.report["degenerate_faces"] == 1
    assert any("duplicate" in w for w in obj.warnings)
    assert any("degenerate" in w for w in obj.warnings)


def test_mesh_error_is_the_bound_value_error():
    assert issubclass(MeshError, ValueError)
    assert grasp_tool.MeshError is grasp_tool._core.MeshError
    with pytest.raises(ValueError):
        load_object("/nonexistent/thing.stl")


# The bad-file corpus, each loaded in its own interpreter so that a crash shows as a failure
# here instead of killing the test run.
def _write_bad(kind, d):
    if kind == "empty":
        p = d / "empty.stl"
        p.write_bytes(b"")
    elif kind == "truncated_stl":
        p = d / "truncated.stl"
        tri = np.zeros(12, np.float32).tobytes() + b"\0\0"
        p.write_bytes(b"\0" * 80 + np.uint32(1000).tobytes() + tri * 10)
    elif kind == "garbage_obj":
        p = d / "garbage.obj"
        p.write_text("this is not a mesh\n\x01\x02 {}[] f f f\nlorem ipsum 3.5 -\n" * 50)
    elif kind == "nan_vertices":
        p = d / "nan.stl"
        head = b"\0" * 80 + np.uint32(2).tobytes()
        good = np.array([0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0], np.float32).tobytes() + b"\0\0"
        bad = np.array([0, 0, 1, 0, 0, 0, np.nan, 0, 0, 0, 1, 0], np.float32).tobytes() + b"\0\0"
        p.write_bytes(head + good + bad)
    elif kind == "degenerate":
        p = d / "degenerate.obj"
        p.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    elif kind == "nan_obj":
        p = d / "nan.obj"
        p.write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    elif kind == "ply_without_end_header":  # made assimp 5.2 loop forever
        p = d / "cut.ply"
        p.write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\n" + bytes(range(1, 200)))
    elif kind == "random_bytes_glb":
        p = d / "noise.glb"
        p.write_bytes(np.random.default_rng(0).integers(0, 256, 3000, np.uint8).tobytes())
    elif kind in ("truncated_binary_ply", "truncated_off"):
        # assimp 5.2 segfaults on the first and hits an assertion (abort) on the second.
        ext = "ply" if kind == "truncated_binary_ply" else "off"
        full = d / f"full.{ext}"
        trimesh.load(YCB / "048_hammer.stl", force="mesh").export(full)
        data = full.read_bytes()
        p = d / f"cut.{ext}"
        p.write_bytes(data[: int(len(data) * (0.5 if ext == "ply" else 0.8))])
    elif kind == "points_only":
        p = d / "points.ply"
        p.write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                     "property float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n")
    elif kind == "directory":
        p = d / "a_folder.stl"
        p.mkdir()
    elif kind == "unknown_format":
        p = d / "mesh.xyzzy"
        p.write_text("solid x\n")
    elif kind == "missing":
        p = d / "missing.stl"
    return p


BAD = {
    "empty": "empty",
    "truncated_stl": "truncated binary STL: the header declares 1000 triangles",
    "garbage_obj": "no triangles|cannot be read",
    "nan_vertices": "non-finite",
    "degenerate": "zero area",
    "nan_obj": "non-finite",
    "ply_without_end_header": "no 'end_header'",
    "random_bytes_glb": "cannot be read",
    "truncated_binary_ply": "crashed|cannot be read",
    "truncated_off": "crashed|cannot be read",
    "points_only": "no triangles|cannot be read",
    "directory": "directory",
    "unknown_format": "unknown mesh format",
    "missing": "no such file",
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_files_give_clear_errors_without_crashing(tmp_path, kind):
    path = _write_bad(kind, tmp_path)
    code = textwrap.dedent(f"""
        import json, sys
        import grasp_tool
        try:
            grasp_tool.load_object({str(path)!r})
        except grasp_tool.MeshError as e:
            print(json.dumps({{"type": "MeshError", "value_error": isinstance(e, ValueError),
                              "message": str(e)}}))
        else:
            print(json.dumps({{"type": None}}))
    """)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, f"interpreter died ({run.returncode}): {run.stderr[-2000:]}"
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["type"] == "MeshError" and result["value_error"]
    assert str(path) in result["message"]
    import re
    assert re.search(BAD[kind], result["message"]), result["message"]


def test_collada_unit_is_applied_by_the_reader(tmp_path):
    # A DAE file declaring <unit meter="0.001"/> is converted to metres by assimp itself
    # (5.2 and 5.4 alike), so no units= is needed; the up axis is ignored (file axes kept).
    src = YCB / "048_hammer.stl"
    ref = load_object(src, samples=0)
    mesh = trimesh.load(src, force="mesh")
    mesh.apply_scale(1000.0)
    plain = tmp_path / "plain.dae"
    mesh.export(plain)
    text = plain.read_text()
    assert "<up_axis>Y_UP</up_axis>" in text
    declared = tmp_path / "declared.dae"
    declared.write_text(text.replace(
        "<up_axis>Y_UP</up_axis>", '<unit meter="0.001" name="millimetre"/><up_axis>Z_UP</up_axis>'))
    obj = load_object(declared, samples=0)
    assert obj.warnings == ()
    assert obj.volume == pytest.approx(ref.volume, rel=1e-6)
    assert np.abs(obj.frame_origin - ref.frame_origin).max() <= 1e-6 * ref.radius


def _write_3mf(path, mesh):
    """A minimal 3MF package (zip of XML) written by hand: trimesh needs networkx for it."""
    import zipfile

    verts = "".join(f'<vertex x="{float(x)!r}" y="{float(y)!r}" z="{float(z)!r}"/>'
                    for x, y, z in mesh.vertices)
    tris = "".join(f'<triangle v1="{a}" v2="{b}" v3="{c}"/>' for a, b, c in mesh.faces)
    model = ('<?xml version="1.0" encoding="UTF-8"?>\n<model unit="millimeter" xml:lang="en-US" '
             'xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02"><resources>'
             f'<object id="1" type="model"><mesh><vertices>{verts}</vertices><triangles>{tris}'
             '</triangles></mesh></object></resources><build><item objectid="1"/></build></model>')
    types = ('<?xml version="1.0" encoding="UTF-8"?>\n<Types xmlns="http://schemas.openxmlformats.org'
             '/package/2006/content-types"><Default Extension="rels" ContentType="application/'
             'vnd.openxmlformats-package.relationships+xml"/><Default Extension="model" ContentType'
             '="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>')
    rels = ('<?xml version="1.0" encoding="UTF-8"?>\n<Relationships xmlns="http://schemas.'
            'openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/3dmodel.'
            'model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"'
            '/></Relationships>')
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("[Content_Types].xml", types)
        z.writestr("_rels/.rels", rels)
        z.writestr("3D/3dmodel.model", model)


def test_3mf(tmp_path):
    box = trimesh.creation.box(extents=(40.0, 30.0, 20.0))  # millimetres
    box.apply_translation((5.0, 6.0, 7.0))
    path = tmp_path / "box.3mf"
    _write_3mf(path, box)
    obj = load_object(path, units="mm", samples=10)
    assert obj.is_closed and obj.warnings == ()
    assert obj.volume == pytest.approx(0.04 * 0.03 * 0.02, rel=1e-9)
    np.testing.assert_allclose(obj.frame_origin, [0.005, 0.006, 0.007], atol=1e-12)
    # Inertia of a 40 x 30 x 20 mm box at the default density.
    m = 1000.0 * 0.04 * 0.03 * 0.02
    np.testing.assert_allclose(np.diag(obj.inertia),
                               m / 12 * np.array([0.03**2 + 0.02**2, 0.04**2 + 0.02**2,
                                                  0.04**2 + 0.03**2]), rtol=1e-9)


@pytest.mark.parametrize("encoding", ["ascii_stl", "ascii_ply"])
def test_ascii_variants(tmp_path, encoding):
    src = YCB / "043_phillips_screwdriver.stl"
    ref = load_object(src, samples=0)
    mesh = trimesh.load(src, force="mesh")
    if encoding == "ascii_stl":
        out = tmp_path / "s.stl"
        mesh.export(out, file_type="stl_ascii")
    else:
        out = tmp_path / "s.ply"
        mesh.export(out, encoding="ascii")
    assert out.read_bytes()[:5] in (b"solid", b"ply\nf")
    obj = load_object(out, samples=0)
    assert obj.is_closed and len(obj.faces) == 16384
    assert obj.volume == pytest.approx(ref.volume, rel=1e-6)


def test_concurrent_loads_from_threads():
    # Readers run in forked children while other threads hold the GIL released: the results
    # must be the same as sequential ones.
    from concurrent.futures import ThreadPoolExecutor

    # The textured OBJ (assimp's OBJ importer, a missing material library) and the STLs.
    paths = [YCB / "044_flat_screwdriver.obj"] + [YCB / f"{stem}.stl" for stem in STEMS] * 2
    ref = {p: load_object(p, samples=50).samples.points for p in set(paths)}
    with ThreadPoolExecutor(max_workers=4) as pool:
        got = list(pool.map(lambda p: (p, load_object(p, samples=50)), paths))
    for p, obj in got:
        assert obj.is_closed
        np.testing.assert_array_equal(obj.samples.points, ref[p])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rigid_motion_moves_mass_properties_with_it(seed):
    # Volume and radius are invariant, the centre moves with the mesh, the inertia rotates
    # (R I R^T) and the object-frame samples rotate: no hidden frame or axis assumption.
    src = trimesh.load(YCB / "044_flat_screwdriver.stl", force="mesh")
    base = load_object(src, samples=200, seed=4)
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R = q * np.sign(np.linalg.det(q))  # a proper rotation
    t = rng.normal(size=3)
    moved = load_object(trimesh.Trimesh(src.vertices @ R.T + t, src.faces, process=False),
                        samples=200, seed=4)
    assert moved.volume == pytest.approx(base.volume, rel=1e-9)
    assert moved.radius == pytest.approx(base.radius, rel=1e-9)
    np.testing.assert_allclose(moved.frame_origin, R @ base.frame_origin + t, atol=1e-9)
    np.testing.assert_allclose(moved.inertia, R @ base.inertia @ R.T,
                               atol=1e-9 * np.abs(base.inertia).max())
    # Same seed, same faces: the samples are the rotated samples (up to rounding).
    np.testing.assert_array_equal(moved.samples.faces, base.samples.faces)
    np.testing.assert_allclose(moved.samples.points, base.samples.points @ R.T, atol=1e-9)
    np.testing.assert_allclose(moved.samples.normals, base.samples.normals @ R.T, atol=1e-9)


def test_mirroring_node_transform_keeps_outward_winding(tmp_path):
    box = trimesh.creation.box(extents=(0.1, 0.05, 0.02))
    scene = trimesh.Scene()
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    mirror[:3, 3] = (0.3, 0.0, 0.0)
    scene.add_geometry(box, transform=mirror)
    out = tmp_path / "mirrored.glb"
    scene.export(out)
    obj = load_object(out, samples=0)
    # The reader undoes the winding flip of the reflection itself: nothing to repair.
    assert obj.is_closed and obj.warnings == ()
    assert obj.volume == pytest.approx(0.1 * 0.05 * 0.02, rel=1e-6)
    np.testing.assert_allclose(obj.frame_origin, [0.3, 0.0, 0.0], atol=1e-7)
