#pragma once
// Checks of one convex_hull result against its input (hull_fuzzer.cpp). Everything here is
// recomputed from the points, independently of the hull's own bookkeeping:
// - full rank: unit normals; every input point within result.tolerance of every facet's
//   half-space; every facet vertex within the tolerance of its hyperplane; neighbours in range,
//   mutual, sharing exactly the d - 1 vertices of their ridge; the two facets on each ridge
//   inducing opposite orientations on it; every facet's vertex order agreeing with its outward
//   normal (det[a, v1 - v0, ..., v_{d-1} - v0] > 0); the vertices' centroid strictly inside;
//   the vertex list sorted, the union of the facets' vertices; the volume within the bounding
//   box;
//   (the tolerance here is result.tolerance plus rounding, see with_rounding)
// - the rank against the singular values of the centred points (a robust rank: a set within
//   tol of a k-flat has sigma_{k+1} <= 2 tol sqrt(N), so rank >= j when sigma_j is above that;
//   and rank < j when every point is within tol / 1000 of the best (j-1)-flat);
// - rank < d: an orthonormal affine basis with every point within the tolerance of the flat,
//   vertices in range (every point within 2 tol of the flat: affine_origin, the first point,
//   is within tol of the flat through the points that gave the rank);
// - the tolerance used: at most max(relative_tolerance, 1e-6) times the scale.
#include "hull_fuzz_input.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

namespace hull_fuzz {

inline grasp_tool::HullWorkspace& workspace() {
  static grasp_tool::HullWorkspace ws;  // reused, as a caller would
  return ws;
}

[[noreturn]] inline void fail(const Case& c, const std::string& why) {
  std::fprintf(stderr, "HULL FUZZ FAILURE: %s\n  input: %s\n", why.c_str(), c.what.c_str());
  std::abort();
}

/// Sign (+1 or -1) of the orientation that facet vertices v induce on their ridge opposite
/// slot `skip`, relative to the vertex order `ridge` (sorted copy of the others).
inline int induced_sign(const int* v, int d, int skip, std::vector<int>& ridge) {
  ridge.clear();
  for (int j = 0; j < d; ++j)
    if (j != skip) ridge.push_back(v[j]);
  int sign = skip % 2 ? -1 : 1;  // the boundary of (v0 .. v_{d-1}) has sign (-1)^j at face j
  for (std::size_t a = 0; a < ridge.size(); ++a)  // selection sort, counting transpositions
    for (std::size_t b = a + 1; b < ridge.size(); ++b)
      if (ridge[b] < ridge[a]) {
        std::swap(ridge[a], ridge[b]);
        sign = -sign;
      }
  return sign;
}

/// The tolerance plus rounding: 8 roundings of one distance (the hull's own 8 d eps scale) for a
/// tolerance > 0; for a tolerance of 0, the hull's coplanarity floor of 64 roundings, which a
/// cone over a facet visible as coplanar can dip by (found: 0.22 of it, 1.5e-13 of the scale,
/// with coordinates of 1e12; docs/hull.md).
inline double with_rounding(const grasp_tool::HullResult& h, const Eigen::MatrixXd& P) {
  const double rounding = 8.0 * double(P.rows()) * std::numeric_limits<double>::epsilon() * P.cwiseAbs().maxCoeff();
  return h.tolerance > 0.0 ? h.tolerance + 8.0 * rounding : 64.0 * rounding;
}

inline void check_rank(const Case& c, const grasp_tool::HullResult& h) {
  const Eigen::MatrixXd& P = c.points;
  const int d = int(P.rows()), n = int(P.cols());
  const Eigen::MatrixXd C = P.colwise() - P.rowwise().mean();
  const Eigen::VectorXd s = Eigen::JacobiSVD<Eigen::MatrixXd>(C).singularValues();  // descending
  const double tol = h.tolerance, lower = 2.0 * tol * std::sqrt(double(n)) * (1.0 + 1e-9);
  // Rounding of the centring and the SVD: a few ulps of the coordinates' size.
  const double noise = 64.0 * std::numeric_limits<double>::epsilon() * P.cwiseAbs().maxCoeff() * std::sqrt(double(n));
  int at_least = 0, below = d + 1;
  for (int j = 1; j <= std::min(d, n); ++j)
    if (s(j - 1) > lower + noise) at_least = j;
  for (int j = d; j >= 1; --j) {
    // Every point within tol / 1000 of the best (j-1)-flat: rank < j.
    const double tail = j - 1 < s.size() ? s.tail(s.size() - (j - 1)).norm() : 0.0;
    if (tail + noise <= 1e-3 * tol) below = j;
  }
  if (h.rank < at_least || h.rank >= below)
    fail(c, "rank " + std::to_string(h.rank) + ", the singular values say >= " + std::to_string(at_least) +
                " and < " + std::to_string(below) + " (sigma_1 " + std::to_string(s(0)) + ", tol " +
                std::to_string(tol) + ")");
  if (c.flat_rank >= 0 && c.jitter == 0.0 && h.rank > c.flat_rank)
    fail(c, "rank " + std::to_string(h.rank) + " for points in an exact " + std::to_string(c.flat_rank) + "-flat");
}

inline void check_low_rank(const Case& c, const grasp_tool::HullResult& h) {
  const Eigen::MatrixXd& P = c.points;
  const int d = int(P.rows()), r = h.rank;
  if (h.num_facets() != 0 || !h.neighbors.empty() || h.volume != 0.0) fail(c, "facets or volume for rank < d");
  if (h.affine_basis.rows() != d || h.affine_basis.cols() != r || h.affine_origin.size() != d)
    fail(c, "affine basis of the wrong shape");
  if (r > 0 && (h.affine_basis.transpose() * h.affine_basis - Eigen::MatrixXd::Identity(r, r)).norm() > 1e-12)
    fail(c, "affine basis not orthonormal");
  // Within tol of the flat through the simplex the rank was found with; affine_origin, the
  // first point, is itself up to tol off that flat.
  const double slack = with_rounding(h, P) + h.tolerance;
  for (Eigen::Index q = 0; q < P.cols(); ++q) {
    const Eigen::VectorXd x = P.col(q) - h.affine_origin;
    const double off = (x - h.affine_basis * (h.affine_basis.transpose() * x)).norm();
    if (off > slack) fail(c, "point " + std::to_string(q) + " is " + std::to_string(off) + " off the affine hull");
  }
  if (h.vertices.empty() || h.vertices.size() > std::size_t(P.cols()) ||
      !std::is_sorted(h.vertices.begin(), h.vertices.end()) || h.vertices.front() < 0 || h.vertices.back() >= P.cols())
    fail(c, "bad vertex list for rank < d");
  if ((r == 0 && h.vertices.size() != 1) || (r == 1 && h.vertices.size() != 2))
    fail(c, "rank " + std::to_string(r) + " with " + std::to_string(h.vertices.size()) + " vertices");
}

inline void check_full_rank(const Case& c, const grasp_tool::HullResult& h) {
  const Eigen::MatrixXd& P = c.points;
  const int d = int(P.rows()), n = int(P.cols()), F = h.num_facets();
  const double tol = with_rounding(h, P);
  if (F <= d || h.facets.size() != std::size_t(F) * d || h.normals.size() != std::size_t(F) * d ||
      h.neighbors.size() != std::size_t(F) * d)
    fail(c, "bad facet arrays (" + std::to_string(F) + " facets)");
  Eigen::VectorXd centroid = Eigen::VectorXd::Zero(d);
  for (int v : h.vertices) {
    if (v < 0 || v >= n) fail(c, "vertex index out of range");
    centroid += P.col(v);
  }
  centroid /= double(h.vertices.size());
  std::vector<char> used(n, 0);
  std::vector<int> rf, rg;
  Eigen::MatrixXd M(d, d);
  for (int f = 0; f < F; ++f) {
    const Eigen::Map<const Eigen::VectorXd> a = h.normal(f);
    const double b = h.offsets[f];
    if (!(std::abs(a.norm() - 1.0) <= 1e-12)) fail(c, "facet " + std::to_string(f) + ": normal not unit");
    const int* v = &h.facets[std::size_t(f) * d];
    for (int j = 0; j < d; ++j) {
      if (v[j] < 0 || v[j] >= n) fail(c, "facet vertex out of range");
      used[v[j]] = 1;
      const double on = std::abs(a.dot(P.col(v[j])) - b);
      if (!(on <= tol)) fail(c, "facet " + std::to_string(f) + ": vertex " + std::to_string(v[j]) + " is " +
                                    std::to_string(on / tol) + " tolerances off its hyperplane");
    }
    M.row(0) = a.transpose();
    for (int r = 1; r < d; ++r) M.row(r) = (P.col(v[r]) - P.col(v[0])).transpose();
    if (!(M.determinant() > 0.0))
      fail(c, "facet " + std::to_string(f) + ": vertex order disagrees with the outward normal (det " +
                  std::to_string(M.determinant()) + ")");
    if (!(a.dot(centroid) - b < 0.0))
      fail(c, "facet " + std::to_string(f) + ": the vertices' centroid is not strictly inside (" +
                  std::to_string((a.dot(centroid) - b) / tol) + " tolerances)");
    for (int j = 0; j < d; ++j) {
      const int g = h.neighbors[std::size_t(f) * d + j];
      if (g < 0 || g >= F || g == f) fail(c, "facet " + std::to_string(f) + ": neighbour out of range");
      const int* u = &h.facets[std::size_t(g) * d];
      int shared = 0, opposite = -1;
      for (int i = 0; i < d; ++i) {
        const bool in_f = std::find(v, v + d, u[i]) != v + d;
        shared += in_f && u[i] != v[j];
        if (!in_f) opposite = i;
      }
      if (shared != d - 1 || opposite < 0 || std::find(u, u + d, v[j]) != u + d)
        fail(c, "facets " + std::to_string(f) + " and " + std::to_string(g) + " do not share the ridge");
      if (h.neighbors[std::size_t(g) * d + opposite] != f)
        fail(c, "facet " + std::to_string(g) + " does not point back to " + std::to_string(f));
      if (induced_sign(v, d, j, rf) * induced_sign(u, d, opposite, rg) != -1)
        fail(c, "facets " + std::to_string(f) + " and " + std::to_string(g) + " induce the same orientation on their ridge");
    }
  }
  for (int q = 0; q < n; ++q) {
    const double out = ((Eigen::Map<const Eigen::MatrixXd>(h.normals.data(), d, F).transpose() * P.col(q)) -
                        Eigen::Map<const Eigen::VectorXd>(h.offsets.data(), F)).maxCoeff();
    if (!(out <= tol))
      fail(c, "point " + std::to_string(q) + " is " + std::to_string(out / tol) + " tolerances outside the hull");
  }
  std::vector<int> from_facets;
  for (int q = 0; q < n; ++q)
    if (used[q]) from_facets.push_back(q);
  if (from_facets != h.vertices) fail(c, "the vertex list is not the union of the facets' vertices");
  if (c.options.compute_volume) {
    const double box = (P.rowwise().maxCoeff() - P.rowwise().minCoeff()).prod();
    if (!(h.volume > 0.0) || !(h.volume <= box * (1.0 + 1e-9)))
      fail(c, "volume " + std::to_string(h.volume) + " outside (0, bounding box " + std::to_string(box) + "]");
  }
}

inline void check_hull(const Case& c, const grasp_tool::HullResult& h) {
  const Eigen::MatrixXd& P = c.points;
  const int d = int(P.rows());
  if (h.dim != d || h.num_points != P.cols()) fail(c, "dim or num_points wrong");
  const double scale = P.cwiseAbs().maxCoeff();
  const double cap = std::max(c.options.relative_tolerance, 1e-6) * scale;
  if (!(h.tolerance >= c.options.relative_tolerance * scale) || !(h.tolerance <= cap * (1.0 + 1e-12)))
    fail(c, "tolerance " + std::to_string(h.tolerance) + " outside [relative_tolerance, cap] times the scale");
  if (h.rank < 0 || h.rank > d) fail(c, "rank out of range");
  check_rank(c, h);
  if (h.rank < d)
    check_low_rank(c, h);
  else
    check_full_rank(c, h);
}

}  // namespace hull_fuzz
