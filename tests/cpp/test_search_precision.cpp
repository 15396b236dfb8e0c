// Tests of the precision seeding (search_precision.cpp): under L1 the default precision search
// reaches the optimum of a brute force over every triple on small samples of the built-ins
// and YCB scans (with an aperture limit, and at mu 0.1 where force closure is rare).
// Determinism over thread counts: test_search.cpp (SameResultForOneAndTwoThreads, precision).
#include "grasp_tool/search.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

namespace gt = grasp_tool;

namespace {

// Smallest precision measure over every feasible qualifying triple (the oracle).
double brute_force_precision(const gt::SearchProblem& sp) {
  gt::GraspWorkspace ws;
  double best = std::numeric_limits<double>::infinity();
  for_each_feasible_triple(sp, [&](const int* idx) {
    // The measure is the largest contact's wrench norm: skip triples that cannot win.
    double bound = 0;
    for (int i = 0; i < 3; ++i) bound = std::max(bound, sp.sample_wrench_norm(idx[i]));
    if (bound >= best) return;
    const gt::GraspQuality q = gt::evaluate_grasp(sp.grasp_problem(), idx, 3, ws);
    if (gt::qualifies(q)) best = std::min(best, q.precision);
  });
  return best;
}

}  // namespace

TEST(SearchPrecision, DefaultReachesTheBruteForceOptimumOnSmallSamples) {
  const SearchCase cases[] = {{"hammer", 100, 0.3, 0}, {"tweezers", 100, 0.5, 0},
                        {"048_hammer", 120, 0.1, 0}, {"048_hammer", 120, 0.3, 0.6},
                        {"043_phillips_screwdriver", 100, 0.5, 0}};
  for (const SearchCase& cs : cases) {
    SCOPED_TRACE(search_case_label(cs));
    const gt::SearchProblem sp = search_case_problem(cs, gt::GraspType::Precision);
    const double oracle = brute_force_precision(sp);
    ASSERT_TRUE(std::isfinite(oracle));
    for (std::uint64_t seed : {0u, 1u}) {
      gt::SearchOptions so;
      so.seed = seed;
      so.threads = 2;
      const gt::SearchResult r = gt::optimize_grasp(sp, so);
      ASSERT_TRUE(r.found);
      EXPECT_TRUE(sp.grasp_ok(r.best.indices.data()));
      EXPECT_TRUE(gt::qualifies(r.best.quality));
      EXPECT_NEAR(r.best.quality.precision, oracle, 1e-12 * oracle) << "seed " << seed;
    }
  }
}
