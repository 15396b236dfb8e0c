#pragma once
// The hull's workspace (private): every buffer convex_hull() needs, reused across calls.
// Buffers only grow, so a workspace that has seen a hull of a given size allocates nothing
// for hulls up to that size.

#include "grasp_tool/hull.hpp"

#include <memory>
#include <vector>

namespace grasp_tool {

struct HullWorkspace::Impl {
  // Facet pool, structure of arrays; "d per facet" arrays are indexed f * d + j.
  std::vector<double> normal;         // d per facet: unit outward normal
  std::vector<double> offset;         // b: normal . x <= b inside
  std::vector<double> err;            // bound on |normal . v - b| over the facet's vertices
  std::vector<int> verts;             // d per facet: vertex (point) ids
  std::vector<int> nb;                // d per facet: facet across the ridge opposite verts[j]
  std::vector<int> apex_slot;         // slot of the apex in a facet made by the last cone
  std::vector<int> out_head;          // head of the facet's outside-set list (-1: empty)
  std::vector<int> furthest;          // furthest outside point (-1: none)
  std::vector<double> furthest_dist;  // its distance
  std::vector<unsigned> mark;         // == epoch: visited in the current visibility search
  std::vector<double> apex_dist;      // distance of the current apex (valid when marked)
  std::vector<unsigned char> visible; // visible from the current apex (valid when marked)
  std::vector<unsigned char> alive;
  std::vector<int> free_ids;
  int pool_size = 0;
  unsigned epoch = 0;

  // Points.
  std::vector<int> next;   // intrusive singly linked outside lists
  std::vector<int> ids;    // the points taking part in the current build
  std::vector<int> flag;   // per-point scratch (vertex slot, used-as-vertex marks)

  // One cone step.
  std::vector<int> vis_list, new_list, new_begin, pending;
  std::vector<int> new_parent;  // the visible facet each new facet was built from

  // Initial simplex / affine basis (d x d, column-major), extremality test per vertex.
  std::vector<double> basis;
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
