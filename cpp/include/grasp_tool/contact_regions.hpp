#pragma once
/// @file contact_regions.hpp
/// Independent contact regions around a grasp (docs/regions.md): per finger a connected set
/// of surface samples around its contact such that EVERY choice of one sample per region is
/// force closure (condition 1, and condition 2 when an external wrench is set) and
/// - power: epsilon >= fraction * the grasp's epsilon;
/// - precision: precision measure <= the grasp's measure / fraction.
///
/// The guarantee is proved, not sampled (docs/regions.md gives the proof). With the L1 GWS
/// W = conv{w_ij} of the grasp, hull facets a_k . x <= b_k (unit a_k) and a floor r_k per
/// facet, sample p belongs to finger i's region when, for every hull vertex v among the
/// primitive wrenches of contact i, some primitive wrench w' of p lies in v's search zone
///     Z(v) = { x : a_k . x >= r_k for every facet k incident to v }.
/// For any unit u the maximiser of u . x over W is a vertex v with u in its normal cone
/// cone{a_k : k incident to v}, and a_k . w' >= r_k for those k gives u . w' >= r_k, so the
/// new GWS has support >= r in every direction: epsilon' >= r. The test involves contact i
/// only, so it holds for all fingers moving at once. `RegionMethod::Hausdorff` is the simpler
/// (smaller) baseline: every vertex of contact i has a primitive wrench of p within
/// delta = epsilon - r; its regions are subsets of the zone regions.
///
/// Regions grow by breadth-first search over the kNN graph of the SearchProblem (edges
/// between samples whose normals are less than 120 degrees apart, so not through a thin wall),
/// from the contact, through samples that pass the test: connected by construction.

#include "grasp_tool/search.hpp"

#include "grasp_tool/export.hpp"

#include <Eigen/Core>

#include <limits>
#include <vector>

namespace grasp_tool {

/// Which sufficient condition decides membership.
enum class RegionMethod {
  Zones,      ///< search zones from the hull facets at each vertex (default, larger)
  Hausdorff,  ///< every vertex wrench has a partner within delta (baseline, smaller)
};

/// Options of contact_regions().
struct RegionOptions {
  /// Required share of the grasp's quality, 0 < fraction <= 1.
  double fraction = 0.5;
  RegionMethod method = RegionMethod::Zones;
  /// Safety margin of the strict conditions, relative to the wrench scale S (precision: the
  /// allowed measure Q / fraction; power: the largest sample wrench norm): every region
  /// grasp keeps epsilon >= margin * S (precision) and an external-wrench margin >= margin * S,
  /// 1000 times the force-closure test's default tolerance of 1e-9.
  double relative_margin = 1e-6;
};

/// One finger's region.
struct ContactRegion {
  int contact = -1;          ///< the grasp's sample index for this finger
  /// Sample indices of the region, in breadth-first order (samples[0] == contact).
  std::vector<int> samples;
  /// Per entry of `samples`: the index (into `samples`) of the member it was reached from
  /// (-1 for the contact), i.e. a spanning tree over the kNN graph.
  std::vector<int> parent;
};

/// Result of contact_regions().
struct ContactRegionsResult {
  std::vector<ContactRegion> regions;  ///< one per contact, in the grasp's order
  GraspQuality quality;                ///< the grasp's own full-hull evaluation
  /// What every region grasp is guaranteed (N): epsilon >= epsilon_floor,
  /// precision <= precision_ceiling (infinity for power grasps), and, with an external
  /// wrench, external_margin >= external_floor (0 without one).
  double epsilon_floor = 0.0;
  double precision_ceiling = std::numeric_limits<double>::infinity();
  double external_floor = 0.0;
  /// Hausdorff only: the partner distance delta (N); 0 for zones.
  double delta = 0.0;
  int hull_vertices = 0;  ///< vertices of the grasp's hull
  int hull_facets = 0;
};

/// Contact regions of the grasp `indices` (one sample per finger) of `problem` (its type
/// says power or precision, its kNN graph grows the regions, its allowed samples are the
/// only candidates).
/// @param problem  the search problem (L1 GWS only; L-infinity throws).
/// @param indices  n = problem.contacts() sample indices, allowed, the grasp qualifying.
/// @param options  fraction, method, margin.
/// @throws std::invalid_argument for a bad fraction or margin, wrong indices, the
///         L-infinity GWS, or a grasp that does not qualify (or whose epsilon or external
///         margin is below the safety margin).
GRASP_TOOL_API ContactRegionsResult contact_regions(const SearchProblem& problem, const std::vector<int>& indices,
                                     const RegionOptions& options = RegionOptions{});

/// Where a point is relative to a region (the assist's "is the finger inside its region").
struct RegionLocation {
  /// The sample nearest to the point (over all samples) is in the region and the point is
  /// within max_distance of it.
  bool inside = false;
  int nearest = -1;      ///< nearest sample of the region to the point
  double distance = 0.0; ///< Euclidean distance to it (m)
};

/// Locates `point` (object frame, m) relative to `region` of a problem's sample: O(K).
/// @param points        3 x K sample points (the problem's).
/// @param max_distance  m, >= 0: farther from its nearest sample a point is off the surface
///                      and never inside (e.g. twice the sample spacing).
/// @throws std::invalid_argument for an empty region, an index out of range, a NaN point or
///         a negative max_distance.
GRASP_TOOL_API RegionLocation locate_in_region(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                                const ContactRegion& region, const Eigen::Vector3d& point,
                                double max_distance = std::numeric_limits<double>::infinity());

}  // namespace grasp_tool
