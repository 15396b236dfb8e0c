#pragma once
// Small grasp problems of the built-in objects and a YCB scan for the search tests: K area
// samples (seed 0), L1 or L-infinity GWS, torque scale the object's radius.
#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/mesh_io.hpp"
#include "grasp_tool/mesh.hpp"
#include "grasp_tool/search.hpp"
#include "grasp_tool/wrench_space.hpp"

#include <string>

inline grasp_tool::GraspObject search_test_object(const std::string& name, int K) {
  grasp_tool::ObjectOptions oo;
  oo.samples = K;
  oo.seed = 0;
  if (grasp_tool::is_builtin_object(name)) return grasp_tool::builtin_object(name, oo);
  grasp_tool::LoadedMesh lm =
      grasp_tool::load_mesh(std::string(GRASP_TOOL_TEST_DATA_DIR) + "/ycb/" + name + ".stl");
  return grasp_tool::make_object(lm.mesh, lm.report, name, oo);
}

inline grasp_tool::GraspProblem search_test_problem(const grasp_tool::GraspObject& o, double mu,
                                                    grasp_tool::GwsType gws = grasp_tool::GwsType::L1) {
  grasp_tool::WrenchSpaceOptions wo;
  wo.torque_scale = o.radius;
  wo.gws = gws;
  return grasp_tool::GraspProblem(o.samples.points, o.samples.normals, mu, wo);
}

/// A small brute-force case: object, samples, mu, aperture limit as a fraction of the
/// object's diameter (0: none).
struct SearchCase {
  const char* object;
  int K;
  double mu;
  double aperture;
};

/// The 3-contact L1 search problem of a case (its aperture limit applied) and its trace label.
inline grasp_tool::SearchProblem search_case_problem(const SearchCase& cs, grasp_tool::GraspType type) {
  const grasp_tool::GraspObject o = search_test_object(cs.object, cs.K);
  grasp_tool::GraspConstraints con;
  if (cs.aperture > 0) con.max_aperture = cs.aperture * 2 * o.radius;
  return grasp_tool::SearchProblem(search_test_problem(o, cs.mu), 3, type, con);
}
inline std::string search_case_label(const SearchCase& cs) {
  return std::string(cs.object) + " K=" + std::to_string(cs.K) + " mu=" + std::to_string(cs.mu);
}

/// Calls f(idx) for every feasible triple idx = {a < b < c} of sp (the brute-force oracles).
template <class F>
void for_each_feasible_triple(const grasp_tool::SearchProblem& sp, F&& f) {
  const int K = sp.num_samples();
  for (int a = 0; a < K; ++a)
    for (int b = a + 1; b < K; ++b)
      for (int c = b + 1; c < K; ++c) {
        const int idx[3] = {a, b, c};
        if (sp.grasp_ok(idx)) f(idx);
      }
}
