#pragma once
// Small dense kernels for the hull (private). They work on caller-owned arrays of at most
// kMaxHullDim x kMaxHullDim doubles so that nothing allocates on the hot path; D is the
// compile-time dimension or Eigen::Dynamic (then `d` gives it at run time).

#include <Eigen/Core>

#include <cmath>
#include <utility>

namespace grasp_tool::hull_detail {

inline constexpr int kMaxHullDim = 8;

template <int D>
inline int dim_of(int d) {
  return D == Eigen::Dynamic ? d : D;
}

/// Determinant of the row-major d x d matrix `a` (destroyed) by LU with partial pivoting.
template <int D>
double determinant(double* a, int d_runtime) {
  const int d = dim_of<D>(d_runtime);
  double det = 1.0;
  for (int k = 0; k < d; ++k) {
    int p = k;
    double best = std::abs(a[k * d + k]);
    for (int i = k + 1; i < d; ++i) {
      const double v = std::abs(a[i * d + k]);
      if (v > best) {
        best = v;
        p = i;
      }
    }
    if (best == 0.0) return 0.0;
    if (p != k) {
      for (int j = k; j < d; ++j) std::swap(a[k * d + j], a[p * d + j]);
      det = -det;
    }
    const double piv = a[k * d + k];
    det *= piv;
    for (int i = k + 1; i < d; ++i) {
      const double f = a[i * d + k] / piv;
      if (f == 0.0) continue;
      for (int j = k + 1; j < d; ++j) a[i * d + j] -= f * a[k * d + j];
    }
  }
  return det;
}

/// Unit vector x orthogonal to the d-1 rows of the row-major (d-1) x d matrix `a`
/// (destroyed), by Gaussian elimination with full pivoting. Returns false when the rows are
/// (numerically) dependent, i.e. a pivot falls below `rel_pivot` times the first one.
template <int D>
bool null_vector(double* a, int d_runtime, double* x, double rel_pivot = 1e-13) {
  const int d = dim_of<D>(d_runtime);
  const int r = d - 1;
  int perm[kMaxHullDim];
  for (int j = 0; j < d; ++j) perm[j] = j;
  double first = 0.0;
  for (int k = 0; k < r; ++k) {
    int pi = k, pj = k;
    double best = -1.0;
    for (int i = k; i < r; ++i)
      for (int j = k; j < d; ++j) {
        const double v = std::abs(a[i * d + j]);
        if (v > best) {
          best = v;
          pi = i;
          pj = j;
        }
      }
    if (k == 0) first = best;
    if (!(best > rel_pivot * first) || best == 0.0) return false;
    if (pi != k)
      for (int j = 0; j < d; ++j) std::swap(a[k * d + j], a[pi * d + j]);
    if (pj != k) {
      for (int i = 0; i < r; ++i) std::swap(a[i * d + k], a[i * d + pj]);
      std::swap(perm[k], perm[pj]);
    }
    const double piv = a[k * d + k];
    for (int i = k + 1; i < r; ++i) {
      const double f = a[i * d + k] / piv;
      if (f == 0.0) continue;
      for (int j = k; j < d; ++j) a[i * d + j] -= f * a[k * d + j];
    }
  }
  // Upper triangular r x d system with the last (permuted) unknown free: set it to 1.
  double y[kMaxHullDim];
  y[d - 1] = 1.0;
  for (int k = r - 1; k >= 0; --k) {
    double s = a[k * d + d - 1];
    for (int j = k + 1; j < r; ++j) s += a[k * d + j] * y[j];
    y[k] = -s / a[k * d + k];
  }
  double n2 = 0.0;
  for (int j = 0; j < d; ++j) n2 += y[j] * y[j];
  const double inv = 1.0 / std::sqrt(n2);
  for (int j = 0; j < d; ++j) x[perm[j]] = y[j] * inv;
  return true;
}

}  // namespace grasp_tool::hull_detail
