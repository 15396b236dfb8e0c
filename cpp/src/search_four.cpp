// Seeding of the 4-contact power search from a 3-contact search (search_four.hpp).
#include "search_four.hpp"

#include "search_local.hpp"
#include "search_tasks.hpp"

#include <algorithm>

namespace grasp_tool::detail {

FourSeeds four_seeds(const Shared& sh, const SearchOptions& options, RunControl& control,
                     std::int64_t triple_budget, std::int64_t extend_budget, int count, int threads) {
  FourSeeds out;
  const SearchProblem& problem = *sh.problem;
  if (triple_budget <= 0 || count <= 0 || static_cast<int>(problem.allowed_samples().size()) < 4) return out;
  // The 3-contact problem: the same sample, friction, wrench options and constraints.
  const SearchProblem three(problem.grasp_problem(), 3, GraspType::Power, problem.constraints(),
                            std::max(1, problem.num_neighbors()), options.threads);
  SearchOptions so = options;
  so.strategy = SearchStrategy::Default;
  so.max_evaluations = triple_budget;
  so.max_seconds = 0;
  so.certify = false;
  so.ggl_size = 0;
  std::uint64_t mix = options.seed ^ 0x4F0C0000ULL;
  so.seed = splitmix64(mix);
  RunControl inner;
  inner.start = control.start;
  inner.max_seconds = control.max_seconds;  // the same deadline, measured from the same start
  const std::int64_t base = control.evaluations.load();
  const SearchProgress forward = [&](std::int64_t done, std::int64_t) {
    control.evaluations.store(base + done);
    return !control.poll(true);
  };
  inner.progress = &forward;
  const SearchResult r3 = run_default(three, so, inner);
  out.evaluations += inner.evaluations.load();
  control.evaluations.store(base + out.evaluations);
  out.force_closure += r3.stats.force_closure;
  out.pruned += r3.stats.pruned;
  if (inner.time_limited) control.time_limited = true;
  if (inner.stop) control.stop = true;  // a deadline or a cancel forwarded from control

  std::vector<const GraspRecord*> triples;  // r3.ggl is best first, without repeated sets
  for (const GraspRecord& g : r3.ggl)
    if (qualifies(g.quality) && static_cast<int>(triples.size()) < count) triples.push_back(&g);
  out.triples = static_cast<int>(triples.size());
  if (triples.empty() || control.stop) return out;

  std::vector<TaskResult> tasks(triples.size());
  std::vector<LocalWorkspace> lws(static_cast<std::size_t>(threads));
  parallel_tasks(tasks, threads, control, [&](int t, int thread) {
    Rng rng(options.seed, kFour, static_cast<std::uint64_t>(t));
    LocalWorkspace& lw = lws[static_cast<std::size_t>(thread)];
    lw.reset(sh);
    LocalSearch ls(sh, lw, control, rng, extend_budget, thread == 0, tasks[static_cast<std::size_t>(t)]);
    ls.extend(triples[static_cast<std::size_t>(t)]->indices, triples[static_cast<std::size_t>(t)]->quality);
  });
  rethrow_task_error(tasks);
  for (TaskResult& t : tasks) {
    out.evaluations += t.evaluations;
    out.force_closure += t.force_closure;
    out.pruned += t.pruned;
    for (GraspRecord& g : t.optima) out.rows.push_back(std::move(g));
  }
  return out;
}

}  // namespace grasp_tool::detail
