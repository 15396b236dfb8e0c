#pragma once
/// @file search.hpp
/// Optimal grasp search over a surface sample (docs/conventions.md, the paper's section 3.1):
/// the Grasp Generation List (GGL), the paper's genetic algorithm (`SearchStrategy::Paper`)
/// and the default strategy (`SearchStrategy::Default`, a parallel multi-start search with
/// exact best-response moves pruned by support-function bounds, then for 3-contact power
/// grasps an anchor sweep; see docs/search.md).
///
/// Usage (the pinocchio Model/Data split: the problem is const and shared, every thread
/// has its own workspace inside optimize_grasp):
/// @code
///   const GraspProblem gp(points, normals, mu, options);            // wrench_space.hpp
///   const SearchProblem sp(gp, 3, GraspType::Power, constraints);
///   SearchOptions so;  so.seed = 7;  so.threads = 2;
///   const SearchResult r = optimize_grasp(sp, so);
///   if (r.found) use(r.best.indices, r.best.quality.epsilon);
/// @endcode
///
/// Determinism: for an evaluation budget (max_evaluations) the result depends only on the
/// problem, the options and the seed, never on the thread count: the work is cut into
/// tasks fixed in advance, each task draws from its own random stream derived from
/// (seed, phase, task index), and results are reduced in task order. A time budget
/// (max_seconds) or a progress callback that cancels makes the result depend on timing.

#include "grasp_tool/export.hpp"
#include "grasp_tool/quality.hpp"
#include "grasp_tool/wrench_space.hpp"

#include <Eigen/Geometry>

#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

namespace grasp_tool {

/// What "best" means (docs/conventions.md).
enum class GraspType {
  Power,      ///< maximise epsilon among qualifying grasps
  Precision,  ///< minimise the precision measure (max |w| over W) among qualifying grasps
};

/// Search strategy.
enum class SearchStrategy {
  Paper,    ///< the published GA (docs/conventions.md), sequential, reproducible per seed
  Default,  ///< parallel multi-start best-response search (docs/search.md)
};

/// Gripper constraints; every grasp the search evaluates or returns respects them.
struct GraspConstraints {
  /// Largest allowed distance between two contacts (m); infinity = no limit.
  double max_aperture = std::numeric_limits<double>::infinity();
  /// Smallest allowed distance between two contacts (m); 0 = any distinct samples.
  double min_spacing = 0.0;
  /// Excluded regions: sample points inside any of these boxes (object frame, m, closed
  /// boxes) are never used as contacts.
  std::vector<Eigen::AlignedBox3d> exclude;
  /// Optional mask over the sample: empty (every sample allowed) or K entries, 0 = excluded.
  std::vector<std::uint8_t> allowed;
};

/// The const description of a search: a grasp problem, the number of contacts, what to
/// optimise and the constraints, with everything precomputed that the strategies share
/// (allowed samples, per-sample wrench norms, a k-nearest-neighbour graph of the sample).
/// Holds a copy of the GraspProblem, so it does not depend on the caller's lifetime.
class GRASP_TOOL_API SearchProblem {
 public:
  /// @param problem      sample, mu and wrench-space options.
  /// @param contacts     n, 2..6.
  /// @param type         power or precision.
  /// @param constraints  gripper constraints (validated: aperture > 0, spacing >= 0,
  ///                     boxes with min <= max, mask of size K).
  /// @param neighbors    k of the kNN graph, >= 1 (clamped to K - 1).
  /// @param threads      OpenMP threads of the kNN build; <= 0: omp_get_max_threads(). The
  ///                     graph does not depend on it.
  /// @throws std::invalid_argument naming the argument, the expected and the received value.
  SearchProblem(const GraspProblem& problem, int contacts, GraspType type,
                const GraspConstraints& constraints = GraspConstraints{}, int neighbors = 12,
                int threads = 0);

  const GraspProblem& grasp_problem() const { return problem_; }
  int contacts() const { return contacts_; }
  GraspType type() const { return type_; }
  const GraspConstraints& constraints() const { return constraints_; }
  int num_samples() const { return problem_.num_samples(); }
  /// Samples usable as contacts (mask and excluded boxes applied), ascending.
  const std::vector<int>& allowed_samples() const { return allowed_list_; }
  bool is_allowed(int k) const { return allowed_[static_cast<std::size_t>(k)] != 0; }
  /// max_j |w_kj| of sample k: for the L1 GWS the precision of a grasp is the largest of
  /// these over its contacts.
  double sample_wrench_norm(int k) const { return wrench_norm_[static_cast<std::size_t>(k)]; }
  /// Allowed samples sorted by sample_wrench_norm ascending (ties: by index).
  const std::vector<int>& samples_by_wrench_norm() const { return by_norm_; }
  /// The k nearest allowed samples of sample i (Euclidean, ascending distance, ties by index).
  const int* neighbors(int i) const {
    return knn_.data() + static_cast<std::ptrdiff_t>(i) * knn_k_;
  }
  int num_neighbors() const { return knn_k_; }
  /// True when samples a and b may be contacts of the same grasp (distinct, spacing and
  /// aperture respected).
  bool pair_ok(int a, int b) const {
    if (a == b) return false;
    if (!limits_) return true;
    const double d2 = (problem_.points().col(a) - problem_.points().col(b)).squaredNorm();
    return d2 >= min2_ && d2 <= max2_;
  }
  /// True when the n indices are allowed, pairwise distinct and respect the constraints.
  bool grasp_ok(const int* indices) const;

 private:
  GraspProblem problem_;
  int contacts_;
  GraspType type_;
  GraspConstraints constraints_;
  std::vector<std::uint8_t> allowed_;
  std::vector<int> allowed_list_;
  std::vector<double> wrench_norm_;
  std::vector<int> by_norm_;
  std::vector<int> knn_;
  int knn_k_ = 0;
  bool limits_ = false;  // an aperture or spacing limit is set
  double min2_ = 0.0, max2_ = std::numeric_limits<double>::infinity();
};

/// One grasp of a result: contact indices into the sample and their evaluation.
struct GraspRecord {
  std::vector<int> indices;  ///< n sample indices, in the order the strategy built them
  GraspQuality quality;      ///< evaluate_grasp() of those indices
};

/// Counters of a search.
struct SearchStats {
  std::int64_t evaluations = 0;    ///< evaluate_grasp() calls (FC or not)
  /// Of those, the random phase's: paper's initial population, default's seeding GGL.
  std::int64_t seed_evaluations = 0;
  std::int64_t force_closure = 0;  ///< of those, qualifying (force closure and condition 2)
  /// Candidate grasps decided without an evaluation: cut by a support-function bound or
  /// violating a constraint (they are never returned and do not count as evaluations).
  std::int64_t pruned = 0;
  std::int64_t infeasible = 0;     ///< candidates violating a constraint (paper: children)
  int generations = 0;             ///< paper: generations run; default: rounds
  std::int64_t children = 0;       ///< paper: children generated (2 per generation)
  int tasks = 0;                   ///< default: independent tasks of the fixed decomposition
  int threads = 1;                 ///< threads used
  double seconds = 0.0;            ///< wall time
  bool cancelled = false;          ///< stopped early by the progress callback
  bool time_limited = false;       ///< stopped early by max_seconds
};

/// Certificate of optimality over the sample (SearchOptions::certify; 3 contacts, power, L1):
/// after the search, a branch and bound over every allowed sample as an anchor (the smallest
/// sample of a triple), every pair of larger samples listed unless a support-function bound
/// (a true upper bound of epsilon) is at most the incumbent, candidates evaluated by
/// decreasing bound until none beats it. No caps on candidates or evaluations.
struct SearchCertificate {
  bool requested = false;  ///< certify was set
  bool complete = false;   ///< the branch and bound ran to its end (no time limit, no cancel)
  /// No qualifying grasp over the sample has epsilon above this (complete: the best's
  /// epsilon; incomplete: the larger of that and the bounds of the anchors not finished).
  double upper_bound = std::numeric_limits<double>::quiet_NaN();
  /// (upper_bound - best epsilon) / upper_bound: 0 when the best is proven optimal over the
  /// sample (also when no grasp has epsilon > 0), 1 when nothing was found but could exist.
  double gap = std::numeric_limits<double>::quiet_NaN();
  std::int64_t anchors = 0;       ///< allowed samples (anchors) to finish
  std::int64_t anchors_done = 0;  ///< anchors finished
  std::int64_t evaluations = 0;   ///< evaluate_grasp() calls of the certificate (not in stats)
  std::int64_t pairs = 0;         ///< candidate pairs the bounds left to rank
  bool improved = false;          ///< the certificate found a better grasp than the search
  double seconds = 0.0;           ///< wall time of the certificate
};

/// Result of optimize_grasp().
struct SearchResult {
  /// A qualifying grasp was found (false e.g. when the constraints leave no force-closure
  /// grasp within the budget); `best` is meaningful only when true.
  bool found = false;
  GraspRecord best;
  /// The Grasp Generation List at the end: qualifying grasps sorted best first (power:
  /// epsilon descending; precision: precision ascending; ties by sorted indices).
  /// Paper: the final population; default: the seeding GGL merged with the local optima.
  std::vector<GraspRecord> ggl;
  SearchStats stats;
  /// Best quality (epsilon or precision) so far, NaN before the first qualifying grasp.
  /// Paper: entry 0 after the initial population, then one per generation. Default: one
  /// after the seeding phase, then one per anchor-sweep round and one per round of local
  /// searches.
  std::vector<double> history;
  /// Set when SearchOptions::certify was (requested == true).
  SearchCertificate certificate;
};

/// Progress callback: (work done, total work) in evaluations, called from the calling
/// thread only (the master thread of the parallel region). Return false to cancel: the
/// search stops soon and returns the best found so far with stats.cancelled set.
using SearchProgress = std::function<bool(std::int64_t done, std::int64_t total)>;

/// Options of optimize_grasp(). Zero means "the strategy's default" for the budgets.
struct SearchOptions {
  SearchStrategy strategy = SearchStrategy::Default;
  std::uint64_t seed = 0;
  /// Evaluation budget (deterministic). 0: paper 100000 (a cap for its random phase; its
  /// schedule itself is fixed), default 16000 for 3-contact grasps under L1 (power: the ones
  /// with the anchor sweep; precision with precision_share > 0: the ones seeded by power
  /// searches) and 4-contact power grasps under L1, 4000 otherwise (docs/search.md).
  std::int64_t max_evaluations = 0;
  /// Wall-time budget in seconds (not deterministic); 0 = none.
  double max_seconds = 0.0;
  /// Threads for the default strategy; <= 0: omp_get_max_threads(). Paper is sequential.
  int threads = 0;
  /// Rows kept in the returned GGL; 0: paper = population, default = 64.
  int ggl_size = 0;

  // The paper's GA (docs/conventions.md).
  int population = 6;
  int generations = 40;
  double mutation_probability = 0.1;

  // The default strategy.
  /// Share of the evaluation budget spent on the random seeding GGL (0..1).
  double seed_fraction = 0.1;
  /// Independent local searches started from the best distinct GGL rows.
  int starts = 8;
  /// Precision grasps under L1: share of the evaluation budget (0..1) for the seeding by power
  /// searches over the samples sorted by wrench norm (docs/search.md, "Precision seeding");
  /// 0 turns it off (the search before issue 17: random seeding and precision moves only).
  double precision_share = 0.6;

  /// After the search, prove its best grasp optimal over the sample (or improve it) by an
  /// exhaustive branch and bound: SearchResult::certificate. Only for 3 contacts, power, L1.
  bool certify = false;
  /// Time limit of the certificate in seconds, from its start (0: none); when reached the
  /// certificate is incomplete and carries the bound reached so far.
  double certify_seconds = 0.0;
};

/// Runs a search. Every evaluated grasp respects the constraints, so every returned one
/// does too; returned grasps are force closure (and satisfy condition 2 when an external
/// wrench is set).
/// @throws std::invalid_argument for bad options (names the field, expected and got).
GRASP_TOOL_API SearchResult optimize_grasp(const SearchProblem& problem,
                                           const SearchOptions& options,
                                           const SearchProgress& progress = SearchProgress{});

/// Objective value of a quality for a grasp type: epsilon (power) or precision.
GRASP_TOOL_API double objective_value(const GraspQuality& q, GraspType type);

/// True when a grasp qualifies: force closure and condition 2.
inline bool qualifies(const GraspQuality& q) { return q.force_closure && q.external_ok; }

}  // namespace grasp_tool
