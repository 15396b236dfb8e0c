#pragma once
/// @file surface_index.hpp
/// Nearest point of a triangle mesh: a compact bounding-volume tree (axis-aligned boxes)
/// over the triangles, built once, queried with the exact point-triangle distance. The live
/// assistance projects every fingertip onto the mesh with it (docs/assist.md), so a query
/// allocates nothing.

#include "grasp_tool/mesh.hpp"

#include <Eigen/Core>

#include <vector>

namespace grasp_tool {

/// The nearest point of the surface to a query point.
struct SurfacePoint {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   ///< on the mesh (m, the mesh's frame)
  /// Inward unit normal: of `face` inside it; on an edge the mean of its two faces, on a
  /// vertex the angle-weighted mean of its faces (one normal whichever face was met first).
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  int face = -1;                                     ///< triangle index (column of Mesh::F)
  double distance = 0.0;                             ///< |query - point| (m)
};

/// Nearest-point index of a mesh (closed or not), in the mesh's own frame.
class SurfaceIndex {
 public:
  /// Builds the tree (O(F log F)); keeps a copy of the triangles.
  /// @param mesh  V 3 x nv (m), F 3 x nf, counter-clockwise seen from outside, nf >= 1.
  /// @throws std::invalid_argument for no faces, indices out of range, non-finite vertices.
  explicit SurfaceIndex(const Mesh& mesh);

  /// Nearest point of the surface to `q` (exact up to rounding; ties: the lower face index
  /// among the faces met first). Allocates nothing. `q` must be finite (not checked).
  SurfacePoint nearest(const Eigen::Vector3d& q) const;

  int num_faces() const { return static_cast<int>(a_.cols()); }

 private:
  struct Node {
    Eigen::Vector3f lo, hi;  // box (float, widened outwards so it still bounds the doubles)
    int first = 0;           // leaf: first triangle in order_; inner: index of the left child
    int count = 0;           // triangles of a leaf, 0 for an inner node (right child = first + 1)
  };
  void build(int self, int begin, int end, int depth);
  void pseudo_normals(const Mesh& mesh);
  Eigen::Vector3d normal_at(int k, const Eigen::Vector3d& p) const;

  Eigen::Matrix3Xd a_, b_, c_;    // triangle corners, in the tree's leaf order
  Eigen::Matrix3Xd inward_;       // inward unit normals, same order
  Eigen::Matrix3Xd edge_normal_;  // 3 per triangle: edge (c, c+1) mean of its two faces
  Eigen::Matrix3Xd vertex_normal_;  // 3 per triangle: corner c, angle-weighted
  std::vector<int> face_;         // original face index of each stored triangle
  std::vector<Node> nodes_;
  std::vector<Eigen::Vector3d> centroids_;  // build only
};

/// Closest point of the triangle (a, b, c) to p (Ericson, Real-Time Collision Detection,
/// 5.1.5: Voronoi regions of the vertices, edges and face).
Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace grasp_tool
