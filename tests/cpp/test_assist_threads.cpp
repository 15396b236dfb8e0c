// Assist sessions in several threads at once, sharing one mesh and one target (what a server
// with one session per operator does): every thread's frames equal a single thread's, bit for
// bit. Run under ThreadSanitizer by scripts/sanitize.sh, which would report any data race on
// state the sessions share (the mesh, the search's problem, statics).
#include <gtest/gtest.h>

#include "grasp_tool/assist.hpp"
#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/search.hpp"

#include <cstring>
#include <random>
#include <thread>
#include <vector>

using namespace grasp_tool;

namespace {

struct FrameSummary {
  bool force_closure = false;
  double epsilon = 0, value = 0, placement_epsilon = 0;
  bool operator==(const FrameSummary& o) const {
    return force_closure == o.force_closure && std::memcmp(&epsilon, &o.epsilon, sizeof(double)) == 0 &&
           std::memcmp(&value, &o.value, sizeof(double)) == 0 &&
           std::memcmp(&placement_epsilon, &o.placement_epsilon, sizeof(double)) == 0;
  }
};

/// One session's frames: the target's points moved by a few millimetres, scalar forces.
std::vector<FrameSummary> run_session(const GraspObject& obj, const Eigen::Matrix3Xd& target) {
  AssistSession s(obj.mesh, target);
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g(0.0, 0.002);
  std::vector<FrameSummary> out;
  for (int k = 0; k < 30; ++k) {
    Eigen::Matrix3Xd p = target;
    for (Eigen::Index i = 0; i < p.size(); ++i) p(i) += g(rng);
    const AssistFrame& f = s.update(p, Eigen::MatrixXd::Constant(1, target.cols(), 0.5 + 0.02 * k));
    EXPECT_TRUE(f.error.empty()) << f.error;
    out.push_back({f.force_closure, f.epsilon, f.value, f.placement_epsilon});
  }
  return out;
}

}  // namespace

TEST(AssistThreads, SessionsSharingAMeshAgreeWithOneThread) {
  ObjectOptions oo;
  oo.samples = 1000;
  oo.seed = 5;
  const GraspObject obj = builtin_object("screwdriver", oo);
  WrenchSpaceOptions wo;
  wo.torque_scale = obj.radius;
  const GraspProblem gp(obj.samples.points, obj.samples.normals, 0.5, wo);
  SearchOptions so;
  so.seed = 2;
  so.threads = 2;  // the parallel search, too
  so.max_evaluations = 2000;
  const SearchResult r = optimize_grasp(SearchProblem(gp, 3, GraspType::Power), so);
  ASSERT_TRUE(r.found);
  Eigen::Matrix3Xd target(3, 3);
  for (int i = 0; i < 3; ++i) target.col(i) = obj.samples.points.col(r.best.indices[static_cast<std::size_t>(i)]);

  const std::vector<FrameSummary> serial = run_session(obj, target);
  std::vector<std::vector<FrameSummary>> parallel(3);
  std::vector<std::thread> threads;
  for (auto& p : parallel) threads.emplace_back([&obj, &target, &p] { p = run_session(obj, target); });
  for (auto& t : threads) t.join();
  int fc = 0;
  for (const FrameSummary& f : serial) fc += f.force_closure;
  EXPECT_GT(fc, 0);
  for (const auto& p : parallel) {
    ASSERT_EQ(p.size(), serial.size());
    for (std::size_t k = 0; k < p.size(); ++k) EXPECT_TRUE(p[k] == serial[k]) << "frame " << k;
  }
}
