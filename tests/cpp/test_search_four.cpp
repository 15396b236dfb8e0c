// Tests of the 4-contact seeding (search_four.cpp, SearchOptions::triple_share, off by
// default): on small samples of development objects (docs/search.md, "Broad benchmark and its
// held-out part") the 4-contact power default with triple_share 0.4 reaches the optimum of an exact branch and bound over every 4-subset in every seed;
// triple_share is validated. Determinism over thread counts: test_search.cpp
// (SameResultForOneAndTwoThreads, 4 contacts).
#include "grasp_tool/search.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <vector>

namespace gt = grasp_tool;

namespace {

// Best epsilon over every feasible 4-subset (the oracle), given `lower`, the epsilon of a grasp
// evaluated here (0: none). Exhaustive up to a true bound: epsilon <= h_W(u) = max over the
// contacts of max_j u . w_kj for every unit u (L1), so a 4-subset whose bound over a fixed
// direction set is at most `lower` cannot beat it; the others are evaluated by decreasing
// bound until none is left above the best. `lower` only speeds this up: a better grasp has a
// bound above it and is evaluated.
double brute_force_power4(const gt::SearchProblem& sp, double lower) {
  const gt::GraspProblem& gp = sp.grasp_problem();
  const gt::WrenchMatrix& W = gp.sample_wrenches();
  const int K = sp.num_samples();
  const int m = static_cast<int>(W.cols()) / K;
  std::vector<gt::Wrench> dirs;
  for (int a = 0; a < 6; ++a)
    for (double s : {1.0, -1.0}) {
      gt::Wrench u = gt::Wrench::Zero();
      u[a] = s;
      dirs.push_back(u);
    }
  std::uint64_t state = 12345;  // a fixed pseudo-random set of further directions
  auto next = [&] {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) * 0x1.0p-53 - 0.5;
  };
  for (int d = 0; d < 200; ++d) {
    gt::Wrench u;
    for (int a = 0; a < 6; ++a) u[a] = next();
    dirs.push_back(u.normalized());
  }
  const int D = static_cast<int>(dirs.size());
  std::vector<double> h(static_cast<std::size_t>(D) * K);  // h[d * K + k]
  for (int d = 0; d < D; ++d)
    for (int k = 0; k < K; ++k)
      h[static_cast<std::size_t>(d) * K + k] =
          (dirs[static_cast<std::size_t>(d)].transpose() * W.middleCols(static_cast<Eigen::Index>(k) * m, m)).maxCoeff();
  struct Quad {
    double bound;
    int idx[4];
  };
  std::vector<Quad> quads;
  const double cut = std::max(0.0, lower);
  std::vector<int> order(static_cast<std::size_t>(D));
  for (int d = 0; d < D; ++d) order[static_cast<std::size_t>(d)] = d;  // epsilon > 0 needs every bound > 0
  for (int a = 0; a < K; ++a)
    for (int b = a + 1; b < K; ++b)
      for (int c = b + 1; c < K; ++c)
        for (int e = c + 1; e < K; ++e) {
          Quad q{std::numeric_limits<double>::infinity(), {a, b, c, e}};
          // The direction that cut the last subset is tried first (neighbouring subsets
          // share three contacts): the bound is the same, only reached sooner.
          for (int t = 0; t < D && q.bound > cut; ++t) {
            const double* col = h.data() + static_cast<std::size_t>(order[static_cast<std::size_t>(t)]) * K;
            q.bound = std::min(q.bound, std::max(std::max(col[a], col[b]), std::max(col[c], col[e])));
            if (q.bound <= cut && t > 0) std::swap(order[0], order[static_cast<std::size_t>(t)]);
          }
          if (q.bound > cut && sp.grasp_ok(q.idx)) quads.push_back(q);
        }
  std::sort(quads.begin(), quads.end(), [](const Quad& x, const Quad& y) { return x.bound > y.bound; });
  gt::GraspWorkspace ws;
  double best = std::max(0.0, lower);
  for (const Quad& q : quads) {
    if (q.bound <= best) break;
    const gt::GraspQuality g = gt::evaluate_grasp(gp, q.idx, 4, ws);
    if (gt::qualifies(g)) best = std::max(best, g.epsilon);
  }
  return best;
}

gt::SearchProblem power4_problem(const SearchCase& cs) {
  const gt::GraspObject o = search_test_object(cs.object, cs.K);
  gt::GraspConstraints con;
  if (cs.aperture > 0) con.max_aperture = cs.aperture * 2 * o.radius;
  return gt::SearchProblem(search_test_problem(o, cs.mu), 4, gt::GraspType::Power, con);
}

// Development-part objects only (the test part of the benchmark is never tuned on). The
// default before the 4-contact seeding (triple_share = 0, 4000 evaluations) ends 0.82% below
// the optimum in seeds 0 and 1 of the Phillips screwdriver, 1.21% in seed 0 of the flat one and
// 21.2% in seed 1 of the hammer (GRASP_TOOL_TEST_TRIPLE_SHARE=0, when this test was written).
// Not here: the YCB hammer with 80 samples at mu 0.3, whose optimum has no force-closure
// triple (no 3-contact seed leads to it; both searches miss it in every seed).
const SearchCase kCases[] = {{"043_phillips_screwdriver", 100, 0.3, 0},
                             {"044_flat_screwdriver", 100, 0.5, 0},
                             {"048_hammer", 100, 0.3, 0}};

}  // namespace

TEST(SearchFour, DefaultReachesTheBruteForceOptimumOnSmallSamples) {
  // triple_share 0.4 (the seeding is off by default); GRASP_TOOL_TEST_TRIPLE_SHARE overrides
  // it (0: the former search, which fails here).
  const char* share = std::getenv("GRASP_TOOL_TEST_TRIPLE_SHARE");
  for (const SearchCase& cs : kCases) {
    SCOPED_TRACE(search_case_label(cs));
    const gt::SearchProblem sp = power4_problem(cs);
    std::vector<gt::SearchResult> runs;
    double lower = 0;
    gt::GraspWorkspace ws;
    for (std::uint64_t seed : {0u, 1u}) {
      gt::SearchOptions so;
      so.seed = seed;
      so.threads = 2;
      so.triple_share = share ? std::atof(share) : 0.4;
      runs.push_back(gt::optimize_grasp(sp, so));
      ASSERT_TRUE(runs.back().found);
      const gt::GraspQuality q = gt::evaluate_grasp(sp.grasp_problem(), runs.back().best.indices.data(), 4, ws);
      ASSERT_TRUE(gt::qualifies(q));
      EXPECT_TRUE(sp.grasp_ok(runs.back().best.indices.data()));
      EXPECT_NEAR(q.epsilon, runs.back().best.quality.epsilon, 1e-12);
      lower = std::max(lower, q.epsilon);
    }
    const double oracle = brute_force_power4(sp, lower);
    ASSERT_GT(oracle, 0.0);
    for (std::size_t s = 0; s < runs.size(); ++s)
      EXPECT_NEAR(runs[s].best.quality.epsilon, oracle, 1e-9 * oracle) << "seed " << s;
  }
}

TEST(SearchFour, DefaultBudgetAndTripleShare) {
  const gt::SearchProblem sp = power4_problem({"tweezers", 200, 0.5, 0});
  gt::SearchOptions o;
  o.threads = 2;
  const gt::SearchResult former = gt::optimize_grasp(sp, o);  // off by default: budget 4000
  EXPECT_LE(former.stats.evaluations, 4000 + 100);
  o.triple_share = 0.4;
  const gt::SearchResult seeded = gt::optimize_grasp(sp, o);
  EXPECT_GT(seeded.stats.evaluations, 4000);  // the 16000 of a 3-contact power search
  EXPECT_LE(seeded.stats.evaluations, 16000 + 400);
  for (double bad : {-0.1, 1.0, std::nan("")}) {
    o.triple_share = bad;
    EXPECT_THROW(gt::optimize_grasp(sp, o), std::invalid_argument);
  }
}
