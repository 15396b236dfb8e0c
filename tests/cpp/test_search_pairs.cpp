// Tests of search_pairs.hpp: the pair-enumeration kernel against a brute force over every
// pair (same pairs, same bounds), and against evaluated grasps (no pair it leaves out beats
// the threshold: its cuts are true upper bounds).
#include "search_pairs.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>

#include <map>
#include <utility>

namespace gt = grasp_tool;
namespace gd = grasp_tool::detail;

namespace {

struct Case {
  const char* object;
  int K;
  double mu;
};

// The full bound of the kernel for the grasp {c, k, k2}, computed pair by pair.
double brute_bound(const gd::Shared& sh, const gd::DirectionTable& tab, const std::vector<gt::Wrench>& ext,
                   int c, int k, int k2) {
  const gt::GraspProblem& gp = sh.problem->grasp_problem();
  double b = 1e300, pl, mi;
  gd::support_pm(sh, k2, gd::line_moment(gp, c, k), pl, mi);
  b = std::min(b, std::min(pl, mi));
  gd::support_pm(sh, k, gd::line_moment(gp, c, k2), pl, mi);
  b = std::min(b, std::min(pl, mi));
  gd::support_pm(sh, c, gd::line_moment(gp, k, k2), pl, mi);
  b = std::min(b, std::min(pl, mi));
  for (std::size_t s = 0; s < tab.dirs.size(); ++s) {
    const double* col = tab.column(static_cast<int>(s), sh.K);
    b = std::min(b, std::max(col[c], std::max(col[k], col[k2])));
  }
  for (const gt::Wrench& u : ext) {
    double h[3];
    for (int x = 0; x < 3; ++x) gd::support_pm(sh, x == 0 ? c : x == 1 ? k : k2, u, h[x], pl);
    b = std::min(b, std::max(h[0], std::max(h[1], h[2])));
  }
  return b;
}

}  // namespace

TEST(SearchPairs, SamePairsAndBoundsAsABruteForceAndNoneMissed) {
  for (const Case& cs : {Case{"hammer", 60, 0.5}, Case{"screwdriver", 50, 0.3}, Case{"044_flat_screwdriver", 70, 0.5}}) {
    SCOPED_TRACE(cs.object);
    const gt::GraspObject o = search_test_object(cs.object, cs.K);
    const gt::GraspProblem gp = search_test_problem(o, cs.mu);
    gt::GraspConstraints con;
    con.max_aperture = 0.9 * 2 * o.radius;  // some pairs infeasible
    const gt::SearchProblem sp(gp, 3, gt::GraspType::Power, con);
    gd::Shared sh = gd::make_shared_state(sp);
    gd::init_base_directions(sh);
    gd::DirectionTable tab;
    tab.reset(sh);
    // Every triple's epsilon, and the best.
    gt::GraspWorkspace ws;
    std::map<std::pair<int, int>, double> eps_with;  // per pair, with the fixed contact below
    double best = 0;
    int bi = -1;
    for (int a = 0; a < sh.K; ++a)
      for (int b = a + 1; b < sh.K; ++b)
        for (int c = b + 1; c < sh.K; ++c) {
          const int idx[3] = {a, b, c};
          if (!sp.grasp_ok(idx)) continue;
          const gt::GraspQuality q = gt::evaluate_grasp(gp, idx, 3, ws);
          if (q.force_closure && q.epsilon > best) {
            best = q.epsilon;
            bi = a;
          }
        }
    ASSERT_GE(bi, 0);
    for (double frac : {0.0, 0.5, 0.9}) {
      const int c = bi;
      const double t = frac * best;
      std::vector<gt::Wrench> ext;
      gd::moment_directions(gp, c, ext);
      for (std::size_t s = 0; s < tab.dirs.size(); ++s) tab.fixed[s] = tab.column(static_cast<int>(s), sh.K)[c];
      std::vector<int> cand;
      for (int k : sp.allowed_samples())
        if (sp.pair_ok(k, c)) cand.push_back(k);
      gd::PairBuffers buf;
      gd::PairQuery q;
      q.table = &tab;
      q.extra = &ext;
      q.fixed = &c;
      q.num_fixed = 1;
      q.fixed3 = c;
      q.t = t;
      q.cand = &cand;
      q.offset = 3;
      std::vector<gd::Candidate> out;
      ASSERT_TRUE(gd::enumerate_pairs(sh, q, buf, out));
      std::map<std::pair<int, int>, double> got;
      for (const auto& x : out) {
        ASSERT_LT(x.k, x.k2);
        ASSERT_TRUE(got.emplace(std::make_pair(x.k, x.k2), x.bound).second) << "listed twice";
      }
      std::size_t want = 0;
      for (std::size_t a = 0; a < cand.size(); ++a)
        for (std::size_t b = a + 1; b < cand.size(); ++b) {
          const int k = cand[a], k2 = cand[b];
          if (!sp.pair_ok(k, k2)) continue;
          const double bb = brute_bound(sh, tab, ext, c, k, k2);
          const auto it = got.find({k, k2});
          if (bb > t) {
            ++want;
            ASSERT_NE(it, got.end()) << k << " " << k2;
            EXPECT_NEAR(it->second, bb, 1e-14);
          } else {
            EXPECT_EQ(it, got.end()) << k << " " << k2;
          }
          const int idx[3] = {c, k, k2};
          const gt::GraspQuality g = gt::evaluate_grasp(gp, idx, 3, ws);
          if (g.force_closure) {
            ASSERT_GE(bb, g.epsilon - 1e-12) << "bound below epsilon: " << k << " " << k2;
            if (g.epsilon > t + 1e-12) EXPECT_NE(it, got.end()) << "missed " << k << " " << k2;
          }
        }
      EXPECT_EQ(got.size(), want);
      if (frac == 0.9) EXPECT_LT(want, cand.size() * cand.size() / 4);  // the bounds cut
      if (frac == 0.0) EXPECT_GT(want, 0u);
      // A cap on the pairs cuts the enumeration short and says so.
      if (want > 2) {
        q.max_pairs = 1;
        std::vector<gd::Candidate> few;
        EXPECT_FALSE(gd::enumerate_pairs(sh, q, buf, few));
        EXPECT_LE(few.size(), want);
      }
    }
  }
}
