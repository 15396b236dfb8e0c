// A teleoperation stack's use of grasp_tool: load the grasped object once, find the optimal
// power grasp (the target), build an assist session on it, then score the operator's
// fingertips frame by frame against the target (value, per-finger suggestions). Here the
// "operator" closes three fingertips around the object's long axis at its centre of mass and
// turns the hand a little each frame.
//
//   teleop_consumer                  the built-in screwdriver (grasp_tool::core only)
//   teleop_consumer --mesh FILE      a mesh file (built with TELEOP_CONSUMER_MESH: grasp_tool::mesh)
//   teleop_consumer --mesh FILE --auto-reader
//                                    find the isolated reader by itself (mesh_reader_path())
//
// Exit status 0 when every frame was scored and at least one is force closure, 1 otherwise,
// 2 for bad input (one line on stderr).
#include <grasp_tool/assist.hpp>
#include <grasp_tool/builtin_objects.hpp>
#include <grasp_tool/search.hpp>
#ifdef TELEOP_CONSUMER_MESH
#include <grasp_tool/mesh_io.hpp>
#endif

#include <Eigen/Eigenvalues>

#include <cmath>
#include <cstdio>
#include <exception>
#include <string>

namespace gt = grasp_tool;

namespace {

gt::GraspObject load(int argc, char** argv) {
  gt::ObjectOptions options;
  options.samples = 1000;
  std::string mesh;
  bool auto_reader = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--mesh" && i + 1 < argc)
      mesh = argv[++i];
    else if (a == "--auto-reader")
      auto_reader = true;
    else
      throw std::invalid_argument("unknown argument '" + a + "'");
  }
  if (mesh.empty()) return gt::builtin_object("screwdriver", options);
#ifdef TELEOP_CONSUMER_MESH
  gt::LoadOptions lo;
  // A static grasp_tool installed with `cmake --install --prefix` does not know its prefix:
  // tell it where its reader is (the imported target grasp_tool::mesh_reader).
  if (!auto_reader) lo.reader = TELEOP_CONSUMER_MESH_READER;
  std::printf("mesh reader: %s\n", lo.reader.empty() ? gt::mesh_reader_path().c_str()
                                                     : lo.reader.c_str());
  gt::LoadedMesh m = gt::load_mesh(mesh, lo);
  gt::GraspObject obj = gt::make_object(std::move(m.mesh), std::move(m.report), mesh, options);
  obj.scale = m.scale;
  obj.units = m.units;
  return obj;
#else
  (void)auto_reader;
  throw std::invalid_argument("--mesh needs a build with TELEOP_CONSUMER_MESH=ON");
#endif
}

}  // namespace

int main(int argc, char** argv) {
  gt::GraspObject obj;
  try {
    obj = load(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "teleop_consumer: %s\n", e.what());
    return 2;
  }
  // The long axis (smallest principal moment) and two directions across it.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(obj.mass.inertia);
  const Eigen::Vector3d axis = eig.eigenvectors().col(0);
  const Eigen::Vector3d u = eig.eigenvectors().col(1), v = eig.eigenvectors().col(2);

  const double mu = 0.5;
  gt::WrenchSpaceOptions options;  // 8 cone edges, f_max 1 N
  options.torque_scale = obj.radius;
  // The target: a short default search (const problem; the search has its own workspaces).
  const gt::GraspProblem problem(obj.samples.points, obj.samples.normals, mu, options);
  const gt::SearchProblem search(problem, 3, gt::GraspType::Power);
  gt::SearchOptions so;
  so.max_evaluations = 2000;
  so.threads = 1;
  const gt::SearchResult best = gt::optimize_grasp(search, so);
  if (!best.found) {
    std::fprintf(stderr, "teleop_consumer: no force-closure target grasp found\n");
    return 1;
  }
  Eigen::Matrix3Xd target(3, 3);
  for (int k = 0; k < 3; ++k) target.col(k) = obj.samples.points.col(best.best.indices[k]);
  gt::AssistOptions ao;  // power grasp, f_max 1 N, torque scale: the object radius
  ao.mu = mu;
  gt::AssistSession session(obj.mesh, target, ao);  // built once; frames allocate nothing

  int closed = 0;
  const int frames = 5;
  std::printf("%s: %d samples, radius %.4f m, mu %.2f, target epsilon %.6f N\n", obj.name.c_str(),
              static_cast<int>(obj.samples.points.cols()), obj.radius, mu, session.target_quality());
  Eigen::Matrix3Xd tips(3, 3);
  const Eigen::RowVector3d forces(1.0, 0.8, 1.2);  // pressure sensors (N)
  for (int f = 0; f < frames; ++f) {
    for (int k = 0; k < 3; ++k) {
      const double a = 0.15 * f + 2.0 * 3.14159265358979323846 * k / 3.0;
      const Eigen::Vector3d d = std::cos(a) * u + std::sin(a) * v;
      // The fingertip touches the sample furthest along d in a slab around the centre.
      int pick = -1;
      for (int s = 0; s < obj.samples.points.cols(); ++s) {
        const Eigen::Vector3d p = obj.samples.points.col(s);
        if (std::abs(axis.dot(p)) > 0.1 * obj.radius) continue;
        if (pick < 0 || d.dot(p) > d.dot(obj.samples.points.col(pick))) pick = s;
      }
      if (pick < 0) {
        std::fprintf(stderr, "teleop_consumer: no sample near the centre of mass\n");
        return 1;
      }
      tips.col(k) = obj.samples.points.col(pick);
    }
    const gt::AssistFrame& r = session.update(tips, forces);
    if (!r.error.empty()) {
      std::fprintf(stderr, "teleop_consumer: frame %d: %s\n", f, r.error.c_str());
      return 1;
    }
    closed += r.force_closure;
    std::printf("frame %d: %s, epsilon %.6f N, value %.3f (placement %.3f); finger 1: %.1f mm "
                "to target %d\n", f, r.force_closure ? "force closure" : "no force closure",
                r.epsilon, r.value, r.placement_value, 1e3 * r.suggestions[0].displacement.norm(),
                r.suggestions[0].target_index + 1);
  }
  return closed > 0 ? 0 : 1;
}
