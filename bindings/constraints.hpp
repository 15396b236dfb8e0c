#pragma once
// The excluded samples of a search as Python passes them (boxes and an optional boolean mask),
// shared by the search, refinement and contact-region bindings, and the quality dict of their
// results.
#include "grasp_tool/search.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace grasp_tool::bindings {

using ExcludeBoxes = std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>;
using AllowedMask = std::optional<pybind11::array_t<bool, pybind11::array::c_style | pybind11::array::forcecast>>;

/// Constraints with the excluded boxes and the mask (1-D, K entries; checked by SearchProblem).
inline GraspConstraints exclusion_constraints(const ExcludeBoxes& boxes, const AllowedMask& allowed) {
  GraspConstraints c;
  for (const auto& b : boxes) c.exclude.emplace_back(b.first, b.second);
  if (allowed) {
    if (allowed->ndim() != 1)
      throw std::invalid_argument("allowed: expected a 1-D boolean mask, got " +
                                  std::to_string(allowed->ndim()) + " dimensions");
    c.allowed.assign(allowed->data(), allowed->data() + allowed->shape(0));
  }
  return c;
}

/// The search's constraints as Python passes them: boxes, mask, aperture (m), spacing (m).
inline GraspConstraints search_constraints(const ExcludeBoxes& boxes, const AllowedMask& allowed,
                                           double max_aperture, double min_spacing) {
  GraspConstraints c = exclusion_constraints(boxes, allowed);
  c.max_aperture = max_aperture;
  c.min_spacing = min_spacing;
  return c;
}

/// The measures of a grasp evaluation as a dict (search and refinement results).
inline pybind11::dict quality_dict(const GraspQuality& q) {
  pybind11::dict d;
  d["force_closure"] = q.force_closure;
  d["external_ok"] = q.external_ok;
  d["epsilon"] = q.epsilon;
  d["precision"] = q.precision;
  d["rank"] = q.rank;
  d["weakest_direction"] = Eigen::VectorXd(q.weakest_direction);
  return d;
}

}  // namespace grasp_tool::bindings
