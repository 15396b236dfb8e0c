// Python bindings of refine.hpp (and the SurfaceIndex it projects with): the refinement of
// a search's best grasps on the mesh, run with the GIL released. python/grasp_tool/search.py
// (optimize(refine=True)) calls refine_grasps with the GGL's top rows.
#include "bindings.hpp"
#include "constraints.hpp"

#include "grasp_tool/refine.hpp"
#include "grasp_tool/surface_index.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace grasp_tool::bindings {
namespace {

using RowPoints = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowFaces = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Array3 = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::unique_ptr<SurfaceIndex> make_index(const RowPoints& vertices, const RowFaces& faces) {
  Mesh mesh;
  mesh.V = vertices.transpose();
  mesh.F = faces.transpose();
  return std::make_unique<SurfaceIndex>(mesh);
}

py::dict nearest(const SurfaceIndex& index, const RowPoints& points) {
  const Eigen::Index k = points.rows();
  if (!points.allFinite()) throw std::invalid_argument("points: expected finite coordinates, got a NaN or Inf");
  RowPoints p(k, 3), n(k, 3);
  Eigen::VectorXi f(k);
  Eigen::VectorXd d(k);
  {
    py::gil_scoped_release release;
    for (Eigen::Index i = 0; i < k; ++i) {
      const SurfacePoint sp = index.nearest(points.row(i).transpose());
      p.row(i) = sp.point.transpose();
      n.row(i) = sp.normal.transpose();
      f[i] = sp.face;
      d[i] = sp.distance;
    }
  }
  py::dict out;
  out["points"] = p;
  out["normals"] = n;
  out["faces"] = f;
  out["distance"] = d;
  return out;
}

/// (R, n, 3) array -> R matrices 3 x n.
std::vector<Eigen::Matrix3Xd> grasps_of(const Array3& a, const char* name) {
  if (a.ndim() != 3 || a.shape(2) != 3)
    throw std::invalid_argument(std::string(name) + ": expected shape (R, n, 3), got " +
                                std::to_string(a.ndim()) + " dimensions");
  const auto v = a.unchecked<3>();
  std::vector<Eigen::Matrix3Xd> out(static_cast<std::size_t>(a.shape(0)));
  for (py::ssize_t r = 0; r < a.shape(0); ++r) {
    Eigen::Matrix3Xd& m = out[static_cast<std::size_t>(r)];
    m.resize(3, a.shape(1));
    for (py::ssize_t i = 0; i < a.shape(1); ++i)
      for (int k = 0; k < 3; ++k) m(k, i) = v(r, i, k);
  }
  return out;
}

py::list run_refine(const SurfaceIndex& index, const GraspProblem& problem, GraspType type,
                    const Array3& points, const Array3& normals, double max_aperture,
                    double min_spacing, const ExcludeBoxes& exclude_boxes, double object_size,
                    double initial_step, double tolerance, int max_evaluations,
                    bool facet_direction, int threads, int restarts) {
  const GraspConstraints c = search_constraints(exclude_boxes, std::nullopt, max_aperture, min_spacing);
  RefineOptions o;
  o.object_size = object_size;
  o.initial_step = initial_step;
  o.tolerance = tolerance;
  o.max_evaluations = max_evaluations;
  o.facet_direction = facet_direction;
  o.threads = threads;
  o.restarts = restarts;
  const std::vector<Eigen::Matrix3Xd> P = grasps_of(points, "points"), N = grasps_of(normals, "normals");
  std::vector<RefinedGrasp> out;
  {
    py::gil_scoped_release release;
    out = refine_grasps(index, P, N, problem.mu(), problem.options(), type, c, o);
  }
  py::list rows;
  for (const RefinedGrasp& g : out) {
    py::dict d;
    d["points"] = RowPoints(g.points.transpose());
    d["normals"] = RowPoints(g.normals.transpose());
    d["faces"] = g.faces;
    d["quality"] = quality_dict(g.quality);
    d["start_quality"] = quality_dict(g.start_quality);
    d["improved"] = g.improved;
    d["moves"] = g.moves;
    d["evaluations"] = g.evaluations;
    d["final_step"] = g.final_step;
    rows.append(d);
  }
  return rows;
}

}  // namespace

void bind_refine(py::module_& m) {
  py::class_<SurfaceIndex>(m, "SurfaceIndex",
                           "Nearest point of a triangle mesh (surface_index.hpp): vertices (nv, 3) m, "
                           "faces (nf, 3) counter-clockwise seen from outside.")
      .def(py::init(&make_index), py::arg("vertices"), py::arg("faces"))
      .def("nearest", &nearest, py::arg("points"),
           "Nearest surface points of (k, 3) query points: dict of points (k, 3), inward normals "
           "(k, 3; pseudo-normals on edges and vertices), faces (k,), distance (k,).")
      .def_property_readonly("num_faces", &SurfaceIndex::num_faces);
  const RefineOptions d;
  m.def("refine_grasps", &run_refine, py::arg("index"), py::arg("problem"), py::arg("type"),
        py::arg("points"), py::arg("normals"), py::arg("max_aperture"), py::arg("min_spacing"),
        py::arg("exclude_boxes"), py::arg("object_size"), py::arg("initial_step") = d.initial_step,
        py::arg("tolerance") = d.tolerance, py::arg("max_evaluations") = d.max_evaluations,
        py::arg("facet_direction") = d.facet_direction, py::arg("threads") = d.threads,
        py::arg("restarts") = d.restarts,
        "Refines grasps (R, n, 3) on the mesh (refine.hpp); a list of dicts. Use "
        "grasp_tool.optimize(refine=True).");
}

}  // namespace grasp_tool::bindings
