// Tests of search_directions.hpp: sample supports against a direct max over the cone edges,
// the table's bound against evaluated epsilons (it must be a true upper bound), Gilbert's
// separating direction, and the table's slot replacement.
#include "search_directions.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>

#include <random>

namespace gt = grasp_tool;
namespace gd = grasp_tool::detail;

TEST(SearchDirections, SampleSupportIsTheMaxOverTheConeEdges) {
  const gt::GraspObject o = search_test_object("hammer", 60);
  const gt::GraspProblem gp = search_test_problem(o, 0.4);
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
  gd::Shared sh = gd::make_shared_state(sp);
  std::mt19937 gen(3);
  std::normal_distribution<double> nd;
  Eigen::RowVectorXd buf;
  std::vector<double> out(static_cast<std::size_t>(sh.K));
  for (int trial = 0; trial < 20; ++trial) {
    gt::Wrench u;
    for (int a = 0; a < 6; ++a) u[a] = nd(gen);
    u.normalize();
    gd::sample_support(sh, u, buf, out.data());
    for (int k = 0; k < sh.K; ++k) {
      double mx = -1e300;
      for (int e = 0; e < sh.m; ++e) mx = std::max(mx, u.dot(gp.sample_wrenches().col(k * sh.m + e)));
      ASSERT_NEAR(out[static_cast<std::size_t>(k)], mx, 1e-14);
      double plus, minus;
      gd::support_pm(sh, k, u, plus, minus);
      ASSERT_NEAR(plus, mx, 1e-14);
    }
  }
}

// The many-direction pass against one direction at a time (bit for bit: the kernel's
// threshold tests must decide as the per-direction supports do): 1..70 directions (blocks of 32
// and a partial last one), L1 and L-infinity (clamped at 0), a zero direction included.
TEST(SearchDirections, SampleSupportManyEqualsOneDirectionAtATime) {
  const gt::GraspObject o = search_test_object("hammer", 60);
  std::mt19937 gen(5);
  std::normal_distribution<double> nd;
  for (const bool linf : {false, true}) {
    const gt::GraspProblem gp = search_test_problem(o, 0.4, linf ? gt::GwsType::LInfinity : gt::GwsType::L1);
    const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
    gd::Shared sh = gd::make_shared_state(sp);
    ASSERT_EQ(sh.linf, linf);
    Eigen::RowVectorXd buf;
    std::vector<double> one(static_cast<std::size_t>(sh.K));
    for (const int count : {1, 5, 26, 32, 33, 70}) {
      std::vector<gt::Wrench> dirs(static_cast<std::size_t>(count));
      for (auto& u : dirs) {
        for (int a = 0; a < 6; ++a) u[a] = nd(gen);
        u.normalize();
      }
      dirs[0].setZero();
      std::vector<double> many(static_cast<std::size_t>(count) * sh.K, -7.0);
      gd::sample_support_many(sh, dirs.data(), count, many.data());
      for (int x = 0; x < count; ++x) {
        gd::sample_support(sh, dirs[static_cast<std::size_t>(x)], buf, one.data());
        for (int k = 0; k < sh.K; ++k)
          ASSERT_EQ(many[static_cast<std::size_t>(x) * sh.K + k], one[static_cast<std::size_t>(k)])
              << "linf " << linf << " count " << count << " direction " << x << " sample " << k;
      }
    }
  }
}

// min over the directions of h_W(u) >= epsilon for every evaluated grasp, L1 and L-infinity,
// with the base directions and with the GWS's own facet normals learned.
TEST(SearchDirections, TableBoundIsAnUpperBoundOfEpsilon) {
  for (gt::GwsType gws : {gt::GwsType::L1, gt::GwsType::LInfinity}) {
    const gt::GraspObject o = search_test_object("048_hammer", 80);
    const gt::GraspProblem gp = search_test_problem(o, 0.5, gws);
    const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
    gd::Shared sh = gd::make_shared_state(sp);
    gd::init_base_directions(sh);
    ASSERT_EQ(sh.base_dirs.size(), 12u + 2 * gd::kSphere);
    gd::DirectionTable tab;
    tab.reset(sh);
    gt::GraspWorkspace ws;
    std::mt19937 gen(5);
    std::uniform_int_distribution<int> pick(0, sh.K - 1);
    int fc = 0, tight = 0;
    for (int trial = 0; trial < 3000; ++trial) {
      int idx[3] = {pick(gen), pick(gen), pick(gen)};
      if (idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2]) continue;
      const gt::GraspQuality q = gt::evaluate_grasp(gp, idx, 3, ws);
      if (!q.force_closure) continue;
      ++fc;
      tab.add_direction(sh, q.weakest_direction);
      double b = 1e300;
      for (std::size_t s = 0; s < tab.dirs.size(); ++s) {
        const double* col = tab.column(static_cast<int>(s), sh.K);
        double v = sh.linf ? 0.0 : -1e300;
        for (int k : idx) v = sh.linf ? v + col[k] : std::max(v, col[k]);
        b = std::min(b, v);
      }
      ASSERT_GE(b, q.epsilon - 1e-12) << "grasp " << idx[0] << " " << idx[1] << " " << idx[2];
      // The weakest direction just learned is the facet that defines epsilon: the bound is tight.
      if (b <= q.epsilon + 1e-9) ++tight;
    }
    EXPECT_GT(fc, gws == gt::GwsType::L1 ? 20 : 0);  // L-infinity force closure is rarer here
    EXPECT_GT(tight, fc / 2);
  }
}

TEST(SearchDirections, SeparatingDirectionOfASetAwayFromTheOrigin) {
  // Points in a ball of radius 0.2 around c, |c| = 1: h_W(u) <= -(1 - 0.2) < 0 for the exact
  // nearest-point direction; Gilbert's gets close.
  std::mt19937 gen(9);
  std::normal_distribution<double> nd;
  for (int trial = 0; trial < 20; ++trial) {
    gt::Wrench c;
    for (int a = 0; a < 6; ++a) c[a] = nd(gen);
    c.normalize();
    gt::WrenchMatrix W(6, 30);
    for (int j = 0; j < 30; ++j) {
      gt::Wrench d;
      for (int a = 0; a < 6; ++a) d[a] = nd(gen);
      W.col(j) = c + 0.2 * d.normalized();
    }
    gt::Wrench u;
    ASSERT_TRUE(gd::separating_direction(W, u));
    EXPECT_NEAR(u.norm(), 1.0, 1e-12);
    const double h = (u.transpose() * W).maxCoeff();
    EXPECT_LT(h, -0.75);
  }
  // A single point: u = -w / |w| exactly; the origin itself has no direction.
  gt::WrenchMatrix one(6, 1);
  one.col(0) << 1, 2, 0, 0, -2, 0;
  gt::Wrench u;
  ASSERT_TRUE(gd::separating_direction(one, u));
  EXPECT_LT((u + one.col(0).normalized()).norm(), 1e-12);
  EXPECT_FALSE(gd::separating_direction(gt::WrenchMatrix::Zero(6, 3), u));
}

TEST(SearchDirections, TableKeepsBaseDirectionsAndReplacesTheOldestLearned) {
  const gt::GraspObject o = search_test_object("tweezers", 40);
  const gt::GraspProblem gp = search_test_problem(o, 0.3);
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
  gd::Shared sh = gd::make_shared_state(sp);
  gd::init_base_directions(sh);
  gd::DirectionTable tab;
  tab.reset(sh, 3);
  const int base = static_cast<int>(sh.base_dirs.size());
  EXPECT_EQ(tab.add_direction(sh, sh.base_dirs[5]), -1);  // not novel
  EXPECT_EQ(tab.add_direction(sh, gt::Wrench::Zero()), -1);
  std::vector<gt::Wrench> learned;
  std::mt19937 gen(1);
  std::normal_distribution<double> nd;
  for (int t = 0; t < 5; ++t) {
    gt::Wrench u;
    for (int a = 0; a < 6; ++a) u[a] = nd(gen);
    learned.push_back(u.normalized());
  }
  EXPECT_EQ(tab.add_direction(sh, learned[0]), base);
  EXPECT_EQ(tab.add_direction(sh, learned[1]), base + 1);
  EXPECT_EQ(tab.add_direction(sh, learned[2]), base + 2);
  EXPECT_EQ(tab.add_direction(sh, learned[3]), base);  // the oldest learned goes
  EXPECT_EQ(tab.add_direction(sh, learned[4]), base + 1);
  EXPECT_EQ(tab.ids[static_cast<std::size_t>(base)], base + 3);
  EXPECT_EQ(tab.ids[static_cast<std::size_t>(base + 2)], base + 2);
  Eigen::RowVectorXd buf;
  std::vector<double> want(static_cast<std::size_t>(sh.K));
  gd::sample_support(sh, learned[3], buf, want.data());
  for (int k = 0; k < sh.K; ++k) EXPECT_EQ(tab.column(base, sh.K)[k], want[static_cast<std::size_t>(k)]);
  for (int s = 0; s < base; ++s) EXPECT_EQ(tab.dirs[static_cast<std::size_t>(s)], sh.base_dirs[static_cast<std::size_t>(s)]);
}
