// Python bindings of jacobians.hpp: grasp matrix, hand Jacobians, ellipsoids.
#include "bindings.hpp"

#include "grasp_tool/jacobians.hpp"

#include <pybind11/eigen.h>
#include <pybind11/stl.h>

namespace py = pybind11;

namespace grasp_tool::bindings {
void bind_jacobians(py::module_& m) {
  m.def("grasp_matrix", &grasp_tool::grasp_matrix, py::arg("positions"), py::arg("center"),
        py::arg("torque_scale"),
        "Grasp matrix G (6 x 3n) of 3 x n contact positions; torque rows divided by rho.");
  m.def("point_finger_jacobian", &grasp_tool::point_finger_jacobian, py::arg("num_contacts"));
  m.def("revolute_finger_jacobian", &grasp_tool::revolute_finger_jacobian, py::arg("joint_axes"),
        py::arg("joint_positions"), py::arg("contact"),
        "3 x q Jacobian of a fingertip on a chain of revolute joints (3 x q axes and points).");
  m.def("hand_jacobian", &grasp_tool::hand_jacobian, py::arg("finger_jacobians"),
        "Block-diagonal hand Jacobian (3n x sum q_i) of per-finger 3 x q_i Jacobians.");
  m.def("hand_object_jacobian", &grasp_tool::hand_object_jacobian, py::arg("G"), py::arg("J_h"),
        "H = G pinv(J_h^T) (6 x q).");
  py::class_<Ellipsoids>(m, "Ellipsoids")
      .def_readonly("singular_values", &Ellipsoids::singular_values)
      .def_readonly("axes", &Ellipsoids::axes)
      .def_readonly("wrench_semi_axes", &Ellipsoids::wrench_semi_axes)
      .def_readonly("velocity_semi_axes", &Ellipsoids::velocity_semi_axes)
      .def_readonly("rank", &Ellipsoids::rank)
      .def_readonly("min_singular_value", &Ellipsoids::min_singular_value)
      .def_readonly("wrench_volume", &Ellipsoids::wrench_volume)
      .def_readonly("isotropy", &Ellipsoids::isotropy);
  m.def("ellipsoids", &grasp_tool::ellipsoids, py::arg("H"), py::arg("power") = 1.0,
        "Wrench and velocity ellipsoids of H (6 x q) for |tau|^2 <= power.");
}
}  // namespace grasp_tool::bindings
