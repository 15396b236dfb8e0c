#pragma once
/// @file reference_hulls.hpp
/// The reference hulls the benchmarks compare our QuickHull with: libqhull_r through its C API
/// (reference_qhull.cpp) and CGAL (reference_cgal.cpp; its own translation unit because CGAL
/// compiles slowly). Each call times only the library's own work (building and tearing down its
/// structures), not the conversion of the input or the extraction of the figures below.

#include <Eigen/Core>

#include <string>
#include <vector>

namespace bench {

/// What a reference hull reports about one point set.
struct ReferenceHull {
  bool ok = false;             ///< false when the library reported an error (see error)
  std::string error;
  double seconds = 0.0;        ///< build + teardown, extraction excluded
  int num_facets = 0;          ///< simplicial facets as output (qhull "Qt" triangles, CGAL hull cells)
  int num_hyperplanes = -1;    ///< distinct facet hyperplanes (the polytope's facets); -1 if not computed
  int num_vertices = 0;        ///< hull vertices
  std::vector<int> vertices;   ///< sorted input indices of the hull vertices (qhull only)
  double volume = 0.0;         ///< d-volume of the hull
};

/// libqhull_r version string (qh_version).
std::string qhull_version();

/// Convex hull of the columns of `points` (d x N) by libqhull_r with `options` appended to
/// "qhull " (e.g. "Qt"). Fills every field of ReferenceHull.
ReferenceHull qhull_hull(const Eigen::Ref<const Eigen::MatrixXd>& points, const std::string& options);

/// CGAL version string (CGAL_VERSION_STR).
std::string cgal_version();

/// 6-D hull by CGAL::Triangulation<Epick_d<Dimension_tag<6>>> (range insertion): facets are the
/// hull cells (full cells with the infinite vertex); volume is the sum of the finite cells'.
/// @throws std::invalid_argument unless points is 6 x N.
ReferenceHull cgal_hull_6d(const Eigen::Ref<const Eigen::MatrixXd>& points);

/// 3-D hull by CGAL::convex_hull_3 with Epick into an indexed triangle set.
/// @throws std::invalid_argument unless points is 3 x N.
ReferenceHull cgal_hull_3d(const Eigen::Ref<const Eigen::MatrixXd>& points);

/// Number of distinct hyperplanes among F simplicial facets in d dimensions: adjacent facets
/// (neighbors, F x d row-major, -1 for none) whose unit normals (F x d) and offsets agree within
/// `tolerance` (offsets relative to `scale`) are pieces of one polytope facet.
int count_hyperplanes(int dim, const std::vector<double>& normals, const std::vector<double>& offsets,
                      const std::vector<int>& neighbors, double scale, double tolerance = 1e-9);

}  // namespace bench
