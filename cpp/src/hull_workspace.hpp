#pragma once
// The hull's workspace (private): every buffer convex_hull() needs, reused across calls.
// Buffers only grow, so a workspace that has seen a hull of a given size allocates nothing
// for hulls up to that size.

#include "grasp_tool/hull.hpp"

#include <cstdint>
#include <memory>
#include <vector>

namespace grasp_tool {

struct HullWorkspace::Impl {
  // Facet pool: two interleaved records per facet (hull_quickhull.hpp), then per-facet arrays.
  std::vector<int> topo;              // vertex ids, neighbour ids, mark, flags, apex distance
  std::vector<double> geo;            // unit outward normal, offset b, error bound
  std::vector<int> out_head;          // head of the facet's outside-set list (-1: empty)
  std::vector<int> furthest;          // furthest outside point (-1: none)
  std::vector<double> furthest_dist;  // its distance
  std::vector<int> free_ids;
  int pool_size = 0;
  unsigned epoch = 0;
  bool widen = false;  // the last hull failed its check: convex_hull retries with a larger tol
  double coplanar_limit = 0.0;  // cap of the coplanarity margin (absolute), set by convex_hull

  // Points.
  std::vector<int> next;   // intrusive singly linked outside lists
  std::vector<int> dropped;  // points found inside (within tol) and dropped from the build
  std::vector<int> near;     // dropped points that were above a facet (by tol at most): retested
  std::vector<int> ids;    // the points taking part in the current build
  std::vector<int> flag;   // per-point scratch (vertex slot, used-as-vertex marks)

  // One cone step.
  std::vector<int> vis_list, new_list, new_begin, pending;
  std::vector<int> excluded;             // facets kept out of this step's visible set
  std::vector<int> horizon;              // visible facet << 3 | slot of each horizon ridge
  std::vector<std::uint64_t> code;       // per point: its ridge-key code
  std::vector<std::uint64_t> ridge_key;  // ridge table: key, and facet << 3 | slot
  std::vector<int> ridge_val;            // (-1 empty, -2 matched)
  std::vector<std::uint64_t> ridge_r;    // the new facets' ridges: key, facet << 3 | slot
  std::vector<int> ridge_id;

  // Initial simplex / affine basis (d x d, column-major), extremality test per vertex.
  std::vector<double> basis;
  std::vector<double> resid;  // select_simplex: every point's residual off the current flat
  std::vector<int> simplex;
  std::vector<double> vbasis;
  std::vector<int> vrank;
  std::vector<int> out_index;

  // Rank-deficient input: the points expressed in an orthonormal basis of their affine hull,
  // hulled in that lower dimension with a nested workspace.
  Eigen::MatrixXd projected;
  std::unique_ptr<HullWorkspace> sub;
  std::unique_ptr<HullResult> sub_result;
};

}  // namespace grasp_tool
