// The fast path's epsilon (expanding polytope, expanding_polytope.hpp) against the full hull
// on grasps near the force-closure boundary, where live grasps are: near-antipodal pairs
// plus contacts near them, low friction, measured (unequal) normal forces; the built-in
// objects and a YCB scan.
#include <gtest/gtest.h>

#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/mesh_io.hpp"
#include "grasp_tool/quality.hpp"

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

using namespace grasp_tool;

namespace {

GraspObject object(const std::string& name) {
  ObjectOptions oo;
  oo.samples = 1500;
  oo.seed = 5;
  if (name.find(".stl") == std::string::npos) return builtin_object(name, oo);
  LoadedMesh lm = load_mesh(std::string(GRASP_TOOL_TEST_DATA_DIR) + "/ycb/" + name);
  return make_object(std::move(lm.mesh), std::move(lm.report), name, oo);
}

/// n contacts: a random one, the sample most nearly antipodal to it (among 300 random
/// candidates), and the rest within 2 cm of one of those two (or anywhere, one grasp in 4).
Contacts near_antipodal(const GraspObject& obj, int n, double mu, std::mt19937& rng) {
  const Eigen::Matrix3Xd& P = obj.samples.points;
  const Eigen::Matrix3Xd& N = obj.samples.normals;
  std::uniform_int_distribution<int> pick(0, static_cast<int>(P.cols()) - 1);
  std::vector<int> idx;
  idx.push_back(pick(rng));
  const Eigen::Vector3d p0 = P.col(idx[0]), n0 = N.col(idx[0]);
  int best = pick(rng);
  double best_score = -1e9;
  for (int t = 0; t < 300; ++t) {
    const int j = pick(rng);
    const Eigen::Vector3d d = P.col(j) - p0;
    if (d.norm() < 1e-3) continue;
    // Inward normals: the partner lies along n0 and its normal points back along -n0.
    const double score = d.normalized().dot(n0) - N.col(j).dot(n0);
    if (score > best_score) {
      best_score = score;
      best = j;
    }
  }
  idx.push_back(best);
  const bool anywhere = std::uniform_int_distribution<int>(0, 3)(rng) == 0;
  while (static_cast<int>(idx.size()) < n) {
    const int j = pick(rng);
    const Eigen::Vector3d anchor = P.col(idx[static_cast<std::size_t>(std::uniform_int_distribution<int>(0, 1)(rng))]);
    if (anywhere || (P.col(j) - anchor).norm() < 0.02) idx.push_back(j);
  }
  Contacts c;
  c.positions.resize(3, n);
  c.normals.resize(3, n);
  for (int i = 0; i < n; ++i) {
    c.positions.col(i) = P.col(idx[static_cast<std::size_t>(i)]);
    c.normals.col(i) = N.col(idx[static_cast<std::size_t>(i)]);
  }
  c.mu = Eigen::VectorXd::Constant(1, mu);
  return c;
}

void expect_same(const GraspQuality& a, const GraspQuality& b, const std::string& where) {
  ASSERT_EQ(a.force_closure, b.force_closure) << where << " epsilon " << a.epsilon << " vs " << b.epsilon;
  ASSERT_EQ(a.rank, b.rank) << where;
  ASSERT_NEAR(a.epsilon, b.epsilon, 1e-12 * b.precision) << where;
  ASSERT_NEAR(a.epsilon, b.epsilon, 1e-9 * b.epsilon) << where;
  ASSERT_EQ(a.precision, b.precision) << where;
  if (a.force_closure)
    ASSERT_NEAR(a.weakest_direction.dot(b.weakest_direction), 1.0, 1e-9) << where;
  else
    ASSERT_TRUE(a.weakest_direction.isZero() && b.weakest_direction.isZero()) << where;
}

}  // namespace

TEST(ExpandingPolytope, SameAsTheFullHullNearTheForceClosureBoundary) {
  FastPathStats all;
  int near_boundary = 0, total = 0, not_fc = 0;
  for (const std::string name : {"screwdriver", "hammer", "tweezers", "043_phillips_screwdriver.stl"}) {
    const GraspObject obj = object(name);
    WrenchSpaceOptions o;
    o.torque_scale = obj.radius;
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> force(0.3, 1.5);
    for (int n : {3, 4, 5})
      for (double mu : {0.5, 0.2}) {
        GraspWorkspace fast, full;
        for (int r = 0; r < 150; ++r) {
          Contacts c = near_antipodal(obj, n, mu, rng);
          if (r % 2) {  // measured forces: unequal per contact
            c.normal_forces.resize(n);
            for (int i = 0; i < n; ++i) c.normal_forces[i] = force(rng);
          }
          const GraspQuality a = evaluate_contacts(c, o, fast, EvalMethod::Fast).quality;
          const GraspQuality b = evaluate_contacts(c, o, full, EvalMethod::FullHull).quality;
          expect_same(a, b, name + " n " + std::to_string(n) + " mu " + std::to_string(mu) + " row " + std::to_string(r));
          ++total;
          near_boundary += b.force_closure && b.epsilon < 0.02 * b.precision;
          not_fc += !b.force_closure;
        }
        all += fast.stats;
      }
  }
  std::printf("%d grasps, %d force closure with epsilon < 2%% of precision, %d not force closure; "
              "fast path: %lld nearest facet, %lld full hulls\n",
              total, near_boundary, not_fc, static_cast<long long>(all.nearest_facet),
              static_cast<long long>(all.full_hull));
  // The sample must reach the boundary from both sides, and the fast path must decide it.
  EXPECT_GT(near_boundary, total / 20);
  EXPECT_GT(not_fc, total / 20);
  EXPECT_GT(all.nearest_facet, 10 * all.full_hull);
}
