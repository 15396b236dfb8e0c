#include "bindings.hpp"

namespace grasp_tool::bindings {
void bind_jacobians(pybind11::module_& /*m*/) {}
}  // namespace grasp_tool::bindings
