// The paper's genetic algorithm exactly as docs/conventions.md fixes it, kept as the
// baseline: random force-closure grasps fill a population (the GGL) of 6; each generation the
// two best rows are the parents, two children are made by single-point crossover at a random
// cut (each child its own cut; child 0 starts with parent 0's contacts, child 1 with parent
// 1's), with probability 0.1 one contact of a child is replaced by a random surface sample,
// children are kept only if force closure, the table is re-sorted and cut back to 6 (the
// two worst are dropped); 40 generations. Sequential: one random stream per seed.
#include "search_detail.hpp"

namespace grasp_tool::detail {

SearchResult run_paper(const SearchProblem& problem, const SearchOptions& options,
                       RunControl& control) {
  const GraspProblem& gp = problem.grasp_problem();
  const GraspType type = problem.type();
  const int n = problem.contacts();
  const std::size_t pop = static_cast<std::size_t>(options.population);
  control.budget = options.max_evaluations > 0 ? options.max_evaluations : 100000;
  control.progress_in_evaluations = false;
  control.progress_total = options.generations + 1;

  SearchResult result;
  result.stats.threads = 1;
  result.stats.tasks = 1;
  Rng rng(options.seed, kPaper, 0);
  GraspWorkspace ws;
  std::vector<GraspRecord>& table = result.ggl;
  auto by_quality = [type](const GraspRecord& a, const GraspRecord& b) {
    return score_of(a.quality, type) > score_of(b.quality, type);
  };
  auto evaluate = [&](const std::vector<int>& idx) {
    GraspQuality q = evaluate_grasp(gp, idx.data(), n, ws);
    control.evaluations.fetch_add(1, std::memory_order_relaxed);
    if (qualifies(q)) ++result.stats.force_closure;
    return q;
  };
  auto best_value = [&]() {
    return table.empty() ? std::numeric_limits<double>::quiet_NaN()
                         : objective_value(table.front().quality, type);
  };

  // Initial population: random grasps until `population` of them are force closure.
  std::vector<int> idx(static_cast<std::size_t>(n));
  int failed_draws = 0;
  while (table.size() < pop && control.evaluations.load() < control.budget &&
         !control.poll(true)) {
    if (!random_grasp(problem, rng, idx.data())) {
      if (++failed_draws > 100) break;  // the constraints leave (almost) no feasible grasp
      continue;
    }
    GraspQuality q = evaluate(idx);
    if (qualifies(q)) table.push_back({idx, q});
  }
  std::stable_sort(table.begin(), table.end(), by_quality);
  result.stats.seed_evaluations = control.evaluations.load();
  result.history.push_back(best_value());
  control.progress_done = 1;

  const std::vector<int>& allowed = problem.allowed_samples();
  for (int g = 0; g < options.generations && table.size() >= 2; ++g) {
    if (control.poll(true)) break;
    const std::vector<int> parents[2] = {table[0].indices, table[1].indices};
    for (int c = 0; c < 2; ++c) {
      const int cut = 1 + rng.below(n - 1);  // 1..n-1 contacts from the first parent
      std::vector<int> child(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i)
        child[static_cast<std::size_t>(i)] = parents[i < cut ? c : 1 - c][static_cast<std::size_t>(i)];
      if (rng.uniform() < options.mutation_probability)
        child[static_cast<std::size_t>(rng.below(n))] =
            allowed[static_cast<std::size_t>(rng.below(static_cast<int>(allowed.size())))];
      ++result.stats.children;
      if (control.evaluations.load() >= control.budget) break;
      // A child with a repeated contact or violating a constraint is not a valid grasp:
      // it is discarded like a non-force-closure one, without an evaluation.
      if (!problem.grasp_ok(child.data())) {
        ++result.stats.infeasible;
        continue;
      }
      GraspQuality q = evaluate(child);
      if (qualifies(q)) table.push_back({child, q});
    }
    std::stable_sort(table.begin(), table.end(), by_quality);
    if (table.size() > pop) table.resize(pop);
    ++result.stats.generations;
    result.history.push_back(best_value());
    control.progress_done = g + 2;
  }
  if (options.ggl_size > 0 && table.size() > static_cast<std::size_t>(options.ggl_size))
    table.resize(static_cast<std::size_t>(options.ggl_size));
  return result;
}

}  // namespace grasp_tool::detail
