// Python bindings of contact_regions.hpp: one function that builds the SearchProblem (its kNN
// graph and allowed samples) and computes the regions with the GIL released, returning plain
// arrays (python/grasp_tool/regions.py wraps them), and the membership test.
#include "bindings.hpp"
#include "constraints.hpp"

#include "grasp_tool/contact_regions.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <optional>

namespace py = pybind11;

namespace grasp_tool::bindings {
namespace {

py::dict run_regions(const GraspProblem& problem, const std::vector<int>& indices, GraspType type,
                     const ExcludeBoxes& exclude_boxes, const AllowedMask& allowed, int neighbors, double fraction, RegionMethod method, double relative_margin) {
  const GraspConstraints c = exclusion_constraints(exclude_boxes, allowed);
  RegionOptions o;
  o.fraction = fraction;
  o.method = method;
  o.relative_margin = relative_margin;
  ContactRegionsResult r;
  {
    py::gil_scoped_release release;
    const SearchProblem sp(problem, static_cast<int>(indices.size()), type, c, neighbors);
    r = contact_regions(sp, indices, o);
  }
  py::list samples, parents;
  for (const ContactRegion& g : r.regions) {
    samples.append(py::array_t<int>(static_cast<py::ssize_t>(g.samples.size()), g.samples.data()));
    parents.append(py::array_t<int>(static_cast<py::ssize_t>(g.parent.size()), g.parent.data()));
  }
  py::dict out;
  out["samples"] = samples;
  out["parents"] = parents;
  out["epsilon"] = r.quality.epsilon;
  out["precision"] = r.quality.precision;
  out["external_margin"] = r.quality.external_margin;
  out["epsilon_floor"] = r.epsilon_floor;
  out["precision_ceiling"] = r.precision_ceiling;
  out["external_floor"] = r.external_floor;
  out["delta"] = r.delta;
  out["hull_vertices"] = r.hull_vertices;
  out["hull_facets"] = r.hull_facets;
  return out;
}

py::tuple locate(const Eigen::Ref<const Eigen::Matrix3Xd>& points, const std::vector<int>& samples,
                 const Eigen::Vector3d& point, double max_distance) {
  ContactRegion region;
  region.samples = samples;
  const RegionLocation loc = locate_in_region(points, region, point, max_distance);
  return py::make_tuple(loc.inside, loc.nearest, loc.distance);
}

}  // namespace

void bind_contact_regions(py::module_& m) {
  py::enum_<RegionMethod>(m, "RegionMethod")
      .value("Zones", RegionMethod::Zones)
      .value("Hausdorff", RegionMethod::Hausdorff);
  m.def("contact_regions", &run_regions, py::arg("problem"), py::arg("indices"), py::arg("type"),
        py::arg("exclude_boxes"), py::arg("allowed"), py::arg("neighbors"), py::arg("fraction"),
        py::arg("method"), py::arg("relative_margin"),
        "Independent contact regions of a grasp (contact_regions.hpp); returns a dict of arrays. "
        "Use grasp_tool.contact_regions().");
  m.def("locate_in_region", &locate, py::arg("points"), py::arg("samples"), py::arg("point"),
        py::arg("max_distance"),
        "(inside, nearest region sample, distance in m) of a point relative to a region; "
        "points is 3 x K.");
}

}  // namespace grasp_tool::bindings
