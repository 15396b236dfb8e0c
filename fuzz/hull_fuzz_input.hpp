#pragma once
// Decodes fuzz bytes into a point set and hull options (hull_fuzzer.cpp).
//
// Layout (FuzzedDataProvider, integers from the front): dimension 2..8, generator, point
// count, rng seed, jitter, scale, translation, options; the rest feeds the lattice and raw
// generators (coordinates straight from the bytes, so libFuzzer's mutations reach them).
// Point counts are capped per dimension so one input stays well under a second (8-D hulls of
// random points have tens of thousands of facets at 60 points).
#include "grasp_tool/hull.hpp"

#include <fuzzer/FuzzedDataProvider.h>

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>

namespace hull_fuzz {

struct Case {
  Eigen::MatrixXd points;  // d x N
  grasp_tool::HullOptions options;
  std::string what;        // the generator and its parameters, for failure messages
  int flat_rank = -1;      // the rank it was built with when exact (-1: not known)
  double jitter = 0.0;     // uniform noise added to every coordinate (absolute, before scaling)
};

inline int max_points(int d) {
  static const int cap[9] = {0, 0, 3000, 2000, 400, 150, 80, 50, 32};
  return cap[d];
}

inline const char* kGenerators[] = {"lattice", "raw",  "ball", "sphere",
                                    "flat",    "grid", "duplicates", "cube faces"};

inline Eigen::VectorXd gaussian(int d, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Eigen::VectorXd v(d);
  for (int i = 0; i < d; ++i) v(i) = g(rng);
  return v;
}

/// n points of generator `kind` in R^d (unit scale).
inline Eigen::MatrixXd generate(int kind, int d, int n, std::mt19937_64& rng, FuzzedDataProvider& fdp,
                                Case& c) {
  Eigen::MatrixXd P(d, n);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  switch (kind) {
    case 0:  // small integers: many duplicates, coplanar and collinear subsets
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < d; ++i)
          P(i, j) = fdp.remaining_bytes() ? fdp.ConsumeIntegralInRange(-2, 2) : int(rng() % 5) - 2;
      break;
    case 1:  // raw coordinates from the bytes
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < d; ++i)
          P(i, j) = fdp.remaining_bytes() ? fdp.ConsumeFloatingPointInRange(-1.0, 1.0) : u(rng);
      break;
    case 2:  // in the unit ball
      for (int j = 0; j < n; ++j)
        P.col(j) = gaussian(d, rng).normalized() * std::pow(0.5 * (u(rng) + 1.0), 1.0 / d);
      break;
    case 3:  // on the unit sphere: every point a vertex
      for (int j = 0; j < n; ++j) P.col(j) = gaussian(d, rng).normalized();
      break;
    case 4: {  // in a random affine flat of rank 0..d-1
      const int rank = int(rng() % d);
      Eigen::MatrixXd B(d, rank);
      for (int k = 0; k < rank; ++k) B.col(k) = gaussian(d, rng);
      const Eigen::VectorXd o = gaussian(d, rng);
      for (int j = 0; j < n; ++j) P.col(j) = o + B * gaussian(rank, rng);
      c.flat_rank = rank;
      c.what += " rank " + std::to_string(rank);
      break;
    }
    case 5: {  // the grid {0, 1/(k-1), ..., 1}^d, k^d <= n; or n of the cube's corners
      int k = 2;
      while (std::pow(double(k + 1), d) <= n) ++k;
      k = 2 + int(rng() % (k - 1));
      int m = 1;
      for (int i = 0; i < d; ++i) m *= k;
      P.resize(d, m);
      for (int j = 0; j < m; ++j)
        for (int i = 0, r = j; i < d; ++i, r /= k) P(i, j) = double(r % k) / (k - 1);
      if (m > max_points(d)) {  // 7-D and 8-D: a whole cube is 10^4 to 10^5 facets
        for (int j = m - 1; j > 0; --j) P.col(j).swap(P.col(int(rng() % (j + 1))));
        P.conservativeResize(d, n);
      }
      c.what += " k " + std::to_string(k);
      break;
    }
    case 6: {  // every point of a ball or sphere set 2..4 times, shuffled
      const int copies = 2 + int(rng() % 3), m = std::max(1, n / copies);
      const bool sphere = rng() % 2;
      Eigen::MatrixXd Q(d, m);
      for (int j = 0; j < m; ++j)
        Q.col(j) = gaussian(d, rng).normalized() * (sphere ? 1.0 : std::pow(0.5 * (u(rng) + 1.0), 1.0 / d));
      P.resize(d, m * copies);
      for (int j = 0; j < m * copies; ++j) P.col(j) = Q.col(j % m);
      for (int j = m * copies - 1; j > 0; --j) P.col(j).swap(P.col(int(rng() % (j + 1))));
      c.what += std::string(sphere ? " sphere" : " ball") + " x" + std::to_string(copies);
      break;
    }
    default:  // in the cube [-1, 1]^d with 1..d coordinates snapped to the faces
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < d; ++i) P(i, j) = u(rng);
        const int snap = 1 + int(rng() % d);
        for (int s = 0; s < snap; ++s) P(int(rng() % d), j) = rng() % 2 ? 1.0 : -1.0;
      }
  }
  return P;
}

inline Case decode(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider fdp(data, size);
  Case c;
  const int d = fdp.ConsumeIntegralInRange(2, 8);
  const int kind = fdp.ConsumeIntegralInRange(0, 7);
  // Few points (1..d+2) as often as many.
  const int n = fdp.ConsumeBool() ? fdp.ConsumeIntegralInRange(1, d + 2)
                                  : fdp.ConsumeIntegralInRange(1, max_points(d));
  std::mt19937_64 rng(fdp.ConsumeIntegral<std::uint32_t>());
  const int jitter_exp = fdp.ConsumeIntegralInRange(5, 12);  // 5: none, else 10^-(6..12)
  static const double scales[] = {1.0, 1.0, 1e8, 1e-8, 1e4, 1e-4};
  const double scale = scales[fdp.ConsumeIntegralInRange(0, 5)];
  static const double shifts[] = {0.0, 0.0, 0.0, 1.0, 10.0, 1e4};  // times the scale
  const double shift = shifts[fdp.ConsumeIntegralInRange(0, 5)];
  static const double tols[] = {1e-10, 1e-10, 1e-10, 1e-10, 0.0, 1e-12, 1e-8, 1e-6, 1e-4};
  c.options.relative_tolerance = tols[fdp.ConsumeIntegralInRange(0, 8)];
  c.options.force_general_path = fdp.ConsumeBool();
  c.options.compute_volume = fdp.ConsumeBool();
  c.options.compute_neighbors = true;  // the checks need them
  const bool mixed = fdp.ConsumeBool();  // add a second set of another kind
  c.what = std::string(kGenerators[kind]);
  Eigen::MatrixXd P = generate(kind, d, n, rng, fdp, c);
  if (mixed && P.cols() < max_points(d)) {
    const int kind2 = int(rng() % 8), n2 = 1 + int(rng() % (max_points(d) - P.cols()));
    c.what += " + " + std::string(kGenerators[kind2]);
    const Eigen::MatrixXd Q = generate(kind2, d, n2, rng, fdp, c);
    Eigen::MatrixXd R(d, P.cols() + std::min<Eigen::Index>(Q.cols(), max_points(d)));
    R << P, Q.leftCols(R.cols() - P.cols());
    P = R;
    c.flat_rank = -1;
  }
  if (jitter_exp > 5) {
    c.jitter = std::pow(10.0, -jitter_exp);
    std::uniform_real_distribution<double> u(-c.jitter, c.jitter);
    for (Eigen::Index i = 0; i < P.size(); ++i) P.data()[i] += u(rng);
    c.what += " jitter 1e-" + std::to_string(jitter_exp);
  }
  c.points = (P.array() + shift).matrix() * scale;
  char buf[160];
  std::snprintf(buf, sizeof buf, ", d %d, N %d, scale %g, shift %g, rel tol %g%s%s", d,
                int(c.points.cols()), scale, shift, c.options.relative_tolerance,
                c.options.force_general_path ? ", general path" : "", c.options.compute_volume ? ", volume" : "");
  c.what += buf;
  return c;
}

/// The decoded points as text: "d N" then one point per line (17 significant digits).
inline void write_points(const char* path, const Case& c) {
  std::FILE* f = std::fopen(path, "w");
  if (!f) return;
  std::fprintf(f, "# %s\n%d %d\n", c.what.c_str(), int(c.points.rows()), int(c.points.cols()));
  for (Eigen::Index j = 0; j < c.points.cols(); ++j) {
    for (Eigen::Index i = 0; i < c.points.rows(); ++i)
      std::fprintf(f, "%s%.17g", i ? " " : "", c.points(i, j));
    std::fprintf(f, "\n");
  }
  std::fclose(f);
}

}  // namespace hull_fuzz
