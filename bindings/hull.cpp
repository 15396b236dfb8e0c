#include "bindings.hpp"

namespace grasp_tool::bindings {
void bind_hull(pybind11::module_& /*m*/) {}
}  // namespace grasp_tool::bindings
