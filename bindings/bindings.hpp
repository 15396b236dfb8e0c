#pragma once
// One bindings file per topic; module.cpp calls each of these once.
#include <pybind11/pybind11.h>

namespace grasp_tool::bindings {
void bind_hull(pybind11::module_& m);
void bind_wrench_space(pybind11::module_& m);
void bind_jacobians(pybind11::module_& m);
void bind_mesh(pybind11::module_& m);
void bind_search(pybind11::module_& m);
void bind_assist(pybind11::module_& m);
void bind_contact_regions(pybind11::module_& m);
void bind_refine(pybind11::module_& m);
}  // namespace grasp_tool::bindings
