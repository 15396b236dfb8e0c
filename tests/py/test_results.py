"""result.json: the shipped schema, the document builder, atomic writes and the output folder guard."""
import json
import math
import os
from pathlib import Path
from types import SimpleNamespace

import jsonschema
import numpy as np
import pytest

from grasp_tool import results as R

REPO = Path(__file__).resolve().parents[2]


def sample_document(found=True):
    """A document built the way the command builds it, from API-shaped objects."""
    obj = SimpleNamespace(vertices=np.zeros((8, 3)), faces=np.zeros((12, 3), int),
                          center_of_mass=np.array([0.0, 0.0, 0.0]), radius=0.05, is_closed=True,
                          warnings=[], samples=SimpleNamespace(points=np.zeros((100, 3))))
    points = np.array([[0.05, 0.0, 0.0], [-0.025, 0.04, 0.0], [-0.025, -0.04, 0.0]])
    normals = -points / np.linalg.norm(points, axis=1, keepdims=True)
    ggl = SimpleNamespace(indices=np.array([[1, 2, 3], [4, 5, 6]]), quality=np.array([0.2, 0.1]))
    entry = {
        "grasp": "power", "mu": 0.5, "found": found,
        "quality": R.quality("power", 0.2 if found else None, found),
        "contacts": R.contacts(points, normals, np.ones(3), [1, 2, 3]) if found else [],
        "jacobian": {"singular_values": [1.7, 1.7, 1.7, 0.1, 0.1, 0.05], "min_singular_value": 0.05,
                     "volume": 0.01, "isotropy": 0.03} if found else None,
        "ggl": R.ggl_rows(ggl, top=10),
        "stats": R.stats(SimpleNamespace(evaluations=500, force_closure=40, seconds=0.1)),
        "history": [0.1, 0.2],
        "visuals": {"images": [], "glb": None},
    }
    params = {"contacts": 3, "mu": [0.5], "grasp": ["power"], "strategy": "default", "seed": 0,
              "budget": {"evaluations": 500}, "threads": None, "gws": "L1", "samples": 100,
              "constraints": {"max_aperture": None}}
    return R.document(object_=R.object_entry(obj, name="cube"), parameters=params, results=[entry],
                      files={"result": "result.json", "report": None, "viewer": None}, version="0.1.0")


def test_schema_is_shipped_in_the_package_and_valid():
    schema = R.load_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["$id"] == R.SCHEMA_ID
    source = json.loads((REPO / f"python/grasp_tool/schema/result-{R.SCHEMA_VERSION}.json").read_text())
    assert schema == source  # the installed copy is the one in the repository
    old = R.load_schema(1)  # still shipped: version 1 files are read
    jsonschema.Draft202012Validator.check_schema(old)
    assert old["$id"] == "urn:grasp-tool:result-1"


@pytest.mark.parametrize("found", [True, False])
def test_document_validates(found):
    doc = sample_document(found)
    R.validate(doc)
    assert json.loads(R.to_json(doc)) == doc
    assert doc["schema"] == R.SCHEMA_ID and doc["schema_version"] == 2


@pytest.mark.parametrize("mutate", [
    lambda d: d.update(schema_version=1),  # a version 2 document that claims version 1
    lambda d: d["object"].pop("sha256"),
    lambda d: d["results"][0].update(contacts=[]),  # found but no contacts
    lambda d: d["results"][0]["quality"].update(force_closure=False),  # found but not FC
    lambda d: d["results"][0].update(grasp="pinch"),
    lambda d: d["results"][0]["contacts"][0].update(position=[0.0, 1.0]),
    lambda d: d["parameters"].update(mu=[-0.1]),
    lambda d: d["results"].clear(),
])
def test_schema_rejects_broken_documents(mutate):
    doc = sample_document()
    mutate(doc)
    with pytest.raises(jsonschema.ValidationError):
        R.validate(doc)


def test_numbers_are_json_numbers():
    assert R.number(np.float32(0.5)) == 0.5 and type(R.number(np.float64(1))) is float
    assert R.number(math.inf) is None and R.number(float("nan")) is None
    assert R.vector(np.array([1, 2, 3])) == [1.0, 2.0, 3.0]
    with pytest.raises(ValueError):  # NaN never reaches the file
        R.to_json({"x": float("nan")})


def test_contacts_forces_from_magnitudes_or_vectors():
    n = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    rows = R.contacts(np.zeros((2, 3)), n, np.array([2.0, 3.0]))
    assert [r["force"] for r in rows] == [[0.0, 0.0, 2.0], [3.0, 0.0, 0.0]]
    rows = R.contacts(np.zeros((2, 3)), n, np.array([[0.1, 0.0, 1.0], [1.0, 0.2, 0.0]]))
    assert rows[1]["force"] == [1.0, 0.2, 0.0] and "index" not in rows[0]


def test_ggl_rows_keep_order_and_top():
    ggl = SimpleNamespace(indices=np.arange(12).reshape(4, 3), quality=np.array([4.0, 3.0, 2.0, 1.0]))
    rows = R.ggl_rows(ggl, top=2)
    assert rows == [{"indices": [0, 1, 2], "quality": 4.0}, {"indices": [3, 4, 5], "quality": 3.0}]
    empty = SimpleNamespace(indices=np.zeros((0, 3), int), quality=np.zeros(0))  # nothing qualified
    assert R.ggl_rows(empty, top=10) == [] and R.ggl_rows(None, top=10) == []


def test_object_entry_hashes_the_file(tmp_path):
    f = tmp_path / "m.stl"
    f.write_bytes(b"solid x\nendsolid x\n")
    obj = SimpleNamespace(vertices=np.zeros((3, 3)), faces=np.zeros((1, 3), int),
                          center_of_mass=np.zeros(3), radius=1.0, warnings=["open boundary"])
    e = R.object_entry(obj, name="m", file=f, scale=0.001, units=None)
    import hashlib

    assert e["sha256"] == hashlib.sha256(f.read_bytes()).hexdigest()
    assert e["builtin"] is False and e["warnings"] == ["open boundary"]


def test_atomic_write_creates_folders_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "a" / "b" / "x.json"
    R.write_text_atomic(target, "one")
    assert target.read_text() == "one"
    R.write_text_atomic(target, "two")
    assert target.read_text() == "two"
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.json"]
    assert target.stat().st_mode & 0o044  # readable by others (not mkstemp's 0600)
    with pytest.raises(R.OutputExistsError):
        R.write_text_atomic(target, "three", overwrite=False)
    assert target.read_text() == "two"


def test_failed_atomic_write_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "x.json"
    target.write_text("old")

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        R.write_text_atomic(target, "new")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.json"]


def test_check_output_refuses_to_overwrite_without_force(tmp_path):
    out = tmp_path / "out"
    names = ["result.json", "images/a.png"]
    assert R.check_output(out, names, force=False) == out
    assert not out.exists()  # a check writes nothing
    (out / "images").mkdir(parents=True)
    (out / "images" / "a.png").write_bytes(b"png")
    before = (out / "images" / "a.png").stat().st_mtime_ns
    with pytest.raises(R.OutputExistsError, match="images/a.png"):
        R.check_output(out, names, force=False)
    assert (out / "images" / "a.png").read_bytes() == b"png"
    assert (out / "images" / "a.png").stat().st_mtime_ns == before
    R.check_output(out, names, force=True)
    # Unrelated files in the folder are no clash.
    R.check_output(out, ["result.json"], force=False)


def test_check_output_rejects_a_file_as_folder(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(NotADirectoryError, match="is a file"):
        R.check_output(f, ["result.json"], force=True)
    with pytest.raises(NotADirectoryError):
        R.check_output(f / "sub", ["result.json"], force=True)
