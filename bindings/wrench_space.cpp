// Python bindings of wrench_space.hpp and quality.hpp: options, problems, evaluation.
#include "bindings.hpp"

#include <limits>

#include "grasp_tool/quality.hpp"
#include "grasp_tool/wrench_space.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

namespace py = pybind11;

namespace grasp_tool::bindings {
namespace {

py::dict stats_dict(const FastPathStats& s) {
  py::dict d;
  d["evaluated"] = s.evaluated;
  d["degenerate"] = s.degenerate;
  d["rejected_force"] = s.rejected_force;
  d["rejected_torque"] = s.rejected_torque;
  d["rejected_exact"] = s.rejected_exact;
  d["nearest_facet"] = s.nearest_facet;
  d["full_hull"] = s.full_hull;
  d["force_closure"] = s.force_closure;
  return d;
}

// Batch evaluation returning numpy arrays (the GIL is released while C++ runs).
py::dict evaluate_grasps_arrays(const GraspProblem& problem,
                                const py::array_t<int, py::array::c_style | py::array::forcecast>& grasps,
                                int threads, bool full_hull) {
  if (grasps.ndim() != 2)
    throw std::invalid_argument("grasps: expected a (k, n) array, got " +
                                std::to_string(grasps.ndim()) + " dimensions");
  const Eigen::Index k = grasps.shape(0), n = grasps.shape(1);
  Eigen::Map<const GraspIndexMatrix> g(grasps.data(), k, n);
  std::vector<GraspQuality> results;
  std::vector<GraspWorkspace> workspaces;
  {
    py::gil_scoped_release release;
    evaluate_grasps(problem, g, threads, results, workspaces,
                    full_hull ? EvalMethod::FullHull : EvalMethod::Fast);
  }
  py::array_t<bool> fc(k), ext(k);
  py::array_t<double> eps(k), prec(k);
  py::array_t<int> rank(k), stage(k);
  auto fcm = fc.mutable_unchecked<1>();
  auto extm = ext.mutable_unchecked<1>();
  auto epsm = eps.mutable_unchecked<1>();
  auto precm = prec.mutable_unchecked<1>();
  auto rankm = rank.mutable_unchecked<1>();
  auto stagem = stage.mutable_unchecked<1>();
  for (Eigen::Index i = 0; i < k; ++i) {
    const GraspQuality& q = results[static_cast<std::size_t>(i)];
    fcm(i) = q.force_closure;
    extm(i) = q.external_ok;
    epsm(i) = q.epsilon;
    precm(i) = q.precision;
    rankm(i) = q.rank;
    stagem(i) = static_cast<int>(q.stage);
  }
  FastPathStats total;
  for (const auto& ws : workspaces) total += ws.stats;
  py::dict out;
  out["force_closure"] = fc;
  out["epsilon"] = eps;
  out["precision"] = prec;
  out["rank"] = rank;
  out["external_ok"] = ext;
  out["stage"] = stage;
  out["stats"] = stats_dict(total);
  return out;
}

}  // namespace

void bind_wrench_space(py::module_& m) {
  py::enum_<GwsType>(m, "GwsType")
      .value("L1", GwsType::L1)
      .value("LInfinity", GwsType::LInfinity);
  py::enum_<QualityType>(m, "QualityType")
      .value("Power", QualityType::Power)
      .value("Precision", QualityType::Precision);
  py::enum_<DecisionStage>(m, "DecisionStage")
      .value("Degenerate", DecisionStage::Degenerate)
      .value("ForceTest", DecisionStage::ForceTest)
      .value("TorqueTest", DecisionStage::TorqueTest)
      .value("ExactTest", DecisionStage::ExactTest)
      .value("FullHull", DecisionStage::FullHull)
      .value("NearestFacet", DecisionStage::NearestFacet);

  py::class_<WrenchSpaceOptions>(m, "WrenchSpaceOptions")
      .def(py::init<>())
      .def_readwrite("cone_edges", &WrenchSpaceOptions::cone_edges)
      .def_readwrite("f_max", &WrenchSpaceOptions::f_max)
      .def_readwrite("torque_scale", &WrenchSpaceOptions::torque_scale)
      .def_readwrite("center", &WrenchSpaceOptions::center)
      .def_readwrite("gws", &WrenchSpaceOptions::gws)
      .def_readwrite("has_external_wrench", &WrenchSpaceOptions::has_external_wrench)
      .def_readwrite("external_wrench", &WrenchSpaceOptions::external_wrench)
      .def_readwrite("load_gws", &WrenchSpaceOptions::load_gws,
                     "GWS of condition 2: None (the same as gws), GwsType.L1 or GwsType.LInfinity")
      .def_readwrite("relative_tolerance", &WrenchSpaceOptions::relative_tolerance)
      .def_readwrite("compute_volume", &WrenchSpaceOptions::compute_volume);

  py::class_<Contacts>(m, "Contacts")
      .def(py::init<>())
      .def_readwrite("positions", &Contacts::positions)
      .def_readwrite("normals", &Contacts::normals)
      .def_readwrite("mu", &Contacts::mu)
      .def_readwrite("normal_forces", &Contacts::normal_forces)
      .def_readwrite("force_vectors", &Contacts::force_vectors);

  py::class_<GraspProblem>(m, "GraspProblem")
      .def(py::init<const Eigen::Ref<const Eigen::Matrix3Xd>&,
                    const Eigen::Ref<const Eigen::Matrix3Xd>&, double, const WrenchSpaceOptions&>(),
           py::arg("points"), py::arg("normals"), py::arg("mu"), py::arg("options"),
           "Const problem: 3 x K sample points and inward unit normals, mu, options.")
      .def_property_readonly("num_samples", &GraspProblem::num_samples)
      .def_property_readonly("sample_wrenches", &GraspProblem::sample_wrenches);

  py::class_<GraspQuality>(m, "GraspQuality")
      .def_readonly("force_closure", &GraspQuality::force_closure)
      .def_readonly("external_ok", &GraspQuality::external_ok)
      .def_readonly("epsilon", &GraspQuality::epsilon)
      .def_readonly("precision", &GraspQuality::precision)
      .def_readonly("volume", &GraspQuality::volume)
      .def_readonly("external_margin", &GraspQuality::external_margin)
      .def_readonly("rank", &GraspQuality::rank)
      .def_readonly("num_facets", &GraspQuality::num_facets)
      .def_readonly("stage", &GraspQuality::stage)
      .def_readonly("weakest_direction", &GraspQuality::weakest_direction);

  // Flattened: the Python result exposes the GraspQuality fields and the slip flags together.
  py::class_<ContactQuality>(m, "ContactQuality")
      .def_property_readonly("force_closure", [](const ContactQuality& c) { return c.quality.force_closure; })
      .def_property_readonly("external_ok", [](const ContactQuality& c) { return c.quality.external_ok; })
      .def_property_readonly("epsilon", [](const ContactQuality& c) { return c.quality.epsilon; })
      .def_property_readonly("precision", [](const ContactQuality& c) { return c.quality.precision; })
      .def_property_readonly("volume", [](const ContactQuality& c) { return c.quality.volume; })
      .def_property_readonly("external_margin", [](const ContactQuality& c) { return c.quality.external_margin; })
      .def_property_readonly("rank", [](const ContactQuality& c) { return c.quality.rank; })
      .def_property_readonly("num_facets", [](const ContactQuality& c) { return c.quality.num_facets; })
      .def_property_readonly("weakest_direction", [](const ContactQuality& c) { return c.quality.weakest_direction; })
      .def_readonly("slipping", &ContactQuality::slipping)
      .def_readonly("normal_forces", &ContactQuality::normal_forces)
      .def("__repr__", [](const ContactQuality& c) {
        return "<ContactQuality force_closure=" + std::string(c.quality.force_closure ? "True" : "False") +
               " epsilon=" + std::to_string(c.quality.epsilon) + ">";
      });

  m.def(
      "evaluate_contacts",
      [](const Contacts& c, const WrenchSpaceOptions& o, bool volume) {
        // One workspace per OS thread, reused across calls (no allocation after warm-up).
        thread_local GraspWorkspace ws;
        WrenchSpaceOptions opts = o;
        opts.compute_volume = volume;  // the full hull and a determinant per facet: on request
        // The external margin (condition 2) needs every facet: the full hull then.
        const EvalMethod method = o.has_external_wrench ? EvalMethod::FullHull : EvalMethod::Fast;
        ContactQuality q = evaluate_contacts(c, opts, ws, method);
        if (!volume) q.quality.volume = std::numeric_limits<double>::quiet_NaN();
        return q;
      },
      py::arg("contacts"), py::arg("options"), py::arg("volume") = true);
  m.def("evaluate_grasps_arrays", &evaluate_grasps_arrays, py::arg("problem"), py::arg("grasps"),
        py::arg("threads"), py::arg("full_hull"));
  m.def("primitive_wrenches",
        [](const Eigen::Ref<const Eigen::Matrix3Xd>& p, const Eigen::Ref<const Eigen::Matrix3Xd>& n,
           const Eigen::VectorXd& mu, const Eigen::VectorXd& forces, int m_edges, double rho,
           const Eigen::Vector3d& c) {
          WrenchMatrix w;
          primitive_wrenches(p, n, mu, forces, m_edges, rho, c, w);
          return w;
        },
        py::arg("positions"), py::arg("normals"), py::arg("mu"), py::arg("normal_forces"),
        py::arg("cone_edges"), py::arg("torque_scale"), py::arg("center"),
        "6 x (n m) primitive wrenches, column i*m + j.");
  m.def("tangent_basis", [](const Eigen::Vector3d& n) {
    Eigen::Vector3d t1, t2;
    tangent_basis(n, t1, t2);
    return py::make_tuple(t1, t2);
  }, py::arg("normal"));
  m.def("gravity_wrench", &gravity_wrench, py::arg("mass"), py::arg("gravity"), py::arg("point"),
        py::arg("center"), py::arg("torque_scale"));
  m.def("object_radius", &object_radius, py::arg("vertices"), py::arg("center"));
  m.def("value_function", &value_function, py::arg("q_operator"), py::arg("q_optimum"),
        py::arg("type"));
  m.def("wrench_rank", &wrench_rank, py::arg("wrenches"), py::arg("relative_tolerance") = 1e-9);
}

}  // namespace grasp_tool::bindings
