// A teleoperation stack's use of grasp_tool: load the grasped object once, then score the
// operator's fingertip contacts frame by frame with evaluate_contacts (explicit contacts, the
// online path). Here the "operator" closes three fingertips around the object's long axis at
// its centre of mass and turns the hand a little each frame.
//
//   teleop_consumer                  the built-in screwdriver (grasp_tool::core only)
//   teleop_consumer --mesh FILE      a mesh file (built with TELEOP_CONSUMER_MESH: grasp_tool::mesh)
//   teleop_consumer --mesh FILE --auto-reader
//                                    find the isolated reader by itself (mesh_reader_path())
//
// Exit status 0 when every frame was scored and at least one is force closure, 1 otherwise,
// 2 for bad input (one line on stderr).
#include <grasp_tool/builtin_objects.hpp>
#include <grasp_tool/quality.hpp>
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

  gt::WrenchSpaceOptions options;  // 8 cone edges, f_max 1 N
  options.torque_scale = obj.radius;
  gt::GraspWorkspace ws;  // one per thread; reused every frame
  const double mu = 0.5;
  int closed = 0;
  const int frames = 5;
  std::printf("%s: %d samples, radius %.4f m, mu %.2f\n", obj.name.c_str(),
              static_cast<int>(obj.samples.points.cols()), obj.radius, mu);
  for (int f = 0; f < frames; ++f) {
    gt::Contacts c;
    c.positions.resize(3, 3);
    c.normals.resize(3, 3);
    c.mu = Eigen::VectorXd::Constant(1, mu);
    for (int k = 0; k < 3; ++k) {
      const double a = 0.15 * f + 2.0 * 3.14159265358979323846 * k / 3.0;
      const Eigen::Vector3d d = std::cos(a) * u + std::sin(a) * v;
      // The fingertip touches the sample furthest along d in a slab around the centre.
      int best = -1;
      for (int s = 0; s < obj.samples.points.cols(); ++s) {
        const Eigen::Vector3d p = obj.samples.points.col(s);
        if (std::abs(axis.dot(p)) > 0.1 * obj.radius) continue;
        if (best < 0 || d.dot(p) > d.dot(obj.samples.points.col(best))) best = s;
      }
      if (best < 0) {
        std::fprintf(stderr, "teleop_consumer: no sample near the centre of mass\n");
        return 1;
      }
      c.positions.col(k) = obj.samples.points.col(best);
      c.normals.col(k) = obj.samples.normals.col(best);
    }
    const gt::ContactQuality q = gt::evaluate_contacts(c, options, ws);
    closed += q.quality.force_closure;
    std::printf("frame %d: %s, epsilon %.6f N, rank %d\n", f,
                q.quality.force_closure ? "force closure" : "no force closure", q.quality.epsilon,
                q.quality.rank);
  }
  return closed > 0 ? 0 : 1;
}
