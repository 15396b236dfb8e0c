// Objects: load_object's C++ side (files, arrays, built-ins) and grasp_tool.MeshError.
// Results cross as dicts of numpy arrays (n x 3, C order); python/grasp_tool/objects.py wraps
// them in a GraspObject.
#include "bindings.hpp"

#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/mesh.hpp"
#include "grasp_tool/sampling.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cstring>

namespace py = pybind11;

namespace grasp_tool::bindings {
namespace {

// 3 x n column-major is n x 3 row-major in memory: one copy.
template <typename Scalar, typename Matrix>
py::array_t<Scalar> rows(const Matrix& M) {
  py::array_t<Scalar> a({static_cast<py::ssize_t>(M.cols()), static_cast<py::ssize_t>(3)});
  if (M.size()) std::memcpy(a.mutable_data(), M.data(), sizeof(Scalar) * M.size());
  return a;
}

py::dict to_dict(const GraspObject& o) {
  py::dict d;
  d["name"] = o.name;
  d["vertices"] = rows<double>(o.mesh.V);
  d["faces"] = rows<int>(o.mesh.F);
  d["is_closed"] = o.mass.closed;
  d["volume"] = o.mass.volume;
  d["area"] = o.mass.area;
  d["density"] = o.mass.density;
  d["mass"] = o.mass.mass;
  d["center_of_mass"] = py::array_t<double>(3, o.mass.center_of_mass.data());
  d["frame_origin"] = py::array_t<double>(3, o.frame_origin.data());
  Eigen::Matrix3d I = o.mass.inertia;  // symmetric: storage order does not matter
  d["inertia"] = py::array_t<double>({3, 3}, I.data());
  d["radius"] = o.radius;
  d["sample_points"] = rows<double>(o.samples.points);
  d["sample_normals"] = rows<double>(o.samples.normals);
  d["sample_faces"] = py::array_t<int>(o.samples.faces.size(), o.samples.faces.data());
  d["scale"] = o.scale;
  d["units"] = o.units;
  d["warnings"] = o.report.warnings;
  py::dict r;
  r["welded_vertices"] = o.report.welded_vertices;
  r["degenerate_faces"] = o.report.degenerate_faces;
  r["duplicate_faces"] = o.report.duplicate_faces;
  r["flipped_faces"] = o.report.flipped_faces;
  r["boundary_edges"] = o.report.boundary_edges;
  r["nonmanifold_edges"] = o.report.nonmanifold_edges;
  r["components"] = o.report.components;
  d["report"] = r;
  return d;
}

ObjectOptions object_options(int samples, std::uint64_t seed, double density, double mass,
                             bool even, int threads) {
  ObjectOptions o;
  o.threads = threads;
  o.samples = samples;
  o.seed = seed;
  o.mass.density = density;
  o.mass.mass = mass;
  o.even = even;
  return o;
}

}  // namespace

void bind_mesh(py::module_& m) {
  py::register_exception<MeshError>(m, "MeshError", PyExc_ValueError);

  m.def(
      "_load_object_file",
      [](const std::string& path, std::optional<double> scale, const std::string& units, int samples,
         std::uint64_t seed, double density, double mass, bool even, const std::string& name,
         int threads) {
        GraspObject o;
        {
          py::gil_scoped_release nogil;
          // Checked here too: an explicit scale 0 is an error (LoadOptions' 0 is "not given").
          resolve_units(scale, units, path);
          LoadedMesh lm = load_mesh(path, LoadOptions{scale.value_or(0.0), units});
          o = make_object(std::move(lm.mesh), std::move(lm.report), name,
                          object_options(samples, seed, density, mass, even, threads));
          o.scale = lm.scale;
          o.units = lm.units;
        }
        return to_dict(o);
      },
      py::arg("path"), py::arg("scale"), py::arg("units"), py::arg("samples"), py::arg("seed"),
      py::arg("density"), py::arg("mass"), py::arg("even"), py::arg("name"), py::arg("threads") = 0);

  m.def(
      "_object_from_arrays",
      [](py::array_t<double, py::array::c_style | py::array::forcecast> vertices,
         py::array_t<long long, py::array::c_style | py::array::forcecast> faces,
         std::optional<double> scale,
         const std::string& units, int samples, std::uint64_t seed, double density,
         double mass, bool even, const std::string& name, int threads) {
        if (vertices.ndim() != 2 || vertices.shape(1) != 3)
          throw std::invalid_argument(name + ": vertices must be an (n, 3) array");
        if (faces.ndim() != 2 || faces.shape(1) != 3)
          throw std::invalid_argument(name + ": faces must be an (m, 3) array");
        Mesh mesh;
        mesh.V = Eigen::Map<const Eigen::Matrix3Xd>(vertices.data(), 3, vertices.shape(0));
        mesh.F.resize(3, faces.shape(0));
        const long long* f = faces.data();
        for (py::ssize_t i = 0; i < 3 * faces.shape(0); ++i) {
          if (f[i] < 0 || f[i] >= vertices.shape(0))
            throw MeshError(name + ": face index " + std::to_string(f[i]) + " out of range for " +
                            std::to_string(vertices.shape(0)) + " vertices");
          mesh.F.data()[i] = static_cast<int>(f[i]);
        }
        GraspObject o;
        {
          py::gil_scoped_release nogil;
          const UnitScale unit = resolve_units(scale, units, name);
          const double s = unit.scale;
          if (!mesh.V.allFinite()) throw MeshError(name + ": a vertex has a non-finite coordinate");
          mesh.V *= s;
          MeshReport report = validate_mesh(mesh, name);
          check_size(mesh, s, report.warnings);
          o = make_object(std::move(mesh), std::move(report), name,
                          object_options(samples, seed, density, mass, even, threads));
          o.scale = s;
          o.units = unit.units;
        }
        return to_dict(o);
      },
      py::arg("vertices"), py::arg("faces"), py::arg("scale"), py::arg("units"),
      py::arg("samples"), py::arg("seed"), py::arg("density"), py::arg("mass"), py::arg("even"),
      py::arg("name"), py::arg("threads") = 0);

  m.def(
      "_builtin_object",
      [](const std::string& name, int samples, std::uint64_t seed, double density, double mass,
         bool even, int threads) {
        GraspObject o;
        {
          py::gil_scoped_release nogil;
          o = builtin_object(name, object_options(samples, seed, density, mass, even, threads));
        }
        return to_dict(o);
      },
      py::arg("name"), py::arg("samples"), py::arg("seed"), py::arg("density"), py::arg("mass"),
      py::arg("even"), py::arg("threads") = 0);

  m.def("_builtin_objects", [] {
    py::list out;
    for (const BuiltinInfo& b : builtin_objects()) {
      py::dict d;
      d["name"] = b.name;
      d["description"] = b.description;
      d["mass"] = b.mass;
      out.append(d);
    }
    return out;
  });
}

}  // namespace grasp_tool::bindings
