// The default strategy's orchestration (docs/search.md): a random seeding GGL (phase 1),
// independent iterated local searches from its best distinct rows (phase 2,
// search_local.hpp), then for 3-contact power grasps (L1) an anchor sweep in rounds (phase 3),
// with the budget split between the phases. The moves' bounds live in search_directions.hpp,
// the pair enumeration in search_pairs.hpp.
//
// Determinism: tasks (seeding, local, sweep) are fixed in number and budget, each uses its
// own random stream (seed, phase, task) and its own workspace, and results are reduced in
// task order, so the result does not depend on the thread count or scheduling.
#include "search_detail.hpp"
#include "search_directions.hpp"
#include "search_local.hpp"
#include "search_precision.hpp"
#include "search_tasks.hpp"
#include "thread_count.hpp"

#include <omp.h>

#include <algorithm>

namespace grasp_tool::detail {
namespace {

constexpr int kSeedTasks = 32;
constexpr int kSweepTasks = 16;    // anchor-sweep tasks per round (phase 3)
constexpr int kSweepRounds = 8;    // sweep rounds (the incumbent is shared between rounds)
// Share of the evaluation budget for the sweep (the seeding takes 10%, the local searches the
// rest). 0.6 starved the local searches on the screwdrivers, whose anchors mostly end at the
// evaluation cap: docs/search.md, "Budget split".
constexpr double kSweepShare = 0.3;
constexpr std::int64_t kEvaluationsPerAnchor = 32;  // anchors swept = budget / this
constexpr std::int64_t kMinAnchors = 256;
constexpr int kSeedKeep = 16;       // rows kept per seeding task
// Precision under L1: each step of the bisection of power searches (search_precision.hpp)
// gets budget / kPrecisionSteps evaluations (its share: SearchOptions::precision_share).
constexpr std::int64_t kPrecisionSteps = 16;

/// One seeding task: random feasible grasps, the best kSeedKeep qualifying kept. Grasps whose
/// bound over the coordinate directions cannot enter the full table are not evaluated.
void seed_task(const Shared& sh, RunControl& control, std::uint64_t seed, int task,
               std::int64_t budget, bool master, GraspWorkspace& ws, TaskResult& out) {
  Rng rng(seed, kSeeding, static_cast<std::uint64_t>(task));
  const int n = sh.n;
  std::vector<int> g(static_cast<std::size_t>(n));
  // The table's rows are allocated here, once (kSeedKeep + 1 index buffers), so that filling
  // it costs no allocation per evaluation either.
  GraspRecord spare;
  out.optima.reserve(kSeedKeep + 1);
  std::vector<std::vector<int>> buffers(kSeedKeep + 1);
  for (auto& b : buffers) b.reserve(static_cast<std::size_t>(n));
  const std::int64_t max_draws = 20 * budget + 100;
  int failed = 0;
  for (std::int64_t d = 0; d < max_draws && out.evaluations < budget; ++d) {
    if (control.poll(master)) break;
    if (!random_grasp(*sh.problem, rng, g.data())) {
      if (++failed > 100) break;
      continue;
    }
    const bool full = static_cast<int>(out.optima.size()) >= kSeedKeep;
    if (full && sh.type == GraspType::Power) {
      double b = std::numeric_limits<double>::infinity();
      for (std::size_t s = 0; s < sh.base_dirs.size(); ++s) {
        const double* col = sh.base_support.data() + static_cast<std::ptrdiff_t>(s) * sh.K;
        double v = sh.linf ? 0.0 : -std::numeric_limits<double>::infinity();
        for (int i = 0; i < n; ++i) v = sh.linf ? v + col[g[static_cast<std::size_t>(i)]]
                                                : std::max(v, col[g[static_cast<std::size_t>(i)]]);
        b = std::min(b, v);
      }
      if (b <= out.optima.back().quality.epsilon) {
        ++out.pruned;
        continue;
      }
    }
    const GraspQuality q = evaluate_grasp(sh.problem->grasp_problem(), g.data(), n, ws);
    ++out.evaluations;
    control.evaluations.fetch_add(1, std::memory_order_relaxed);
    if (!qualifies(q)) continue;
    ++out.force_closure;
    // The row is built in `spare`, whose index buffer comes back from the row normalise_ggl
    // drops: a full table takes new rows without allocating.
    if (spare.indices.capacity() < g.size() && !buffers.empty()) {
      spare.indices.swap(buffers.back());
      buffers.pop_back();
    }
    spare.indices.assign(g.begin(), g.end());
    spare.quality = q;
    if (full && !ggl_before(spare, out.optima.back(), sh.type)) continue;
    out.optima.push_back(std::move(spare));
    spare = GraspRecord{};
    normalise_ggl(out.optima, sh.type, kSeedKeep, &spare);
  }
}

}  // namespace

SearchResult run_default(const SearchProblem& problem, const SearchOptions& options,
                         RunControl& control) {
  Shared sh = make_shared_state(problem);

  const bool timed_only = options.max_evaluations == 0 && options.max_seconds > 0;
  // Precision under L1 may spend what a power search spends (its seeding runs power searches).
  const bool seeded_precision = sh.exact_precision && sh.n >= 3 && options.precision_share > 0;
  // 4-contact power grasps under L1 get the 3-contact budget too: at 4000 evaluations their
  // runs were 1.8-10.4% below (mean of 3 seeds) the best of 4000-16000-evaluation runs on 6
  // development objects (docs/search.md, "Budget semantics").
  const bool four_power = sh.n == 4 && sh.type == GraspType::Power && !sh.linf;
  const bool power_budget = sweep_applies(sh) || four_power || (seeded_precision && sh.n == 3);
  const std::int64_t budget = options.max_evaluations > 0 ? options.max_evaluations
                                                         : (power_budget ? 16000 : 4000);
  control.budget = budget;
  control.progress_in_time = timed_only;
  const int threads = detail::thread_count(options.threads, "threads");
  const std::size_t ggl_size = options.ggl_size > 0 ? static_cast<std::size_t>(options.ggl_size) : 64;

  init_base_directions(sh);

  SearchResult result;
  result.stats.threads = threads;
  // Adds a task's counters to the result and its grasps to the GGL (in task order).
  auto absorb = [&](TaskResult& t) {
    result.stats.force_closure += t.force_closure;
    result.stats.pruned += t.pruned;
    for (auto& r : t.optima) result.ggl.push_back(std::move(r));
  };
  auto rethrow = [](const std::vector<TaskResult>& tasks) { rethrow_task_error(tasks); };

  // Phase 1: the seeding GGL.
  const std::int64_t seed_budget = std::max<std::int64_t>(
      kSeedTasks, static_cast<std::int64_t>(static_cast<double>(budget) * options.seed_fraction));
  std::vector<TaskResult> seeds(kSeedTasks);
  {
    std::vector<GraspWorkspace> ws(static_cast<std::size_t>(threads));
    parallel_tasks(seeds, threads, control, [&](int t, int thread) {
      const std::int64_t b = seed_budget / kSeedTasks + (t < seed_budget % kSeedTasks ? 1 : 0);
      seed_task(sh, control, options.seed, t, b, thread == 0, ws[static_cast<std::size_t>(thread)],
                seeds[static_cast<std::size_t>(t)]);
    });
  }
  rethrow(seeds);
  std::vector<GraspRecord>& ggl = result.ggl;
  std::int64_t used = 0;
  for (auto& t : seeds) {
    used += t.evaluations;
    absorb(t);
  }
  result.stats.seed_evaluations = used;
  // Precision under L1: seeds from the force-closure grasps of power searches over prefixes
  // of the samples sorted by wrench norm (search_precision.hpp).
  if (seeded_precision && !control.stop) {
    const std::int64_t share =
        timed_only ? std::numeric_limits<std::int64_t>::max() / 4
                   : static_cast<std::int64_t>(options.precision_share * static_cast<double>(budget));
    const std::int64_t step = timed_only ? 1000 : std::max<std::int64_t>(kSeedTasks, budget / kPrecisionSteps);
    PrecisionSeeds ps = precision_seeds(problem, options, control, share, step, ggl);
    used += ps.evaluations;
    result.stats.force_closure += ps.force_closure;
    result.stats.pruned += ps.pruned;
    for (auto& r : ps.rows) ggl.push_back(std::move(r));
  }
  normalise_ggl(ggl, sh.type, std::max<std::size_t>(ggl_size, static_cast<std::size_t>(options.starts)));
  auto best_value = [&]() {
    return ggl.empty() ? std::numeric_limits<double>::quiet_NaN() : objective_value(ggl.front().quality, sh.type);
  };
  result.history.push_back(best_value());
  control.report();

  // Directions every local search starts with: the axes and the weakest-facet normals of
  // the best GGL rows (deterministic: the GGL is).
  add_ggl_directions(sh, ggl);

  // Phase 3 (3 contacts, power, L1): the anchor sweep from the best grasp found, in rounds:
  // every round's tasks start from the best grasp of the rounds before (reduced in task
  // order), so the threshold rises and later anchors are cheap to rule out. It gets
  // kSweepShare of the budget and budget / kEvaluationsPerAnchor anchors (a seeded
  // permutation of the allowed samples); a time budget alone sweeps every sample.
  const int M = options.starts;
  const bool sweep_on = sweep_applies(sh);
  const std::int64_t sweep_budget =
      !sweep_on ? 0
                : (timed_only ? std::numeric_limits<std::int64_t>::max() / 4
                              : static_cast<std::int64_t>(kSweepShare * static_cast<double>(budget)));
  std::vector<LocalWorkspace> lws(static_cast<std::size_t>(threads));
  int tasks_done = 0;
  auto run_sweep = [&]() {
    const int T = kSweepTasks;
    std::vector<int> order(problem.allowed_samples());
    {
      Rng rng(options.seed, kSweep, std::uint64_t{1} << 40);
      for (std::size_t a = order.size(); a > 1; --a)
        std::swap(order[a - 1], order[static_cast<std::size_t>(rng.below(static_cast<int>(a)))]);
      // At most one anchor per sweep evaluation: an anchor's pair move costs its enumeration
      // even when it evaluates nothing (256 anchors on a 20000-sample set took 40 s with
      // budget=50).
      if (!timed_only)
        order.resize(std::min<std::size_t>(
            order.size(), static_cast<std::size_t>(std::min<std::int64_t>(
                              sweep_budget, std::max<std::int64_t>(kMinAnchors, budget / kEvaluationsPerAnchor)))));
    }
    std::int64_t sweep_used = 0;
    const int rounds = kSweepRounds;
    const std::size_t per_round = (order.size() + rounds - 1) / rounds;
    for (int round = 0; round < rounds && !control.stop && !ggl.empty(); ++round) {
      const std::size_t lo = std::min(order.size(), per_round * static_cast<std::size_t>(round));
      const std::size_t hi = std::min(order.size(), per_round * static_cast<std::size_t>(round + 1));
      if (lo >= hi) break;
      const GraspRecord inc = ggl.front();
      const std::int64_t share = std::max<std::int64_t>(1, (sweep_budget - sweep_used) / ((rounds - round) * T));
      std::vector<TaskResult> sw(static_cast<std::size_t>(T));
      parallel_tasks(sw, threads, control, [&](int s, int thread) {
        std::vector<int> anchors;
        for (std::size_t a = lo + static_cast<std::size_t>(s); a < hi; a += static_cast<std::size_t>(T))
          anchors.push_back(order[a]);
        if (anchors.empty()) return;
        Rng rng(options.seed, kSweep, static_cast<std::uint64_t>(round * T + s));
        LocalWorkspace& lw = lws[static_cast<std::size_t>(thread)];
        lw.reset(sh);
        LocalSearch ls(sh, lw, control, rng, share, thread == 0, sw[static_cast<std::size_t>(s)]);
        ls.sweep(inc.indices, inc.quality, anchors.data(), static_cast<int>(anchors.size()));
      });
      rethrow(sw);
      tasks_done += T;
      for (auto& t : sw) {
        sweep_used += t.evaluations;
        absorb(t);
      }
      normalise_ggl(ggl, sh.type, std::max<std::size_t>(ggl_size, static_cast<std::size_t>(M)));
      result.history.push_back(best_value());
      control.report();
    }
  };

  // Phase 2: local searches, in rounds of `starts` tasks (one round for an evaluation
  // budget; rounds repeat until the deadline for a time budget alone, after the sweep).
  const std::int64_t local_budget =
      std::max<std::int64_t>(budget - used - (timed_only ? 0 : sweep_budget), M);
  for (int round = 0; !control.stop; ++round) {
    std::vector<TaskResult> local(static_cast<std::size_t>(M));
    parallel_tasks(local, threads, control, [&](int s, int thread) {
      const int task = round * M + s;
      Rng rng(options.seed, kLocal, static_cast<std::uint64_t>(task));
      LocalWorkspace& lw = lws[static_cast<std::size_t>(thread)];
      lw.reset(sh);
      const std::int64_t b = local_budget / M + (s < local_budget % M ? 1 : 0);
      LocalSearch ls(sh, lw, control, rng, b, thread == 0, local[static_cast<std::size_t>(s)]);
      if (round == 0 && static_cast<std::size_t>(s) < ggl.size()) {
        ls.run(ggl[static_cast<std::size_t>(s)].indices, &ggl[static_cast<std::size_t>(s)].quality);
      } else {
        std::vector<int> g(static_cast<std::size_t>(sh.n));
        if (random_grasp(problem, rng, g.data())) ls.run(g, nullptr);
      }
    });
    rethrow(local);
    tasks_done += M;
    for (auto& t : local) {
      absorb(t);
      normalise_ggl(ggl, sh.type, std::max<std::size_t>(ggl_size, static_cast<std::size_t>(M)));
      result.history.push_back(best_value());
    }
    ++result.stats.generations;
    control.report();
    if (round == 0 && sweep_on) run_sweep();
    if (!timed_only) break;
  }
  result.stats.tasks = kSeedTasks + tasks_done;
  normalise_ggl(ggl, sh.type, ggl_size);
  return result;
}

}  // namespace grasp_tool::detail
