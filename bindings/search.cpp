#include "bindings.hpp"

namespace grasp_tool::bindings {
void bind_search(pybind11::module_& /*m*/) {}
}  // namespace grasp_tool::bindings
