#pragma once
/// @file quality.hpp
/// Force closure (conditions 1 and 2) and the quality measures of docs/conventions.md:
/// power quality epsilon, precision quality, hull volume, rank, weakest direction; the fast
/// path that decides most grasps without a full hull; batch evaluation with OpenMP; the
/// value function of an operator's grasp.
///
/// Usage in a parallel search (the pinocchio Model/Data split):
/// @code
///   const GraspProblem problem(points, normals, mu, options);   // shared, const
///   GraspWorkspace ws;                                          // one per thread
///   GraspQuality q = evaluate_grasp(problem, indices, ws);       // allocates nothing after warm-up
/// @endcode
///
/// Definitions (tol = relative_tolerance * the scale of the last item):
/// - force_closure (condition 1): rank 6 and every facet of W has `b > tol`. Under
///   L-infinity it is decided on the L1 set (tol relative to the L1 scale): the origin is
///   interior to either set iff the primitive wrenches positively span R^6, so the two GWS
///   types agree on it exactly.
/// - external_ok (condition 2): every facet of the load's GWS (WrenchSpaceOptions::load_gws,
///   default the GWS) has `b - a.(-w_ext) > tol`.
/// - epsilon = min_k b_k when force closure, else 0 (no origin-centred ball fits in W).
/// - precision = max over the points of W of |w| (equals the maximum over hull vertices);
///   reported for every grasp, it is meaningful only for force-closure grasps. Under
///   L-infinity it is computed exactly by branch and bound over the contacts (the maximum
///   is at a sum of one point, 0 or an edge wrench, per contact), without the (m + 1)^n sums.
/// - the tolerance scale is the largest primitive wrench norm for condition 1, and the
///   precision of the load's GWS for condition 2.

#include "grasp_tool/export.hpp"
#include "grasp_tool/hull.hpp"
#include "grasp_tool/wrench_space.hpp"

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace grasp_tool {

/// Where the fast path decided a grasp (for statistics and tests).
enum class DecisionStage : std::uint8_t {
  Degenerate = 0,   ///< rank < 6 (no hull needed)
  ForceTest = 1,    ///< origin not strictly inside the 3-D hull of the force parts
  TorqueTest = 2,   ///< origin not strictly inside the 3-D hull of the torque parts
  /// Origin certified outside conv(W) by the 6-D distance test, or certified on its
  /// boundary by a supporting plane through it (e.g. a friction-antipodal contact pair).
  ExactTest = 3,
  FullHull = 4,     ///< decided from the full hull
  /// Decided by the polytope expanded towards its nearest facet (epsilon without the full
  /// hull; num_facets and volume are 0 then).
  NearestFacet = 5,
};

/// Result of one grasp evaluation; small and trivially copyable.
struct GraspQuality {
  bool force_closure = false;  ///< condition 1
  /// Condition 2 (true when no external wrench is set). Evaluated on every grasp.
  bool external_ok = true;
  double epsilon = 0.0;        ///< power quality (N), > 0 iff force closure
  double precision = 0.0;      ///< max |w| over W (N)
  double volume = 0.0;         ///< 6-volume of W (N^6); only with compute_volume and a hull
  /// min_k (b_k + a_k . w_ext): the radius of the largest ball around -w_ext in W when
  /// condition 2 holds (N); NaN when not computed (no external wrench, or the fast path
  /// certified -w_ext outside W without a hull).
  double external_margin = std::numeric_limits<double>::quiet_NaN();
  int rank = 0;                ///< rank of the wrench set, 0..6
  int num_facets = 0;          ///< facets of the hull, 0 when no hull was built
  DecisionStage stage = DecisionStage::FullHull;
  /// Unit outward normal a of the facet (of the GWS type's set) giving epsilon: the wrench direction the grasp
  /// resists least. Zero when not force closure.
  Wrench weakest_direction = Wrench::Zero();
};

/// Evaluation method.
enum class EvalMethod {
  /// Cheap necessary conditions and an exact distance test reject most grasps; epsilon of
  /// the others by a polytope expanded only towards the origin's nearest facet (the full
  /// hull only as a numerical fallback or when compute_volume is set). Epsilon agrees with
  /// the full hull's to 1e-12 * the wrench scale.
  Fast,
  FullHull,  ///< always build the full hull (the reference the fast path is tested against)
};

/// Counters of the fast path, accumulated in the workspace (reset with reset()).
struct GRASP_TOOL_API FastPathStats {
  std::int64_t evaluated = 0;
  std::int64_t degenerate = 0;
  std::int64_t rejected_force = 0;
  std::int64_t rejected_torque = 0;
  std::int64_t rejected_exact = 0;
  std::int64_t nearest_facet = 0;  ///< decided by the expanding polytope (no full hull)
  std::int64_t full_hull = 0;
  std::int64_t force_closure = 0;
  void reset() { *this = FastPathStats{}; }
  FastPathStats& operator+=(const FastPathStats& o);
};

/// Every buffer an evaluation needs (the pinocchio "Data"): wrench matrices, the hull
/// workspace and result, the distance test's buffers. One per thread; buffers grow to the
/// largest grasp seen and are then reused, so evaluations allocate nothing after warm-up.
class GRASP_TOOL_API GraspWorkspace {
 public:
  GraspWorkspace();
  ~GraspWorkspace();
  GraspWorkspace(GraspWorkspace&&) noexcept;
  GraspWorkspace& operator=(GraspWorkspace&&) noexcept;
  GraspWorkspace(const GraspWorkspace&) = delete;
  GraspWorkspace& operator=(const GraspWorkspace&) = delete;

  /// Counters of the evaluations made with this workspace.
  FastPathStats stats;
  /// The primitive wrenches of the last evaluation (6 x n m, column i*m + j), the L1 point
  /// set, under either GWS type: the L-infinity set is their Minkowski sum
  /// (minkowski_sum_wrenches()), which the evaluation forms only inside its full-hull path,
  /// in capacity buffers of its own that it does not hand out. A reference to the
  /// workspace's buffer, exactly n m columns: valid until the next evaluation with this
  /// workspace (which overwrites it, and reallocates it when n m changes), its move or its
  /// destruction; copy it to keep it.
  const WrenchMatrix& wrenches() const;
  /// The hull of the last evaluation that built one (the fast path often builds none).
  const HullResult& hull() const;

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// Quality of the grasp whose contacts are samples `indices` of the problem (F = f_max).
/// @param problem  the const problem.
/// @param indices  n >= 1 indices into the sample, each in [0, K); repeats allowed.
/// @param ws       this thread's workspace.
/// @param method   Fast (default) or FullHull; both give the same answers.
/// @throws std::invalid_argument for an index out of range or n == 0.
GRASP_TOOL_API GraspQuality evaluate_grasp(const GraspProblem& problem,
                                           const Eigen::Ref<const Eigen::VectorXi>& indices,
                                           GraspWorkspace& ws,
                                           EvalMethod method = EvalMethod::Fast);
/// Same, with the indices as a pointer and a count (for callers holding std::vector<int>).
GRASP_TOOL_API GraspQuality evaluate_grasp(const GraspProblem& problem, const int* indices, int n,
                                           GraspWorkspace& ws,
                                           EvalMethod method = EvalMethod::Fast);

/// k x n grasps, one per row, row-major (a numpy (k, n) int32 array).
using GraspIndexMatrix = Eigen::Matrix<int, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// Batch evaluation, parallel across grasps with OpenMP (`num_threads` clause, never a
/// global setting), one workspace per thread. Results do not depend on the thread count.
/// @param grasps      k x n indices.
/// @param threads     threads to use; <= 0: omp_get_max_threads().
/// @param results     output, resized to k.
/// @param workspaces  reusable per-thread workspaces (resized to the thread count); its
///                    stats accumulate.
GRASP_TOOL_API void evaluate_grasps(const GraspProblem& problem,
                                    const Eigen::Ref<const GraspIndexMatrix>& grasps, int threads,
                                    std::vector<GraspQuality>& results,
                                    std::vector<GraspWorkspace>& workspaces,
                                    EvalMethod method = EvalMethod::Fast);
/// Convenience overload with its own workspaces.
GRASP_TOOL_API std::vector<GraspQuality> evaluate_grasps(const GraspProblem& problem,
    const Eigen::Ref<const GraspIndexMatrix>& grasps, int threads = 0,
    EvalMethod method = EvalMethod::Fast);

/// Quality of explicit contacts (the live operator's grasp), with slip flags.
struct ContactQuality {
  GraspQuality quality;
  /// Per contact: the measured 3-D force is outside its friction cone (with a relative
  /// tolerance of 1e-9) or does not push (f_n <= 0). All false without force_vectors.
  std::vector<bool> slipping;
  /// Normal force F_i used for each contact (N).
  Eigen::VectorXd normal_forces;
};

/// Evaluates explicit contacts by the same method as evaluate_grasp() (Fast: the full hull only
/// as a numerical fallback).
/// @throws std::invalid_argument for wrong shapes, non-unit normals, mu < 0, negative
///         normal forces, NaN, or both normal_forces and force_vectors given.
GRASP_TOOL_API ContactQuality evaluate_contacts(const Contacts& contacts,
                                                const WrenchSpaceOptions& options,
                                                GraspWorkspace& ws,
                                                EvalMethod method = EvalMethod::Fast);
/// Same, into `out`, whose buffers are reused: with the same contact count as the previous
/// call on `out` and `ws`, and every contact pushing (F_i > 0), nothing is allocated after
/// warm-up (the live assistance's hot path).
GRASP_TOOL_API void evaluate_contacts(const Contacts& contacts, const WrenchSpaceOptions& options,
                                      GraspWorkspace& ws, ContactQuality& out,
                                      EvalMethod method = EvalMethod::Fast);

/// Rank of a set of wrenches (linear span), singular values below
/// relative_tolerance * the largest counted as zero. 0 for an empty or zero set.
GRASP_TOOL_API int wrench_rank(const Eigen::Ref<const WrenchMatrix>& wrenches,
                               double relative_tolerance = 1e-9);

/// Quality measures from a built hull of `wrenches` (the full-hull path).
/// @param wrenches  6 x N wrench points the hull was built from.
/// @param hull      their hull (HullResult of convex_hull()).
/// @param options   tolerance and external wrench.
GRASP_TOOL_API GraspQuality quality_from_hull(const Eigen::Ref<const WrenchMatrix>& wrenches,
                                              const HullResult& hull,
                                              const WrenchSpaceOptions& options);

/// Which quality measure.
enum class QualityType {
  Power,      ///< epsilon, larger is better
  Precision,  ///< max vertex norm, smaller is better
};

/// Value function of an operator's grasp against the optimum (docs/conventions.md):
/// power `q_operator / q_optimum`, precision `q_optimum / q_operator`; 1 matches the
/// optimum, > 1 beats it. Returns 0 when the operator's grasp does not qualify
/// (power: q_operator <= 0; precision: q_operator not finite or <= 0).
/// @throws std::invalid_argument when q_optimum is not finite and positive.
GRASP_TOOL_API double value_function(double q_operator, double q_optimum, QualityType type);

}  // namespace grasp_tool
