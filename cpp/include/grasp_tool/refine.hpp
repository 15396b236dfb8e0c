#pragma once
/// @file refine.hpp
/// Surface refinement of a search's best grasps (issue 17, "The surface, not the sample";
/// docs/search.md, "Surface refinement"): the contacts leave the sample and move, one at a
/// time, across the mesh (a tangent step projected back with SurfaceIndex::nearest, which
/// gives the mesh's inward normal, pseudo-normals on edges and vertices); a move is kept only
/// when the grasp's quality improves (power: epsilon up; precision: the measure down, the grasp
/// still qualifying); when no single contact's move improves, moves of all contacts at once
/// are tried (the joint facet gradient, then a basis of the joint tangent space drawn from a
/// fixed-seed stream); the step halves when none improves; it stops when the step is below a
/// tolerance (then restarts from a full step, options.restarts times while restarts improve) or
/// the evaluation budget is spent. Deterministic (the same stream for every grasp;
/// several grasps are refined in parallel and reduced in order).
///
/// @code
///   const SurfaceIndex surface(object.mesh);                      // object frame
///   const SearchResult r = optimize_grasp(sp, so);
///   const RefineResult rr = refine_result(surface, sp, r, RefineOptions{});
///   if (rr.refined) use(rr.best.points, rr.best.normals, rr.best.quality.epsilon);
/// @endcode

#include "grasp_tool/export.hpp"
#include "grasp_tool/quality.hpp"
#include "grasp_tool/search.hpp"
#include "grasp_tool/surface_index.hpp"
#include "grasp_tool/wrench_space.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <vector>

namespace grasp_tool {

/// Options of the refinement.
struct RefineOptions {
  /// Object size L (m) the step and the tolerance are relative to. 0: refine_result takes the
  /// diagonal of the sample's bounding box; refine_grasp(s) need it > 0.
  double object_size = 0.0;
  /// First step, a fraction of L (> 0).
  double initial_step = 0.02;
  /// Stop when the step falls below this fraction of L (> 0, <= initial_step).
  double tolerance = 1e-4;
  /// Evaluations per refined grasp (>= 1; the start's evaluation counts).
  int max_evaluations = 1000;
  /// Restarts after the step falls below the tolerance (>= 0): the step goes back to
  /// initial_step and the single-contact pattern turns (by 0.618 of its 45-degree spacing)
  /// while the last (re)start improved the grasp. A pattern search stalls at the kinks of
  /// epsilon = min over facets with its step shrunk; a restart leaves such a kink. Never ends
  /// lower than without; off by default (measured gains and why: docs/search.md, "Surface
  /// refinement").
  int restarts = 0;
  /// refine_result: the best distinct GGL rows refined (>= 1).
  int grasps = 4;
  /// Also try, first, the first-order direction of the weakest facet (L1 GWS only):
  /// power d epsilon = sum_j lambda_j a.dw_j over the facet's points (facet_weights),
  /// precision the contact owning the largest wrench.
  bool facet_direction = true;
  /// OpenMP threads over the refined grasps; <= 0: omp_get_max_threads(). The result does
  /// not depend on it.
  int threads = 0;
};

/// One refined grasp.
struct RefinedGrasp {
  Eigen::Matrix3Xd points;   ///< 3 x n contact positions (m, the mesh's frame), on the mesh
  Eigen::Matrix3Xd normals;  ///< 3 x n inward unit normals (the mesh's, see SurfaceIndex)
  /// Per contact the mesh face it lies on, -1 for a contact that never moved (still the
  /// start's point and normal).
  std::vector<int> faces;
  GraspQuality quality;        ///< of the refined contacts (evaluate_contacts, f_max each)
  GraspQuality start_quality;  ///< of the start, evaluated the same way
  bool improved = false;       ///< at least one move was kept
  int moves = 0;               ///< moves kept
  int evaluations = 0;         ///< evaluate_contacts() calls, the start's included
  double final_step = 0.0;     ///< step (m) when it stopped
};

/// Result of refine_result().
struct RefineResult {
  /// The refinement found a grasp better than the search's best (then `best` is it).
  bool refined = false;
  /// Nothing was refined: `reason` says why (no grasp found, a sample mask constraint,
  /// which cannot be checked off the sample).
  bool skipped = false;
  std::string reason;
  int row = -1;        ///< the GGL row `best` started from (-1 when not refined)
  RefinedGrasp best;   ///< the best refined grasp (meaningful when refined)
  std::vector<RefinedGrasp> grasps;  ///< every refined row, in GGL order
  std::int64_t evaluations = 0;      ///< summed over `grasps`
  double seconds = 0.0;              ///< wall time
};

/// Refines one grasp.
/// @param surface      nearest-point index of the object's mesh (the frame of `points`).
/// @param points       3 x n start positions (m), on the mesh (e.g. sample points).
/// @param normals      3 x n inward unit normals of the start.
/// @param mu           friction coefficient >= 0.
/// @param wrench       the wrench-space options the search used (cone edges, f_max, torque
///                     scale, centre, GWS type, external wrench).
/// @param type         power or precision (what "improves" means).
/// @param constraints  aperture, spacing and excluded boxes hold for every evaluated grasp;
///                     a sample mask (`allowed`) cannot be checked off the sample.
/// @param options      steps (relative to options.object_size > 0), budget.
/// @return the refined grasp; its quality is never worse than start_quality (a start that
///         does not qualify is returned unchanged).
/// @throws std::invalid_argument naming the field: bad shapes, options, or a sample mask.
GRASP_TOOL_API RefinedGrasp refine_grasp(const SurfaceIndex& surface,
                                         const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                                         const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                                         double mu, const WrenchSpaceOptions& wrench,
                                         GraspType type, const GraspConstraints& constraints,
                                         const RefineOptions& options);

/// Refines several grasps (in parallel over them, options.threads), each as refine_grasp().
/// @param starts_points   per grasp 3 x n positions (m).
/// @param starts_normals  per grasp 3 x n inward unit normals (same sizes).
GRASP_TOOL_API std::vector<RefinedGrasp> refine_grasps(
    const SurfaceIndex& surface, const std::vector<Eigen::Matrix3Xd>& starts_points,
    const std::vector<Eigen::Matrix3Xd>& starts_normals, double mu,
    const WrenchSpaceOptions& wrench, GraspType type, const GraspConstraints& constraints,
    const RefineOptions& options);

/// Refines the best `options.grasps` GGL rows of a search result (the problem's sample in the
/// frame of `surface`, with its mu, wrench options, type and constraints) and returns the best
/// refined grasp when it beats result.best (by the search's own evaluation of that grasp), so
/// the refined answer is never worse than the search's.
GRASP_TOOL_API RefineResult refine_result(const SurfaceIndex& surface, const SearchProblem& problem,
                                          const SearchResult& result, const RefineOptions& options);

}  // namespace grasp_tool
