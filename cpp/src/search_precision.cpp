// Precision seeding by bisection over the samples sorted by wrench norm (search_precision.hpp).
#include "search_precision.hpp"

#include <algorithm>
#include <limits>

namespace grasp_tool::detail {
namespace {

// Stop when the prefixes bracketing the optimum differ by less than this in largest norm
// (relative): the measure is at least f_max sqrt(1 + mu^2) for every grasp, so the grasps
// that compete often differ by 0.1% or less.
constexpr double kPrecisionTolerance = 1e-5;

/// Position (in `order`) of the grasp's sample with the largest norm: the grasp lies in the
/// prefix of that length + 1.
std::size_t prefix_of(const std::vector<int>& rank, const GraspRecord& r) {
  std::size_t p = 0;
  for (int k : r.indices) p = std::max(p, static_cast<std::size_t>(rank[static_cast<std::size_t>(k)]));
  return p + 1;
}

bool precision_before(const SearchProblem& problem, const GraspRecord& a, const GraspRecord& b) {
  double ma = 0, sa = 0, mb = 0, sb = 0;
  for (int k : a.indices) ma = std::max(ma, problem.sample_wrench_norm(k)), sa += problem.sample_wrench_norm(k);
  for (int k : b.indices) mb = std::max(mb, problem.sample_wrench_norm(k)), sb += problem.sample_wrench_norm(k);
  return ma < mb || (ma == mb && sa < sb);
}

}  // namespace

PrecisionSeeds precision_seeds(const SearchProblem& problem, const SearchOptions& options,
                               RunControl& control, std::int64_t budget, std::int64_t step_budget,
                               const std::vector<GraspRecord>& known) {
  PrecisionSeeds out;
  const std::vector<int>& order = problem.samples_by_wrench_norm();
  const int n = problem.contacts();
  const std::size_t A = order.size();
  if (static_cast<int>(A) < n || budget <= 0) return out;
  std::vector<int> rank(static_cast<std::size_t>(problem.num_samples()), -1);
  for (std::size_t i = 0; i < A; ++i) rank[static_cast<std::size_t>(order[i])] = static_cast<int>(i);
  auto norm_at = [&](std::size_t i) { return problem.sample_wrench_norm(order[i]); };

  // Prefix lengths: nothing was found in `lo` samples, the best grasp lies in `hi`.
  std::size_t lo = static_cast<std::size_t>(n - 1), hi = 0;
  for (const GraspRecord& g : known)
    if (qualifies(g.quality)) hi = hi == 0 ? prefix_of(rank, g) : std::min(hi, prefix_of(rank, g));
  GraspConstraints constraints = problem.constraints();
  // Without a known grasp the first step searches every allowed sample.
  std::size_t t = hi == 0 ? A : lo + (hi - lo) / 2;
  if (hi != 0 && (hi <= lo + 1 || norm_at(lo) >= (1.0 - kPrecisionTolerance) * norm_at(hi - 1))) return out;
  const std::int64_t base = control.evaluations.load();
  while (out.evaluations < budget && !control.stop) {
    constraints.allowed.assign(static_cast<std::size_t>(problem.num_samples()), 0);
    for (std::size_t i = 0; i < t; ++i) constraints.allowed[static_cast<std::size_t>(order[i])] = 1;
    const SearchProblem prefix(problem.grasp_problem(), n, GraspType::Power, constraints,
                               std::max(1, problem.num_neighbors()), options.threads);
    SearchOptions so = options;
    so.strategy = SearchStrategy::Default;
    so.max_evaluations = std::min(step_budget, budget - out.evaluations);
    so.max_seconds = 0;
    so.certify = false;
    so.ggl_size = 0;
    std::uint64_t mix = options.seed ^ (0x5EED0000ULL + static_cast<std::uint64_t>(out.steps));
    so.seed = splitmix64(mix);
    RunControl inner;
    inner.start = control.start;
    inner.max_seconds = control.max_seconds;  // the same deadline, measured from the same start
    const std::int64_t before = base + out.evaluations;
    const SearchProgress forward = [&](std::int64_t done, std::int64_t) {
      control.evaluations.store(before + done);
      return !control.poll(true);
    };
    inner.progress = &forward;
    SearchResult r = run_default(prefix, so, inner);
    out.evaluations += inner.evaluations.load();
    control.evaluations.store(base + out.evaluations);
    out.force_closure += r.stats.force_closure;
    out.pruned += r.stats.pruned;
    ++out.steps;
    if (inner.time_limited) control.time_limited = true;
    if (inner.stop) control.stop = true;  // a deadline or a cancel forwarded from control
    // The best grasp of this step by the precision order.
    const GraspRecord* best = nullptr;
    for (const GraspRecord& g : r.ggl)
      if (qualifies(g.quality) && (!best || precision_before(problem, g, *best))) best = &g;
    if (best) {
      hi = hi == 0 ? prefix_of(rank, *best) : std::min(hi, prefix_of(rank, *best));
      for (auto& g : r.ggl)
        if (qualifies(g.quality)) out.rows.push_back(std::move(g));
    } else if (hi == 0) {
      break;  // nothing over the whole set: the default phases take over
    } else {
      lo = std::max(lo, t);
    }
    if (hi <= lo + 1 || norm_at(lo) >= (1.0 - kPrecisionTolerance) * norm_at(hi - 1)) break;
    t = lo + (hi - lo) / 2;  // lo < t < hi
  }
  return out;
}

}  // namespace grasp_tool::detail
