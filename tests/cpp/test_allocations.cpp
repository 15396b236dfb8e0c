// The hot-path entries beyond evaluate_grasp (test_quality) and convex_hull (test_hull) with
// the malloc-seeing counter: what allocates nothing after warm-up is asserted; for the calls
// that allocate by design (a search, a region set) the count is printed and what must not
// grow with the work done is asserted (no allocation per evaluation).
#include <gtest/gtest.h>

#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/contact_regions.hpp"
#include "grasp_tool/quality.hpp"
#include "grasp_tool/search.hpp"
#include "grasp_tool/wrench_space.hpp"

#include <cstdio>
#include <random>
#include <vector>

#include "malloc_counter.hpp"

using namespace grasp_tool;

namespace {

const GraspObject& hammer() {
  static const GraspObject o = [] {
    ObjectOptions oo;
    oo.samples = 1200;
    oo.seed = 4;
    return builtin_object("hammer", oo);
  }();
  return o;
}

WrenchSpaceOptions options(GwsType gws = GwsType::L1) {
  WrenchSpaceOptions wo;
  wo.torque_scale = hammer().radius;
  wo.gws = gws;
  return wo;
}

SearchOptions one_thread(std::int64_t budget, std::uint64_t seed) {
  SearchOptions so;
  so.seed = seed;
  so.threads = 1;
  so.max_evaluations = budget;
  return so;
}

template <class F>
long allocations_of(F&& f) {
  const long before = g_allocations.load();
  f();
  return g_allocations.load() - before;
}

}  // namespace

TEST(Allocations, PrimitiveWrenchesIntoAReusedMatrix) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  const auto& s = hammer().samples;
  WrenchMatrix out;
  const Eigen::VectorXd mu = Eigen::VectorXd::Constant(1, 0.5);
  const Eigen::VectorXd f = Eigen::VectorXd::Ones(4);
  auto run = [&] {
    for (int r = 0; r < 200; ++r)
      primitive_wrenches(s.points.middleCols(r, 4), s.normals.middleCols(r, 4), mu, f, 8,
                         hammer().radius, Eigen::Vector3d::Zero(), out);
  };
  run();  // warm-up
  EXPECT_EQ(allocations_of(run), 0);
}

TEST(Allocations, EvaluateContactsIntoAReusedResult) {
  // The live assistance's call: 2..4 contacts, mu 0 and 0.5, a contact twice (rank < 6), all
  // pushing (the documented condition), L1 and L-infinity.
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  const auto& s = hammer().samples;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> U(0, static_cast<int>(s.points.cols()) - 1);
  for (GwsType gws : {GwsType::L1, GwsType::LInfinity})
    for (int n = 2; n <= 4; ++n)
      for (double mu : {0.0, 0.5}) {
        std::vector<Contacts> frames(60);
        for (std::size_t k = 0; k < frames.size(); ++k) {
          Contacts& c = frames[k];
          c.positions.resize(3, n);
          c.normals.resize(3, n);
          int first = 0;
          for (int i = 0; i < n; ++i) {
            const int j = (k % 3 == 0 && i == n - 1) ? first : U(rng);  // every third: twice
            if (i == 0) first = j;
            c.positions.col(i) = s.points.col(j);
            c.normals.col(i) = s.normals.col(j);
          }
          c.mu = Eigen::VectorXd::Constant(1, mu);
          c.normal_forces = Eigen::VectorXd::Constant(n, 0.5 + 0.01 * static_cast<double>(k));
        }
        GraspWorkspace ws;
        ContactQuality out;
        const WrenchSpaceOptions wo = options(gws);
        auto run = [&] {
          for (const Contacts& c : frames) evaluate_contacts(c, wo, ws, out);
        };
        run();  // warm-up
        EXPECT_EQ(allocations_of(run), 0) << n << " contacts, mu " << mu;
      }
}

TEST(Allocations, BatchEvaluationIntoReusedResults) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  const GraspProblem gp(hammer().samples.points, hammer().samples.normals, 0.5, options());
  std::mt19937 rng(8);
  std::uniform_int_distribution<int> U(0, gp.num_samples() - 1);
  GraspIndexMatrix g(600, 3);
  for (Eigen::Index i = 0; i < g.size(); ++i) g(i) = U(rng);
  std::vector<GraspQuality> results;
  std::vector<GraspWorkspace> workspaces;
  for (int threads : {1, 2}) {
    auto run = [&] { evaluate_grasps(gp, g, threads, results, workspaces); };
    run();  // warm-up (and the OpenMP runtime's own start-up)
    run();
    const long a = allocations_of(run);
    std::printf("[ alloc    ] evaluate_grasps of 600 grasps, %d thread(s), reused buffers: %ld\n", threads, a);
    EXPECT_EQ(a, 0) << threads << " thread(s)";
  }
}

namespace {

// A search allocates its problem-sized buffers and its result; what it must not do is
// allocate per evaluation: the count may not grow with the budget.
void expect_no_allocation_per_evaluation(GwsType gws, std::int64_t small, std::int64_t large,
                                         std::int64_t evaluations_per_allocation) {
  const GraspProblem gp(hammer().samples.points, hammer().samples.normals, 0.5, options(gws));
  const SearchProblem sp(gp, 3, GraspType::Power);
  long count[2] = {0, 0};
  std::int64_t evaluations[2] = {0, 0};
  for (int b = 0; b < 2; ++b) {
    const SearchOptions so = one_thread(b ? large : small, 3);
    optimize_grasp(sp, so);  // warm-up of any lazily built state
    SearchResult r;
    count[b] = allocations_of([&] { r = optimize_grasp(sp, so); });
    evaluations[b] = r.stats.evaluations;
  }
  std::printf("[ alloc    ] optimize_grasp (%s, 1 thread): %ld allocations for %lld evaluations, "
              "%ld for %lld\n", gws == GwsType::L1 ? "L1" : "L-infinity", count[0],
              static_cast<long long>(evaluations[0]), count[1], static_cast<long long>(evaluations[1]));
  EXPECT_GT(evaluations[1], 2 * evaluations[0]);
  // At most one allocation per `evaluations_per_allocation` extra evaluations (a growing
  // result list, say).
  EXPECT_LE(count[1] - count[0], (evaluations[1] - evaluations[0]) / evaluations_per_allocation);
}

}  // namespace

// Issue 18: GCC -O3, 1 thread, before the fix 25632 allocations for 1787 evaluations and
// 54210 for 6089 (about 6.6 per extra evaluation: a temporary per step of Gilbert's
// algorithm for every grasp that is not force closure, sorted copies of index lists in the
// GGL upkeep, a vector per kick); after it 2188 and 2209 (docs/reliability.md).
TEST(Allocations, SearchDoesNotAllocatePerEvaluation) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  expect_no_allocation_per_evaluation(GwsType::L1, 2000, 8000, 100);
}

// Issue 18: under L-infinity the evaluator itself allocated: linf_points (quality.cpp) resized
// its Minkowski-sum point sets to each grasp's vertex count and Eigen reallocates at every
// size change; they are capacity buffers now. Small budgets: past the first few hundred
// evaluations an L-infinity evaluation here costs tens of milliseconds, so the L1 test's
// budgets took minutes; these take a few seconds. GCC -O3, 1 thread: before the fix 2001
// allocations for 100 evaluations and 2025 for 300 (+24, 0.12 per extra evaluation),
// after it 1998 and 2006 (+8: the hull workspace's buffers growing to the largest hull the
// search meets, 4 allocations counted twice, not one per evaluation). Hence the bound of 1
// per 20 extra evaluations (10 here), where the L1 test allows 1 per 100 over 4300.
TEST(Allocations, SearchDoesNotAllocatePerEvaluationLInfinity) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  expect_no_allocation_per_evaluation(GwsType::LInfinity, 100, 300, 20);
}

TEST(Allocations, ContactRegionsPerCall) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  const GraspProblem gp(hammer().samples.points, hammer().samples.normals, 0.5, options());
  const SearchProblem sp(gp, 3, GraspType::Power);
  const SearchResult r = optimize_grasp(sp, one_thread(3000, 1));
  ASSERT_TRUE(r.found);
  contact_regions(sp, r.best.indices);  // warm-up
  ContactRegionsResult regions;
  const long a = allocations_of([&] { regions = contact_regions(sp, r.best.indices); });
  std::size_t samples = 0;
  for (const ContactRegion& c : regions.regions) samples += c.samples.size();
  std::printf("[ alloc    ] contact_regions (3 regions, %zu samples): %ld allocations per call\n", samples, a);
  EXPECT_GT(samples, 3u);
}
