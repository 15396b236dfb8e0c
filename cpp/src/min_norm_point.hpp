#pragma once
// Exact "origin outside conv(P)" certificate by Wolfe's minimum-norm-point algorithm
// (P. Wolfe, "Finding the nearest point in a polytope", Math. Programming 11, 1976), the
// fast path's rejection test. Private to the library.
//
// The algorithm only needs a linear minimisation oracle over P (argmin_p x.p), so it runs on
// the L1 point set (a scan) and on the L-infinity Minkowski sum (a sum of per-contact
// minimisers) alike, without forming the m^n sums. It stops as soon as an iterate x gives a
// separating hyperplane with a margin, min_p x.p > margin |x|: then the origin is outside
// conv(P) (a certificate, independent of convergence). It answers "not separated" when it
// converges to a point of norm ~0 (the origin is in conv(P), perhaps on its boundary) or
// when it meets a numerical degeneracy; the caller then decides with the full hull, so the
// answer never depends on this test beyond the certificate.
#include <Eigen/Core>

#include <cmath>

namespace grasp_tool::detail {

template <int D>
struct MinNormPoint {
  using Vec = Eigen::Matrix<double, D, 1>;

  Eigen::Matrix<double, D, D + 1> corral;  // points of the current corral, columns 0..size-1
  Eigen::Matrix<double, D + 1, 1> lambda;  // their convex weights
  int size = 0;
  int iterations = 0;

  /// Affine minimum-norm point of the corral: weights alpha (sum 1). False when the corral
  /// is (numerically) affinely dependent.
  bool affine_min_norm(Eigen::Matrix<double, D + 1, 1>& alpha) const {
    const int k = size - 1;
    if (k == 0) {
      alpha[0] = 1.0;
      return true;
    }
    // x = q0 + E beta, minimise |x|^2: (E^T E) beta = -E^T q0, solved by Cholesky (k <= D).
    Eigen::Matrix<double, D, D> A;
    Eigen::Matrix<double, D, 1> rhs;
    double diag_max = 0.0;
    for (int i = 0; i < k; ++i) {
      const Vec ei = corral.col(i + 1) - corral.col(0);
      for (int j = 0; j <= i; ++j) A(i, j) = ei.dot(corral.col(j + 1) - corral.col(0));
      rhs[i] = -ei.dot(corral.col(0));
      diag_max = std::max(diag_max, A(i, i));
    }
    // In-place Cholesky of the lower triangle; a tiny pivot means affine dependence.
    const double pivot_floor = 1e-13 * diag_max;
    for (int j = 0; j < k; ++j) {
      double d = A(j, j);
      for (int p = 0; p < j; ++p) d -= A(j, p) * A(j, p);
      if (!(d > pivot_floor)) return false;
      const double l = std::sqrt(d);
      A(j, j) = l;
      for (int i = j + 1; i < k; ++i) {
        double s = A(i, j);
        for (int p = 0; p < j; ++p) s -= A(i, p) * A(j, p);
        A(i, j) = s / l;
      }
    }
    Eigen::Matrix<double, D, 1> y;
    for (int i = 0; i < k; ++i) {
      double s = rhs[i];
      for (int p = 0; p < i; ++p) s -= A(i, p) * y[p];
      y[i] = s / A(i, i);
    }
    double sum = 0.0;
    for (int i = k - 1; i >= 0; --i) {
      double s = y[i];
      for (int p = i + 1; p < k; ++p) s -= A(p, i) * alpha[p + 1];
      alpha[i + 1] = s / A(i, i);
      sum += alpha[i + 1];
    }
    alpha[0] = 1.0 - sum;
    return true;
  }

  Vec point() const {
    Vec x = Vec::Zero();
    for (int i = 0; i < size; ++i) x += lambda[i] * corral.col(i);
    return x;
  }

  void remove(int i) {
    for (int j = i; j + 1 < size; ++j) {
      corral.col(j) = corral.col(j + 1);
      lambda[j] = lambda[j + 1];
    }
    --size;
  }

  /// True when the origin is certified outside conv(P): some iterate x has
  /// min_p x.p > margin |x|. `oracle(x, p)` writes argmin_{p in P} x.p to p and returns x.p;
  /// `start` is any point of P; `scale2` is the squared scale of P (convergence test).
  template <class Oracle>
  bool separated(Oracle& oracle, const Vec& start, double margin, double scale2,
                 int max_iterations = 100) {
    size = 1;
    corral.col(0) = start;
    lambda[0] = 1.0;
    Vec x = start;
    Vec p;
    Eigen::Matrix<double, D + 1, 1> alpha;
    const double converged = 1e-14 * scale2;
    for (iterations = 0; iterations < max_iterations; ++iterations) {
      const double xx = x.squaredNorm();
      const double v = oracle(x, p);
      if (v > margin * std::sqrt(xx)) return true;  // separating hyperplane: certificate
      if (xx - v <= converged) return false;        // x is the min-norm point, |x| ~ distance
      if (size == D + 1) return false;              // cannot happen in exact arithmetic
      corral.col(size) = p;
      lambda[size] = 0.0;
      ++size;
      for (int minor = 0; minor <= D + 1; ++minor) {
        if (!affine_min_norm(alpha)) return false;
        bool interior = true;
        for (int i = 0; i < size; ++i) interior = interior && alpha[i] > 0.0;
        if (interior) {
          lambda.head(size) = alpha.head(size);
          break;
        }
        // Step from lambda towards alpha until a weight hits zero, drop those points.
        double theta = 1.0;
        for (int i = 0; i < size; ++i)
          if (alpha[i] <= 0.0) theta = std::min(theta, lambda[i] / (lambda[i] - alpha[i]));
        for (int i = 0; i < size; ++i) lambda[i] = (1.0 - theta) * lambda[i] + theta * alpha[i];
        int removed = 0;
        for (int i = size - 1; i >= 0; --i)
          if (lambda[i] <= 1e-15) {
            remove(i);
            ++removed;
          }
        if (removed == 0 || size == 0) return false;  // numerical trouble: let the hull decide
        const double total = lambda.head(size).sum();
        lambda.head(size) /= total;
      }
      x = point();
    }
    return false;
  }
};

}  // namespace grasp_tool::detail
