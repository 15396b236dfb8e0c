#pragma once
// Point sets for the hull tests (test_hull.cpp, test_hull_cgal.cpp) and checks of the hull
// invariants that hold whatever the reference says.
#include <gtest/gtest.h>

#include "grasp_tool/hull.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>
#include <vector>

namespace hull_test {

using Eigen::MatrixXd;
using Eigen::VectorXd;

inline VectorXd gaussian(int d, std::mt19937& rng) {
  std::normal_distribution<double> g;
  VectorXd v(d);
  for (int i = 0; i < d; ++i) v(i) = g(rng);
  return v;
}

inline MatrixXd in_ball(int d, int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  MatrixXd P(d, n);
  for (int j = 0; j < n; ++j) P.col(j) = gaussian(d, rng).normalized() * std::pow(u(rng), 1.0 / d);
  return P;
}

inline MatrixXd on_sphere(int d, int n, std::mt19937& rng) {
  MatrixXd P(d, n);
  for (int j = 0; j < n; ++j) P.col(j) = gaussian(d, rng).normalized();
  return P;
}

/// All points of the grid {0, 1/(k-1), ..., 1}^d (k >= 2; k = 2 gives the cube corners).
inline MatrixXd cube_grid(int d, int k) {
  int n = 1;
  for (int i = 0; i < d; ++i) n *= k;
  MatrixXd P(d, n);
  for (int j = 0; j < n; ++j) {
    int r = j;
    for (int i = 0; i < d; ++i) {
      P(i, j) = double(r % k) / (k - 1);
      r /= k;
    }
  }
  return P;
}

/// Points in a random `rank`-dimensional affine flat of R^d.
inline MatrixXd in_flat(int d, int rank, int n, std::mt19937& rng) {
  MatrixXd B(d, rank);
  for (int c = 0; c < rank; ++c) B.col(c) = gaussian(d, rng);
  const VectorXd o = gaussian(d, rng);
  MatrixXd P(d, n);
  for (int j = 0; j < n; ++j) P.col(j) = o + B * gaussian(rank, rng);
  return P;
}

/// Columns repeated: every point appears `copies` times, shuffled.
inline MatrixXd with_duplicates(const MatrixXd& P, int copies, std::mt19937& rng) {
  std::vector<int> idx;
  for (int c = 0; c < copies; ++c)
    for (int j = 0; j < P.cols(); ++j) idx.push_back(j);
  std::shuffle(idx.begin(), idx.end(), rng);
  MatrixXd Q(P.rows(), idx.size());
  for (std::size_t j = 0; j < idx.size(); ++j) Q.col(j) = P.col(idx[j]);
  return Q;
}

/// Primitive wrenches of `contacts` contacts x `edges` friction-cone edges (docs/conventions.md
/// section 2): contacts on the unit sphere with inward normals, rho = 1.
inline MatrixXd grasp_wrenches(int contacts, int edges, double mu, std::mt19937& rng) {
  MatrixXd W(6, contacts * edges);
  for (int i = 0; i < contacts; ++i) {
    const Eigen::Vector3d p = gaussian(3, rng).normalized();
    const Eigen::Vector3d n = -p;
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (std::abs(n(a)) < std::abs(n(axis))) axis = a;
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(axis);
    const Eigen::Vector3d t1 = (e - e.dot(n) * n).normalized();
    const Eigen::Vector3d t2 = n.cross(t1);
    for (int j = 0; j < edges; ++j) {
      const double th = 2.0 * M_PI * j / edges;
      const Eigen::Vector3d f = n + mu * (std::cos(th) * t1 + std::sin(th) * t2);
      W.col(i * edges + j) << f, p.cross(f);
    }
  }
  return W;
}

/// Invariants of a full-rank result: unit normals, vertices on their facets, every point
/// inside, neighbours symmetric and sharing a ridge, consistent orientation, vertices = the
/// union of facet vertices.
inline void expect_valid_hull(const MatrixXd& P, const grasp_tool::HullResult& h) {
  const int d = static_cast<int>(P.rows());
  ASSERT_EQ(h.dim, d);
  ASSERT_EQ(h.rank, d);
  const int F = h.num_facets();
  ASSERT_GT(F, d);
  ASSERT_EQ(h.facets.size(), std::size_t(F) * d);
  ASSERT_EQ(h.neighbors.size(), std::size_t(F) * d);
  const double tol = h.tolerance;
  double worst_out = -1e300, worst_on = 0.0;
  std::set<int> used;
  int bad_orientation = 0;
  for (int f = 0; f < F; ++f) {
    const VectorXd a = h.normal(f);
    ASSERT_NEAR(a.norm(), 1.0, 1e-12) << "facet " << f;
    const int* v = &h.facets[std::size_t(f) * d];
    MatrixXd M(d, d);
    M.row(0) = a.transpose();
    for (int r = 1; r < d; ++r) M.row(r) = (P.col(v[r]) - P.col(v[0])).transpose();
    if (!(M.determinant() > 0.0)) ++bad_orientation;
    for (int j = 0; j < d; ++j) {
      used.insert(v[j]);
      worst_on = std::max(worst_on, std::abs(a.dot(P.col(v[j])) - h.offsets[f]));
      const int g = h.neighbors[std::size_t(f) * d + j];
      ASSERT_GE(g, 0);
      ASSERT_LT(g, F);
      const int* u = &h.facets[std::size_t(g) * d];
      // g shares every vertex of f but v[j], and points back to f.
      int shared = 0;
      for (int i = 0; i < d; ++i)
        if (i != j && std::find(u, u + d, v[i]) != u + d) ++shared;
      ASSERT_EQ(shared, d - 1) << "facet " << f << " slot " << j;
      ASSERT_EQ(std::find(u, u + d, v[j]), u + d);
      ASSERT_NE(std::find(h.neighbors.begin() + std::ptrdiff_t(g) * d,
                          h.neighbors.begin() + std::ptrdiff_t(g + 1) * d, f),
                h.neighbors.begin() + std::ptrdiff_t(g + 1) * d);
    }
    for (int q = 0; q < P.cols(); ++q) worst_out = std::max(worst_out, a.dot(P.col(q)) - h.offsets[f]);
  }
  EXPECT_LE(worst_out, tol) << "a point lies outside the hull";
  EXPECT_LE(worst_on, tol) << "a vertex is off its facet's hyperplane";
  EXPECT_EQ(bad_orientation, 0) << "facets not consistently oriented";
  EXPECT_EQ(std::vector<int>(used.begin(), used.end()), h.vertices);
  EXPECT_TRUE(std::is_sorted(h.vertices.begin(), h.vertices.end()));
}

/// Distinct facet hyperplanes [a; b] (unit a), merged when within eps (b relative to scale).
inline std::vector<VectorXd> distinct_planes(const std::vector<VectorXd>& planes, double eps) {
  std::vector<VectorXd> out;
  for (const auto& p : planes) {
    bool found = false;
    for (const auto& q : out)
      if ((p - q).lpNorm<Eigen::Infinity>() <= eps) {
        found = true;
        break;
      }
    if (!found) out.push_back(p);
  }
  return out;
}

inline std::vector<VectorXd> hull_planes(const grasp_tool::HullResult& h, double scale) {
  std::vector<VectorXd> planes;
  const int d = h.dim;
  for (int f = 0; f < h.num_facets(); ++f) {
    VectorXd p(d + 1);
    p << h.normal(f), h.offsets[f] / scale;
    planes.push_back(p);
  }
  return planes;
}

}  // namespace hull_test
