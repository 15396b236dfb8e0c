// Python bindings of assist.hpp: the session, with frames in and out as numpy arrays in the
// row-per-finger layout ((n, 3) points, (n,) or (n, 3) forces). Input the C++ API cannot
// take (not numbers, wrong dimensions, a pose that is not 7 numbers) becomes a rejected
// frame with an error, like every other bad frame: update() never raises.
// python/grasp_tool/assist.py wraps the dict update() returns in AssistFrame objects.
#include "bindings.hpp"

#include "grasp_tool/assist.hpp"
#include "grasp_tool/surface_index.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <limits>
#include <optional>
#include <string>

namespace py = pybind11;

namespace grasp_tool::bindings {
namespace {

using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;

py::array_t<double> rows3(const Eigen::Matrix3Xd& m) {  // 3 x n -> (n, 3)
  py::array_t<double> a({static_cast<py::ssize_t>(m.cols()), static_cast<py::ssize_t>(3)});
  std::copy_n(m.data(), m.size(), a.mutable_data());
  return a;
}

template <class Get>
py::array_t<double> per_finger3(const AssistFrame& f, Get get) {
  const py::ssize_t n = static_cast<py::ssize_t>(f.suggestions.size());
  py::array_t<double> a({n, static_cast<py::ssize_t>(3)});
  double* d = a.mutable_data();
  for (py::ssize_t i = 0; i < n; ++i) {
    const Eigen::Vector3d v = get(f.suggestions[static_cast<std::size_t>(i)]);
    d[3 * i] = v[0], d[3 * i + 1] = v[1], d[3 * i + 2] = v[2];
  }
  return a;
}

template <class T, class Get>
py::array_t<T> per_finger(const AssistFrame& f, Get get) {
  py::array_t<T> a(static_cast<py::ssize_t>(f.suggestions.size()));
  T* d = a.mutable_data();
  for (std::size_t i = 0; i < f.suggestions.size(); ++i) d[i] = static_cast<T>(get(f.suggestions[i]));
  return a;
}

py::array_t<bool> flags(const std::vector<char>& v) {
  py::array_t<bool> a(static_cast<py::ssize_t>(v.size()));
  for (std::size_t i = 0; i < v.size(); ++i) a.mutable_data()[i] = v[i] != 0;
  return a;
}

py::dict frame_dict(const AssistFrame& f) {
  py::dict d;
  d["error"] = f.error;
  d["reason"] = f.reason;
  d["t"] = f.t;
  d["fingers"] = f.fingers;
  d["contacts"] = f.contacts;
  d["force_closure"] = f.force_closure;
  d["external_ok"] = f.external_ok;
  d["epsilon"] = f.epsilon;
  d["precision"] = f.precision;
  d["quality"] = f.quality;
  d["value"] = f.value;
  d["weakest_direction"] = Eigen::VectorXd(f.weakest_direction);
  d["placement_force_closure"] = f.placement_force_closure;
  d["placement_external_ok"] = f.placement_external_ok;
  d["placement_epsilon"] = f.placement_epsilon;
  d["placement_precision"] = f.placement_precision;
  d["placement_quality"] = f.placement_quality;
  d["placement_value"] = f.placement_value;
  d["placement_weakest_direction"] = Eigen::VectorXd(f.placement_weakest_direction);
  d["target_quality"] = f.target_quality;
  d["in_contact"] = flags(f.in_contact);
  d["slipping"] = flags(f.slipping);
  d["distance"] = Eigen::VectorXd(f.distance);
  d["points"] = rows3(f.points);
  d["normals"] = rows3(f.normals);
  d["normal_forces"] = Eigen::VectorXd(f.normal_forces);
  d["target_index"] = per_finger<int>(f, [](const FingerSuggestion& s) { return s.target_index; });
  d["displacement"] = per_finger3(f, [](const FingerSuggestion& s) { return s.displacement; });
  d["surface_displacement"] = per_finger3(f, [](const FingerSuggestion& s) { return s.surface_displacement; });
  d["direction"] = per_finger3(f, [](const FingerSuggestion& s) { return s.direction; });
  d["step"] = per_finger<double>(f, [](const FingerSuggestion& s) { return s.step; });
  d["predicted_gain"] = per_finger<double>(f, [](const FingerSuggestion& s) { return s.predicted_gain; });
  d["checked_gain"] = per_finger<double>(f, [](const FingerSuggestion& s) { return s.checked_gain; });
  d["force_change"] = per_finger<double>(f, [](const FingerSuggestion& s) { return s.force_change; });
  d["force_gain"] = per_finger<double>(f, [](const FingerSuggestion& s) { return s.force_gain; });
  return d;
}

std::string shape_of(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t k = 0; k < a.ndim(); ++k) s += (k ? ", " : "") + std::to_string(a.shape(k));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

py::dict update(AssistSession& s, const py::object& points, const py::object& forces,
                const py::object& pose, const py::object& t_obj) {
  double t = std::numeric_limits<double>::quiet_NaN();
  if (!t_obj.is_none()) {
    try {
      t = t_obj.cast<double>();
    } catch (const py::cast_error&) {
      return frame_dict(s.reject_frame("t: expected a number or None"));
    }
  }
  const int n = s.fingers();
  auto as_doubles = [](const py::object& o) -> std::optional<Doubles> {
    Doubles a = Doubles::ensure(o);  // null (error cleared) when o is not numbers
    if (!a) return std::nullopt;
    return a;
  };
  const auto P = as_doubles(points);
  if (!P) {
    return frame_dict(s.reject_frame("points: expected an (n, 3) array of numbers (m)", t));
  }
  const auto F = as_doubles(forces);
  if (!F) {
    return frame_dict(s.reject_frame("forces: expected an (n,) or (n, 3) array of numbers (N)", t));
  }
  if (P->ndim() != 2 || P->shape(1) != 3) {
    const std::string msg = "points: expected " + std::to_string(n) + " x 3 (fingers x xyz, m), got shape " + shape_of(*P);
    return frame_dict(s.reject_frame(msg.c_str(), t));
  }
  const bool vectors = F->ndim() == 2 && F->shape(1) == 3;
  const bool scalars = F->ndim() == 1 || (F->ndim() == 2 && F->shape(1) == 1);
  if (!vectors && !scalars) {
    const std::string msg = "forces: expected " + std::to_string(n) + " normal forces (n,) or force vectors (n, 3), got shape " + shape_of(*F);
    return frame_dict(s.reject_frame(msg.c_str(), t));
  }
  std::optional<AssistPose> ps;
  if (!pose.is_none()) {
    const auto q = as_doubles(pose);
    if (!q || q->size() != 7) {
      return frame_dict(s.reject_frame("pose: expected 7 numbers (x, y, z, qx, qy, qz, qw) or None", t));
    }
    ps = AssistPose{};
    ps->position = Eigen::Map<const Eigen::Vector3d>(q->data());
    ps->quaternion = Eigen::Map<const Eigen::Vector4d>(q->data() + 3);
  }
  const Eigen::Map<const Eigen::MatrixXd> pm(P->data(), 3, P->shape(0));
  const Eigen::Map<const Eigen::MatrixXd> fm(F->data(), vectors ? 3 : 1, F->shape(0));
  const AssistFrame* f = nullptr;
  {
    py::gil_scoped_release release;
    f = &s.update(pm, fm, ps ? &*ps : nullptr, t);
  }
  return frame_dict(*f);
}

}  // namespace

void bind_assist(py::module_& m) {
  py::class_<AssistSession>(m, "AssistSession",
                            "Live assistance session (assist.hpp); python/grasp_tool/assist.py wraps it.")
      .def(py::init([](const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& vertices,
                       const Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>& faces,
                       const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>& target,
                       const std::string& grasp, double mu, int cone_edges, double f_max,
                       double torque_scale, const std::optional<Eigen::VectorXd>& external_wrench,
                       double contact_tolerance, double step, int fingers,
                       const Eigen::Vector3d& frame_origin) {
             if (grasp != "power" && grasp != "precision")
               throw std::invalid_argument("grasp: expected 'power' or 'precision', got '" + grasp + "'");
             Mesh mesh;
             mesh.V = vertices.transpose();
             mesh.F = faces.transpose();
             AssistOptions o;
             o.grasp = grasp == "power" ? QualityType::Power : QualityType::Precision;
             o.mu = mu;
             o.cone_edges = cone_edges;
             o.f_max = f_max;
             o.torque_scale = torque_scale;
             if (external_wrench) {
               if (external_wrench->size() != 6)
                 throw std::invalid_argument("external_wrench: expected 6 numbers, got " +
                                             std::to_string(external_wrench->size()));
               o.has_external_wrench = true;
               o.external_wrench = *external_wrench;
             }
             o.contact_tolerance = contact_tolerance;
             o.step = step;
             o.fingers = fingers;
             o.frame_origin = frame_origin;
             const Eigen::Matrix3Xd tt = target.transpose();
             return new AssistSession(mesh, tt, o);
           }),
           py::arg("vertices"), py::arg("faces"), py::arg("target"), py::arg("grasp") = "power",
           py::arg("mu") = 0.5, py::arg("cone_edges") = 8, py::arg("f_max") = 1.0,
           py::arg("torque_scale") = 0.0, py::arg("external_wrench") = py::none(),
           py::arg("contact_tolerance") = 0.003, py::arg("step") = 0.002, py::arg("fingers") = 0,
           py::arg("frame_origin") = Eigen::Vector3d::Zero())
      .def("update", &update, py::arg("points"), py::arg("forces"), py::arg("pose") = py::none(),
           py::arg("t") = py::none(), "One frame; returns a dict of the frame's fields (never raises).")
      .def("set_pose",
           [](AssistSession& s, const std::optional<Eigen::VectorXd>& pose) {
             if (!pose) return s.set_pose(nullptr);
             if (pose->size() != 7)
               throw std::invalid_argument("pose: expected 7 numbers (x, y, z, qx, qy, qz, qw), got " +
                                           std::to_string(pose->size()));
             AssistPose p;
             p.position = pose->head<3>();
             p.quaternion = pose->tail<4>();
             s.set_pose(&p);
           },
           py::arg("pose"))
      .def("nearest",
           [](const AssistSession& s, const Eigen::Vector3d& q) {
             if (!q.allFinite()) throw std::invalid_argument("point: expected finite coordinates");
             const SurfacePoint p = s.surface().nearest(q);
             return py::make_tuple(Eigen::VectorXd(p.point), Eigen::VectorXd(p.normal), p.face, p.distance);
           },
           py::arg("point"), "Nearest point of the mesh: (point, inward normal, face, distance).")
      .def_property_readonly("fingers", &AssistSession::fingers)
      .def_property_readonly("target_points", [](const AssistSession& s) { return rows3(s.target_points()); })
      .def_property_readonly("target_normals", [](const AssistSession& s) { return rows3(s.target_normals()); })
      .def_property_readonly("target_quality", &AssistSession::target_quality)
      .def_property_readonly("torque_scale", [](const AssistSession& s) { return s.wrench_options().torque_scale; })
      .def_property_readonly("min_contacts", &AssistSession::min_contacts);
}

}  // namespace grasp_tool::bindings
