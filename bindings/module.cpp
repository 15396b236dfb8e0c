// The extension module grasp_tool._core. C++ exceptions at the API boundary derive from
// std::exception; pybind11 maps std::invalid_argument to ValueError, and topic files
// register their own exception types (for example MeshError in mesh.cpp).
#include "bindings.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "grasp-tool C++ core";
  m.attr("__version__") = GRASP_TOOL_VERSION;
  namespace b = grasp_tool::bindings;
  b::bind_hull(m);
  b::bind_wrench_space(m);
  b::bind_jacobians(m);
  b::bind_mesh(m);
  b::bind_search(m);
  b::bind_assist(m);
  b::bind_contact_regions(m);
  b::bind_refine(m);
}
