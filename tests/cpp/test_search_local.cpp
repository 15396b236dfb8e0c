// Tests of search_local.hpp: a climb ends at a local optimum of its moves (checked by brute
// force over every one-contact and two-contact replacement on a small sample), and a run
// respects its budget.
#include "search_local.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>
#include <algorithm>
#include <random>

namespace gt = grasp_tool;
namespace gd = grasp_tool::detail;

TEST(SearchLocal, ClimbEndsAtALocalOptimumOfTheOneAndTwoContactMoves) {
  for (const char* name : {"hammer", "048_hammer"}) {
    SCOPED_TRACE(name);
    const gt::GraspObject o = search_test_object(name, 40);
    const gt::GraspProblem gp = search_test_problem(o, 0.5);
    const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
    gd::Shared sh = gd::make_shared_state(sp);
    gd::init_base_directions(sh);
    gd::LocalWorkspace lw;
    gt::GraspWorkspace ws;
    for (int task = 0; task < 4; ++task) {
      gd::RunControl control;
      control.start = std::chrono::steady_clock::now();
      control.budget = 1000000;
      gd::Rng rng(11, gd::kLocal, static_cast<std::uint64_t>(task));
      std::vector<int> g(3);
      ASSERT_TRUE(gd::random_grasp(sp, rng, g.data()));
      lw.reset(sh);
      gd::TaskResult out;
      gd::LocalSearch ls(sh, lw, control, rng, 1000000, false, out);
      ls.begin(g, nullptr);
      ls.climb();
      const std::vector<int> cur = ls.current();
      const gt::GraspQuality q = ls.current_quality();
      ASSERT_TRUE(gt::qualifies(q)) << "task " << task;
      EXPECT_NEAR(gt::evaluate_grasp(gp, cur.data(), 3, ws).epsilon, q.epsilon, 1e-12);
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < sh.K; ++k) {
          std::vector<int> h = cur;
          h[static_cast<std::size_t>(i)] = k;
          if (!sp.grasp_ok(h.data())) continue;
          const gt::GraspQuality r = gt::evaluate_grasp(gp, h.data(), 3, ws);
          if (r.force_closure) ASSERT_LE(r.epsilon, q.epsilon + 1e-12) << "contact " << i << " to " << k;
        }
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < sh.K; ++k)
          for (int k2 = k + 1; k2 < sh.K; ++k2) {
            std::vector<int> h = cur;
            h[static_cast<std::size_t>((i + 1) % 3)] = k;
            h[static_cast<std::size_t>((i + 2) % 3)] = k2;
            if (!sp.grasp_ok(h.data())) continue;
            const gt::GraspQuality r = gt::evaluate_grasp(gp, h.data(), 3, ws);
            if (r.force_closure) ASSERT_LE(r.epsilon, q.epsilon + 1e-12) << "pair " << k << " " << k2;
          }
    }
  }
}

TEST(SearchLocal, RunStopsAtItsBudget) {
  const gt::GraspObject o = search_test_object("tweezers", 300);
  const gt::GraspProblem gp = search_test_problem(o, 0.3);
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
  gd::Shared sh = gd::make_shared_state(sp);
  gd::init_base_directions(sh);
  gd::LocalWorkspace lw;
  lw.reset(sh);
  gd::RunControl control;
  control.start = std::chrono::steady_clock::now();
  control.budget = 200;
  gd::Rng rng(2, gd::kLocal, 0);
  std::vector<int> g(3);
  ASSERT_TRUE(gd::random_grasp(sp, rng, g.data()));
  gd::TaskResult out;
  gd::LocalSearch ls(sh, lw, control, rng, 200, false, out);
  ls.run(g, nullptr);
  EXPECT_GE(out.evaluations, 200);
  EXPECT_LE(out.evaluations, 201);  // a task may finish one evaluation past its share
  EXPECT_EQ(control.evaluations.load(), out.evaluations);
  ASSERT_FALSE(out.optima.empty());
  for (std::size_t r = 1; r < out.optima.size(); ++r)
    EXPECT_GE(out.optima[r - 1].quality.epsilon, out.optima[r].quality.epsilon);
}

// normalise_ggl against the former implementation (sorted copies of the index lists as keys):
// rows with repeated contact sets in other orders, tied scores, non-qualifying rows, 2..6
// contacts; the same rows, in the same order, with the same index order, and the dropped
// row's buffer in the spare.
TEST(GglUpkeep, NormaliseMatchesSortedCopies) {
  auto sorted = [](std::vector<int> v) {
    std::sort(v.begin(), v.end());
    return v;
  };
  auto reference = [&](std::vector<gt::GraspRecord> rows, gt::GraspType type, std::size_t size) {
    std::sort(rows.begin(), rows.end(), [&](const gt::GraspRecord& a, const gt::GraspRecord& b) {
      const double sa = gd::score_of(a.quality, type), sb = gd::score_of(b.quality, type);
      if (sa != sb) return sa > sb;
      return sorted(a.indices) < sorted(b.indices);
    });
    std::vector<gt::GraspRecord> out;
    std::vector<std::vector<int>> keys;
    for (auto& r : rows) {
      if (out.size() >= size) break;
      std::vector<int> key = sorted(r.indices);
      if (std::find(keys.begin(), keys.end(), key) != keys.end()) continue;
      keys.push_back(key);
      out.push_back(r);
    }
    return out;
  };
  std::mt19937 rng(5);
  int dropped_with_spare = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const int n = 2 + trial % 5;
    const gt::GraspType type = trial % 2 ? gt::GraspType::Power : gt::GraspType::Precision;
    std::vector<gt::GraspRecord> rows(static_cast<std::size_t>(5 + rng() % 40));
    for (auto& r : rows) {
      for (int i = 0; i < n; ++i) r.indices.push_back(static_cast<int>(rng() % 9));  // repeats
      r.quality.force_closure = rng() % 5 != 0;
      r.quality.epsilon = 0.1 * static_cast<double>(rng() % 4);  // ties
      r.quality.precision = 0.5 * static_cast<double>(rng() % 3);
    }
    const std::size_t size = 1 + rng() % 20;
    const auto want = reference(rows, type, size);
    gt::GraspRecord spare;
    gd::normalise_ggl(rows, type, size, &spare);
    ASSERT_EQ(rows.size(), want.size()) << "trial " << trial;
    for (std::size_t r = 0; r < rows.size(); ++r) {
      EXPECT_EQ(rows[r].indices, want[r].indices) << "trial " << trial << " row " << r;
      EXPECT_EQ(rows[r].quality.epsilon, want[r].quality.epsilon);
      EXPECT_EQ(rows[r].quality.force_closure, want[r].quality.force_closure);
    }
    if (spare.indices.capacity() >= static_cast<std::size_t>(n)) ++dropped_with_spare;
  }
  EXPECT_GT(dropped_with_spare, 100);  // most trials drop rows: their buffers come back
}
