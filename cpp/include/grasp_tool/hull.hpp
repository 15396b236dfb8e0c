#pragma once
/// @file hull.hpp
/// d-dimensional convex hull by QuickHull (Barber, Dobkin, Huhdanpaa 1996), d = 2..8.
///
/// Conventions (docs/conventions.md): a facet is `a . x = b` with unit outward normal `a`,
/// so `a . x <= b + result.tolerance` holds for every input point. Facets are simplicial: `d`
/// vertex indices each, oriented consistently. Degenerate input (rank < d) is not an
/// error: the result reports the rank, has zero facets and gives an orthonormal basis of
/// the affine hull.

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace grasp_tool {

/// Options of convex_hull().
///
/// Tolerance (docs/hull.md): with `tol = relative_tolerance * scale`, scale the largest
/// absolute coordinate of the input,
/// - the rank of the affine hull counts the points further than `tol` from the flat through
///   those chosen before (greedy, as for the initial simplex), so a set within `tol` of a
///   k-flat has rank k;
/// - a point joins a facet's outside set only when it is more than `tol` above it, so points
///   within `tol` of the hull (on facets, duplicates, 1e-12 jitter) are inside;
/// - a vertex of the simplicial hull whose incident facet normals do not span R^d (up to
///   `10 * relative_tolerance`) lies inside a face; such points are dropped and the hull
///   rebuilt from the extreme vertices, so a cube grid gives its 8 corners.
/// Near-degenerate input (slivers, folds: points a few tolerances apart or off a common
/// hyperplane) is checked against every point after the build; when a point is outside, the
/// hull is rebuilt with a 10x larger tolerance, up to `1e-6 * scale`, and
/// HullResult::tolerance reports the one used. Every input point then satisfies
/// `a . x <= b + result.tolerance` for every facet; if no tolerance up to that cap gives a
/// valid hull, convex_hull() throws std::runtime_error.
struct HullOptions {
  /// Tolerance relative to the point set's scale: a point is "above" a facet when its
  /// distance exceeds `relative_tolerance * scale`, where scale is the largest absolute
  /// coordinate of the input (so translating or scaling the input scales the tolerance).
  /// Must be finite and >= 0.
  double relative_tolerance = 1e-10;
  /// Compute the facet neighbour table (HullResult::neighbors).
  bool compute_neighbors = true;
  /// Compute the d-volume of the hull (HullResult::volume). Costs one d x d determinant per
  /// facet, a sizeable share of a small 6-D hull: switch it off when not needed.
  bool compute_volume = true;
  /// Use the dimension-generic code even for d = 3 and d = 6, which have fixed-size paths
  /// (for testing one against the other).
  bool force_general_path = false;
};

/// Result of convex_hull(). Stored in std::vector so a reused result allocates nothing
/// once its capacity has grown.
struct HullResult {
  int dim = 0;             ///< d, the dimension of the input points
  int num_points = 0;      ///< N, the number of input points
  int rank = 0;            ///< dimension of the affine hull of the input, 0..d
  /// Absolute tolerance used: relative_tolerance * scale, or larger (up to 1e-6 * scale)
  /// when a near-degenerate build was redone.
  double tolerance = 0.0;
  double volume = 0.0;     ///< d-volume (0 when rank < d or not computed)

  /// Indices (into the input columns) of the hull vertices, sorted ascending.
  std::vector<int> vertices;
  /// F x d vertex indices, row-major: facet f is facets[f*d .. f*d + d).
  std::vector<int> facets;
  /// F x d unit outward normals, row-major.
  std::vector<double> normals;
  /// F offsets b: a_f . x <= b_f inside.
  std::vector<double> offsets;
  /// F x d, row-major: neighbors[f*d + j] is the facet across the ridge opposite vertex j.
  std::vector<int> neighbors;
  /// d x rank orthonormal basis of the affine hull, and a point on it (the first input
  /// point). Filled for every input (for rank == d it is the identity).
  Eigen::MatrixXd affine_basis;
  Eigen::VectorXd affine_origin;

  int num_facets() const { return static_cast<int>(offsets.size()); }
  /// Normal of facet f as a d-vector view.
  Eigen::Map<const Eigen::VectorXd> normal(int f) const {
    return Eigen::Map<const Eigen::VectorXd>(normals.data() + static_cast<std::ptrdiff_t>(f) * dim, dim);
  }
};

/// Every buffer the hull needs; reuse one across calls (one per thread) so that
/// hulls of similar size allocate nothing after warm-up. Not shareable between threads.
class HullWorkspace {
 public:
  HullWorkspace();
  ~HullWorkspace();
  HullWorkspace(HullWorkspace&&) noexcept;
  HullWorkspace& operator=(HullWorkspace&&) noexcept;
  HullWorkspace(const HullWorkspace&) = delete;
  HullWorkspace& operator=(const HullWorkspace&) = delete;

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

/// Convex hull of the columns of `points`.
/// @param points   d x N matrix, one point per column, d = 2..8, N >= 1, finite values.
/// @param options  tolerance and what to compute.
/// @param ws       reusable workspace (one per thread).
/// @param result   output; its buffers are reused.
/// @throws std::invalid_argument for N == 0, d outside 2..8, or a NaN/Inf coordinate
///         (the message names the column).
void convex_hull(const Eigen::Ref<const Eigen::MatrixXd>& points, const HullOptions& options,
                 HullWorkspace& ws, HullResult& result);

/// Convenience overload that allocates its own workspace and result.
HullResult convex_hull(const Eigen::Ref<const Eigen::MatrixXd>& points,
                       const HullOptions& options = HullOptions{});

}  // namespace grasp_tool
