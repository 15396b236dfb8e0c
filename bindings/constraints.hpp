#pragma once
// The excluded samples of a search as Python passes them (boxes and an optional boolean mask),
// shared by the search and the contact-region bindings.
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

}  // namespace grasp_tool::bindings
