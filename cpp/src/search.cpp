// Search problem (constraints, precomputed tables), the GGL ordering, random feasible
// grasps, run control, and the optimize_grasp() entry point. The strategies live in
// search_paper.cpp and search_default.cpp.
#include "grasp_tool/search.hpp"

#include "check.hpp"
#include "knn_grid.hpp"
#include "search_certificate.hpp"
#include "search_detail.hpp"
#include "thread_count.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace grasp_tool {

using detail::fail;

SearchProblem::SearchProblem(const GraspProblem& problem, int contacts, GraspType type,
                             const GraspConstraints& constraints, int neighbors,
                             int threads)
    : problem_(problem), contacts_(contacts), type_(type), constraints_(constraints) {
  if (contacts < 2 || contacts > 6) fail("contacts", "an integer in 2..6", contacts);
  if (neighbors < 1) fail("neighbors", "an integer >= 1", neighbors);
  const double ap = constraints.max_aperture, sp = constraints.min_spacing;
  if (std::isnan(ap) || !(ap > 0)) fail("max_aperture", "a value > 0 (m) or infinity", ap);
  if (!std::isfinite(sp) || sp < 0) fail("min_spacing", "a finite value >= 0 (m)", sp);
  const int K = problem.num_samples();
  if (!constraints.allowed.empty() && static_cast<int>(constraints.allowed.size()) != K)
    fail("allowed", "a mask of " + std::to_string(K) + " entries (one per sample)",
         std::to_string(constraints.allowed.size()) + " entries");
  for (std::size_t b = 0; b < constraints.exclude.size(); ++b) {
    const auto& box = constraints.exclude[b];
    if (!box.min().allFinite() || !box.max().allFinite() ||
        (box.min().array() > box.max().array()).any()) {
      std::ostringstream got;
      got << "min (" << box.min().transpose() << ") max (" << box.max().transpose() << ")";
      fail("exclude[" + std::to_string(b) + "]", "a finite box with min <= max", got.str());
    }
  }

  limits_ = sp > 0 || std::isfinite(ap);
  min2_ = sp * sp;
  max2_ = std::isfinite(ap) ? ap * ap : std::numeric_limits<double>::infinity();
  const Eigen::Matrix3Xd& P = problem.points();
  allowed_.assign(static_cast<std::size_t>(K), 1);
  for (int k = 0; k < K; ++k) {
    if (!constraints.allowed.empty() && !constraints.allowed[static_cast<std::size_t>(k)])
      allowed_[static_cast<std::size_t>(k)] = 0;
    for (const auto& box : constraints.exclude)
      if (box.contains(P.col(k))) allowed_[static_cast<std::size_t>(k)] = 0;
    if (allowed_[static_cast<std::size_t>(k)]) allowed_list_.push_back(k);
  }

  const int m = problem.cone_edges();
  const WrenchMatrix& W = problem.sample_wrenches();
  wrench_norm_.resize(static_cast<std::size_t>(K));
  for (int k = 0; k < K; ++k) wrench_norm_[static_cast<std::size_t>(k)] =
      W.middleCols(static_cast<Eigen::Index>(k) * m, m).colwise().norm().maxCoeff();
  by_norm_ = allowed_list_;
  std::stable_sort(by_norm_.begin(), by_norm_.end(), [&](int a, int b) {
    return wrench_norm_[static_cast<std::size_t>(a)] < wrench_norm_[static_cast<std::size_t>(b)];
  });

  // k-nearest allowed neighbours (exact, through a grid: knn_grid.hpp).
  const int L = static_cast<int>(allowed_list_.size());
  knn_k_ = std::max(0, std::min(neighbors, L - 1));
  // k-nearest allowed neighbours (exact, a uniform grid; rows are independent, so the
  // parallel build gives the same table for any thread count).
  detail::knn_table(P, allowed_list_, knn_k_, knn_, detail::thread_count(threads, "threads"));
}

bool SearchProblem::grasp_ok(const int* idx) const {
  const int K = num_samples();
  for (int i = 0; i < contacts_; ++i) {
    if (idx[i] < 0 || idx[i] >= K || !is_allowed(idx[i])) return false;
    for (int j = 0; j < i; ++j)
      if (!pair_ok(idx[i], idx[j])) return false;
  }
  return true;
}

double objective_value(const GraspQuality& q, GraspType type) {
  return type == GraspType::Power ? q.epsilon : q.precision;
}

namespace detail {

namespace {
// The contact sets of two rows compared as their sorted index lists (lexicographically, a
// prefix first), without allocating for the search's 2..6 contacts: the GGL is normalised
// after every task, and sorted copies there were heap allocations per row.
int compare_sets(const std::vector<int>& a, const std::vector<int>& b) {
  constexpr std::size_t kMax = 6;
  if (a.size() <= kMax && b.size() <= kMax) {
    int x[kMax], y[kMax];
    std::copy(a.begin(), a.end(), x);
    std::copy(b.begin(), b.end(), y);
    std::sort(x, x + a.size());
    std::sort(y, y + b.size());
    if (std::lexicographical_compare(x, x + a.size(), y, y + b.size())) return -1;
    return std::lexicographical_compare(y, y + b.size(), x, x + a.size()) ? 1 : 0;
  }
  std::vector<int> sa = a, sb = b;
  std::sort(sa.begin(), sa.end());
  std::sort(sb.begin(), sb.end());
  return sa < sb ? -1 : (sb < sa ? 1 : 0);
}
}  // namespace

bool same_contact_set(const std::vector<int>& a, const std::vector<int>& b) {
  return compare_sets(a, b) == 0;
}

bool ggl_before(const GraspQuality& qa, const std::vector<int>& a, const GraspQuality& qb,
                const std::vector<int>& b, GraspType type) {
  const double sa = score_of(qa, type), sb = score_of(qb, type);
  if (sa != sb) return sa > sb;
  return compare_sets(a, b) < 0;
}

bool ggl_before(const GraspRecord& a, const GraspRecord& b, GraspType type) {
  return ggl_before(a.quality, a.indices, b.quality, b.indices, type);
}

void normalise_ggl(std::vector<GraspRecord>& rows, GraspType type, std::size_t size, GraspRecord* spare) {
  std::sort(rows.begin(), rows.end(),
            [type](const GraspRecord& a, const GraspRecord& b) { return ggl_before(a, b, type); });
  // In place: rows[0..kept) are the first rows of distinct contact sets, in order.
  std::size_t kept = 0;
  for (std::size_t r = 0; r < rows.size() && kept < size; ++r) {
    bool seen = false;
    for (std::size_t l = 0; l < kept && !seen; ++l) seen = same_contact_set(rows[l].indices, rows[r].indices);
    if (seen) continue;
    if (r != kept) std::swap(rows[kept], rows[r]);
    ++kept;
  }
  if (spare)  // a dropped row's index buffer, for the caller's next row
    for (std::size_t r = kept; r < rows.size(); ++r)
      if (rows[r].indices.capacity() > spare->indices.capacity()) std::swap(*spare, rows[r]);
  rows.erase(rows.begin() + static_cast<std::ptrdiff_t>(kept), rows.end());
}

bool random_grasp(const SearchProblem& problem, Rng& rng, int* out) {
  const std::vector<int>& allowed = problem.allowed_samples();
  const int L = static_cast<int>(allowed.size());
  const int n = problem.contacts();
  if (L < n) return false;
  for (int attempt = 0; attempt < 64; ++attempt) {
    bool ok = true;
    for (int i = 0; i < n && ok; ++i) {
      ok = false;
      for (int t = 0; t < 64 && !ok; ++t) {
        const int k = allowed[static_cast<std::size_t>(rng.below(L))];
        ok = true;
        for (int j = 0; j < i && ok; ++j) ok = problem.pair_ok(k, out[j]);
        if (ok) out[i] = k;
      }
    }
    if (ok) return true;
  }
  return false;
}

bool RunControl::poll(bool master) {
  if (stop.load(std::memory_order_relaxed)) return true;
  const bool timed = max_seconds > 0;
  const bool reporting = master && progress && *progress;
  if (!timed && !reporting) return false;
  const double t = elapsed();
  if (timed && t > max_seconds) {
    time_limited = true;
    stop = true;
    return true;
  }
  if (reporting && t - last_report >= 0.05) {
    last_report = t;
    report();
    return stop.load();
  }
  return false;
}

void RunControl::report(bool finished) {
  if (!progress || !*progress || cancelled) return;
  last_report = elapsed();
  std::int64_t total = progress_in_evaluations ? budget : progress_total;
  std::int64_t done = progress_in_evaluations ? evaluations.load() : progress_done.load();
  if (progress_in_time) {
    total = static_cast<std::int64_t>(max_seconds * 1000);
    done = static_cast<std::int64_t>(last_report * 1000);
  }
  done = finished ? total : std::min(done, total);
  if (!(*progress)(done, total)) {
    cancelled = true;
    stop = true;
  }
}

}  // namespace detail

SearchResult optimize_grasp(const SearchProblem& problem, const SearchOptions& options,
                            const SearchProgress& progress) {
  if (options.max_evaluations < 0)
    fail("max_evaluations", "an integer >= 0 (0: the strategy's default)", options.max_evaluations);
  if (std::isnan(options.max_seconds) || options.max_seconds < 0)
    fail("max_seconds", "a value >= 0 (0: no time limit)", options.max_seconds);
  if (options.ggl_size < 0) fail("ggl_size", "an integer >= 0", options.ggl_size);
  if (options.population < 2) fail("population", "an integer >= 2", options.population);
  if (options.generations < 0) fail("generations", "an integer >= 0", options.generations);
  if (!(options.mutation_probability >= 0 && options.mutation_probability <= 1))
    fail("mutation_probability", "a value in [0, 1]", options.mutation_probability);
  if (!(options.seed_fraction > 0 && options.seed_fraction < 1))
    fail("seed_fraction", "a value in (0, 1)", options.seed_fraction);
  if (options.starts < 1) fail("starts", "an integer >= 1", options.starts);
  if (!(options.precision_share >= 0 && options.precision_share < 1))
    fail("precision_share", "a value in [0, 1)", options.precision_share);
  if (std::isnan(options.certify_seconds) || options.certify_seconds < 0)
    fail("certify_seconds", "a value >= 0 (0: no time limit)", options.certify_seconds);
  if (options.certify) {
    const bool linf = problem.grasp_problem().options().gws == GwsType::LInfinity;
    if (problem.contacts() != 3 || problem.type() != GraspType::Power || linf)
      throw std::invalid_argument(
          "certify: the certificate covers 3-contact power grasps under the L1 GWS, got " +
          std::to_string(problem.contacts()) + " contacts, " +
          (problem.type() == GraspType::Power ? "power" : "precision") + ", " + (linf ? "Linf" : "L1"));
  }

  detail::RunControl control;
  control.start = std::chrono::steady_clock::now();
  control.max_seconds = options.max_seconds;
  control.progress = &progress;
  SearchResult result = options.strategy == SearchStrategy::Paper
                            ? detail::run_paper(problem, options, control)
                            : detail::run_default(problem, options, control);
  result.stats.evaluations = control.evaluations.load();
  result.stats.cancelled = control.cancelled.load();
  result.stats.time_limited = control.time_limited.load();
  result.stats.seconds = control.elapsed();
  result.found = !result.ggl.empty();
  if (!control.stop) control.report(true);
  if (options.certify) {
    detail::run_certificate(problem, options, control, result);
    result.stats.cancelled = control.cancelled.load();  // a cancel during the certificate too
  }
  result.found = !result.ggl.empty();
  if (result.found) result.best = result.ggl.front();
  if (options.certify && !control.stop) control.report(true);
  return result;
}

}  // namespace grasp_tool
