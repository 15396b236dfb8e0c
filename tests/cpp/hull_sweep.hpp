#pragma once
// The near-degenerate sweep of the hull tests (test_hull.cpp, test_hull_regressions.cpp):
// grids, duplicated balls and duplicated wrench sets jittered around the tolerance, and an
// exact test of facet orientation.
#include "hull_test_sets.hpp"

#include <algorithm>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace hull_test {

using grasp_tool::convex_hull;
using grasp_tool::HullResult;

/// Set t (0..8) of the near-degenerate sweep in dimension d: a 3^d grid, 40 points in a ball
/// each twice, or (d = 6) every wrench of a 4-contact grasp twice; then every coordinate
/// jittered uniformly by +-jitter.
inline MatrixXd near_degenerate_set(double jitter, int d, int t, std::mt19937& rng) {
  MatrixXd P;
  if (t % 3 == 0) {
    P = cube_grid(d, 3);
  } else if (t % 3 == 1 || d != 6) {
    P = with_duplicates(in_ball(d, 40, rng), 2, rng);
  } else {
    const MatrixXd G = grasp_wrenches(4, 8, 0.5, rng);
    P.resize(6, 2 * G.cols());
    P << G, G;
  }
  std::uniform_real_distribution<double> u(-jitter, jitter);
  for (Eigen::Index i = 0; i < P.size(); ++i) P.data()[i] += u(rng);
  return P;
}

/// Runs convex_hull over the near-degenerate sweep (108 sets per seed; test_hull.cpp uses seed 3,
/// test_hull_regressions.cpp seeds 3 to 6): check(P, h, where) on every hull returned,
/// error(what) on every std::runtime_error.
template <class Check, class Error>
void near_degenerate_sweep(Check check, Error error, unsigned seed = 3) {
  std::mt19937 rng(seed);
  for (const double jitter : {1e-11, 1e-9, 1e-7})
    for (int d = 3; d <= 6; ++d)
      for (int t = 0; t < 9; ++t) {
        const MatrixXd P = near_degenerate_set(jitter, d, t, rng);
        HullResult h;
        try {
          h = convex_hull(P);
        } catch (const std::runtime_error& e) {
          error(std::string(e.what()));
          continue;
        }
        check(P, h, "seed " + std::to_string(seed) + ", jitter " + std::to_string(jitter) + ", d " + std::to_string(d) + ", set " + std::to_string(t));
      }
}

/// Facets of h whose vertex order disagrees with their outward normal: the convention is
/// det[a, v1 - v0, ..., v_{d-1} - v0] > 0 (a the unit normal, v the facet's vertices in
/// order; HullResult, python/grasp_tool/hull.py). Also counts the ridges across which the
/// two facets induce the same orientation (an exact, combinatorial test: an oriented
/// boundary induces opposite ones), which a fix that only reorders inverted facets fails.
inline std::pair<int, int> orientation_errors(const MatrixXd& P, const HullResult& h) {
  const int d = h.dim;
  int inverted = 0, ridges = 0;
  auto induced = [d](const int* v, int skip, std::vector<int>& out) {
    out.clear();
    for (int j = 0; j < d; ++j)
      if (j != skip) out.push_back(v[j]);
    return skip % 2 ? -1 : 1;  // the boundary of (v0 .. v_{d-1}) has sign (-1)^j at face j
  };
  std::vector<int> rf, rg;
  for (int f = 0; f < h.num_facets(); ++f) {
    const int* v = &h.facets[std::size_t(f) * d];
    MatrixXd M(d, d);
    M.row(0) = h.normal(f).transpose();
    for (int r = 1; r < d; ++r) M.row(r) = (P.col(v[r]) - P.col(v[0])).transpose();
    inverted += !(M.determinant() > 0.0);
    for (int j = 0; j < d; ++j) {
      const int g = h.neighbors[std::size_t(f) * d + j];
      const int* u = &h.facets[std::size_t(g) * d];
      int i = 0;  // the slot of g opposite the shared ridge
      while (i < d && std::find(v, v + d, u[i]) != v + d) ++i;
      int sign = induced(v, j, rf) * induced(u, i, rg);
      for (std::size_t a = 0; a < rf.size(); ++a)  // times the parity taking rf to rg
        if (rf[a] != rg[a]) {
          std::swap(rf[a], *std::find(rf.begin() + a, rf.end(), rg[a]));
          sign = -sign;
        }
      ridges += sign != -1;
    }
  }
  return {inverted, ridges / 2};
}

}  // namespace hull_test
