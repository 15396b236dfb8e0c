"""Built-in objects: usable by name, closed and watertight (checked by trimesh), with mass
properties matching trimesh's."""
import numpy as np
import pytest
import trimesh

import grasp_tool
from grasp_tool import builtin_objects, load_object


def test_names():
    assert builtin_objects() == ["screwdriver", "hammer", "tweezers"]


@pytest.mark.parametrize("name", ["screwdriver", "hammer", "tweezers"])
def test_builtin_is_a_closed_solid(name):
    obj = load_object(name, samples=500)
    assert obj.name == name and obj.source is None and obj.warnings == ()
    assert obj.is_closed
    ref = trimesh.Trimesh(obj.vertices, obj.faces, process=False)
    assert ref.is_watertight and ref.is_winding_consistent and ref.volume > 0
    ref.density = obj.density
    assert obj.volume == pytest.approx(ref.volume, rel=1e-9)
    assert np.abs(ref.center_mass).max() < 1e-9 * obj.radius  # object frame
    np.testing.assert_allclose(obj.inertia, ref.moment_inertia,
                               atol=1e-9 * np.abs(ref.moment_inertia).max())
    inside = ref.contains(obj.samples.points + 1e-5 * obj.samples.normals)
    assert inside.all()
    assert len(obj.sha256) == 64


def test_dimensions_and_default_masses():
    ext = {n: np.ptp(load_object(n, samples=0).vertices, axis=0) for n in builtin_objects()}
    np.testing.assert_allclose(ext["screwdriver"], [0.030, 0.030, 0.200], atol=2e-4)
    np.testing.assert_allclose(ext["hammer"], [0.110, 0.322, 0.025], atol=1e-12)
    np.testing.assert_allclose(ext["tweezers"], [0.016, 0.120, 0.0012], atol=1e-12)
    info = {b["name"]: b for b in grasp_tool.objects.builtin_object_info()}
    for n in builtin_objects():
        assert load_object(n, samples=0).mass == pytest.approx(info[n]["mass"])
        assert "mm" in info[n]["description"]


def test_overrides_and_name_handling():
    heavy = load_object("Hammer", mass=1.2, samples=0)
    assert heavy.name == "hammer" and heavy.mass == 1.2
    steel = load_object("tweezers", density=7900.0, samples=0)
    assert steel.mass == pytest.approx(7900.0 * steel.volume)
    with pytest.raises(ValueError, match="metres"):
        load_object("hammer", units="mm")
    with pytest.raises(grasp_tool.MeshError, match="no such file"):
        load_object("spanner")
