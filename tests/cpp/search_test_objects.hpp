#pragma once
// Small grasp problems of the built-in objects and a YCB scan for the search tests: K area
// samples (seed 0), L1 or L-infinity GWS, torque scale the object's radius.
#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/mesh_io.hpp"
#include "grasp_tool/mesh.hpp"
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
