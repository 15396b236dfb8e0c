// Tests of search_local.hpp: a climb ends at a local optimum of its moves (checked by brute
// force over every one-contact and two-contact replacement on a small sample), and a run
// respects its budget.
#include "search_local.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>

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
