// Python bindings of the hull: grasp_tool._core._convex_hull, wrapped by grasp_tool.hull.
#include "bindings.hpp"

#include "grasp_tool/hull.hpp"

#include <pybind11/numpy.h>

#include <stdexcept>
#include <string>

namespace grasp_tool::bindings {
namespace py = pybind11;

namespace {

template <class T>
py::array_t<T> to_array(const std::vector<T>& v, py::ssize_t rows, py::ssize_t cols) {
  py::array_t<T> a(cols > 0 ? std::vector<py::ssize_t>{rows, cols} : std::vector<py::ssize_t>{rows});
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::dict hull(const py::array_t<double, py::array::c_style | py::array::forcecast>& points,
              double relative_tolerance, bool neighbors, bool volume) {
  if (points.ndim() != 2)
    throw std::invalid_argument("convex_hull: points must be an (N, d) array, got " +
                                std::to_string(points.ndim()) + " dimension(s)");
  const auto n = points.shape(0), d = points.shape(1);
  // A C-contiguous (N, d) array is the column-major d x N matrix of the C++ API.
  const Eigen::Map<const Eigen::MatrixXd> P(points.data(), d, n);
  HullOptions options;
  options.relative_tolerance = relative_tolerance;
  options.compute_neighbors = neighbors;
  options.compute_volume = volume;
  HullResult r;
  {
    py::gil_scoped_release release;
    // One workspace per OS thread, reused across calls (no allocation after warm-up); Python
    // threads are OS threads, so none is shared while the GIL is released.
    thread_local HullWorkspace ws;
    convex_hull(P, options, ws, r);
  }
  const py::ssize_t F = r.num_facets();
  py::dict out;
  out["dim"] = r.dim;
  out["rank"] = r.rank;
  out["tolerance"] = r.tolerance;
  out["volume"] = r.volume;
  out["vertices"] = to_array(r.vertices, static_cast<py::ssize_t>(r.vertices.size()), 0);
  out["simplices"] = to_array(r.facets, F, d);
  out["normals"] = to_array(r.normals, F, d);
  out["offsets"] = to_array(r.offsets, F, 0);
  out["neighbors"] = to_array(r.neighbors, neighbors ? F : 0, d);
  // affine_basis is d x rank (column-major); give it as (rank, d): one basis vector a row.
  py::array_t<double> basis(std::vector<py::ssize_t>{r.rank, d});
  for (int c = 0; c < r.rank; ++c)
    for (int j = 0; j < d; ++j) basis.mutable_at(c, j) = r.affine_basis(j, c);
  out["affine_basis"] = basis;
  py::array_t<double> origin(d);
  for (int j = 0; j < d; ++j) origin.mutable_at(j) = r.affine_origin(j);
  out["affine_origin"] = origin;
  return out;
}

}  // namespace

void bind_hull(py::module_& m) {
  m.def("_convex_hull", &hull, py::arg("points"), py::arg("relative_tolerance") = 1e-10,
        py::arg("neighbors") = true, py::arg("volume") = true,
        "Convex hull of the rows of an (N, d) float array (d = 2..8); returns a dict of "
        "arrays. Use grasp_tool.convex_hull.");
}

}  // namespace grasp_tool::bindings
