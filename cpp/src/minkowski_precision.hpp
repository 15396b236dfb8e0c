#pragma once
// The precision measure of the L-infinity GWS, max |v| over W = sum_i conv({0} U {w_i1..w_im}),
// exactly and without forming the (m + 1)^n sums. Private to the library.
//
// |v|^2 is convex, so its maximum over W is at a vertex, and every vertex of a Minkowski sum
// is a sum choosing one point per summand: 0 or one edge wrench per contact. Branch and bound
// over the contacts, depth first: with the contacts before k chosen (partial sum a), any
// completion r is a point of T_k = the sum of the remaining contacts' sets, so
//   |a + r|^2 = |a|^2 + 2 a.r + |r|^2 <= |a|^2 + 2 h_k(a) + P_k^2,
// h_k(a) = sum_{i >= k} max(0, max_j a.w_ij) the support of T_k along a and P_k = max |r| over
// T_k, the same problem on fewer contacts, solved first (from the last contact backwards).
// A branch whose bound is at most the incumbent is cut, so the answer is exact. The incumbent
// starts from an ascent (v <- argmax_{p in W} v.p never decreases |v|: |p| >= v.p / |v| >= |v|)
// from the best suffix point with the new contact's edges added, so the search mostly confirms
// it. Contacts are taken in order of decreasing largest wrench norm (tighter bounds early).
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace grasp_tool::detail {

class MinkowskiPrecision {
 public:
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  /// @param prim  6 x (n m) primitive wrenches, column-major (column i*m + j = w_ij).
  /// @return max |v| over the L-infinity set (N).
  double run(const double* prim, int n, int m) {
    prim_ = prim;
    n_ = n;
    m_ = m;
    order_.resize(static_cast<std::size_t>(n));
    norm2_.resize(static_cast<std::size_t>(n) * m);
    contact_max2_.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      double mx = 0.0;
      for (int j = 0; j < m; ++j) {
        const double s = edge(i, j).squaredNorm();
        norm2_[static_cast<std::size_t>(i * m + j)] = s;
        mx = std::max(mx, s);
      }
      contact_max2_[static_cast<std::size_t>(i)] = mx;
    }
    // Insertion sort (n is small; std::stable_sort would allocate a buffer every call).
    std::iota(order_.begin(), order_.end(), 0);
    for (int i = 1; i < n; ++i)
      for (int k = i; k > 0 && contact_max2_[static_cast<std::size_t>(order_[k])] >
                                   contact_max2_[static_cast<std::size_t>(order_[k - 1])]; --k)
        std::swap(order_[k], order_[k - 1]);
    suffix2_.assign(static_cast<std::size_t>(n) + 1, 0.0);
    suffix_point_.assign(static_cast<std::size_t>(n) + 1, Vec6::Zero());
    stack_.resize(static_cast<std::size_t>(n) + 1);
    nodes = 0;
    // P_k for k = n-1 .. 0: each solve uses the exact P of the shorter suffixes in its bounds.
    for (int s = n - 1; s >= 0; --s) solve(s);
    return std::sqrt(suffix2_[0]);
  }

  long nodes = 0;  // branch-and-bound nodes visited by the last run (for tests)

 private:
  Eigen::Map<const Vec6> edge(int contact, int j) const {
    return Eigen::Map<const Vec6>(prim_ + 6 * (static_cast<std::ptrdiff_t>(contact) * m_ + j));
  }

  /// Adds to v the best point of each contact of order[s..n) along u (0 when all are below).
  void argmax_sum(int s, const Vec6& u, Vec6& v) const {
    for (int k = s; k < n_; ++k) {
      const int c = order_[static_cast<std::size_t>(k)];
      double best = 0.0;
      int arg = -1;
      for (int j = 0; j < m_; ++j) {
        const double d = u.dot(edge(c, j));
        if (d > best) {
          best = d;
          arg = j;
        }
      }
      if (arg >= 0) v += edge(c, arg);
    }
  }

  void ascend(int s, Vec6 v) {
    double v2 = v.squaredNorm();
    for (int it = 0; it < 32 && v2 > 0; ++it) {
      Vec6 next = Vec6::Zero();
      argmax_sum(s, v, next);
      const double n2 = next.squaredNorm();
      if (!(n2 > v2)) break;
      v = next;
      v2 = n2;
    }
    if (v2 > best2_) {
      best2_ = v2;
      best_point_ = v;
    }
  }

  void solve(int s) {
    const int c = order_[static_cast<std::size_t>(s)];
    // Feasible starts: the suffix's best point (contact s adds 0), then with each edge added.
    best2_ = suffix2_[static_cast<std::size_t>(s) + 1];
    best_point_ = suffix_point_[static_cast<std::size_t>(s) + 1];
    int arg = 0;
    double top = -1.0;
    for (int j = 0; j < m_; ++j) {
      const double v = (best_point_ + edge(c, j)).squaredNorm();
      if (v > top) {
        top = v;
        arg = j;
      }
    }
    ascend(s, best_point_ + edge(c, arg));
    int longest = 0;
    for (int j = 1; j < m_; ++j)
      if (norm2_[static_cast<std::size_t>(c * m_ + j)] > norm2_[static_cast<std::size_t>(c * m_ + longest)])
        longest = j;
    ascend(s, Vec6(edge(c, longest)));
    stack_[static_cast<std::size_t>(s)].setZero();
    search(s, s);
    suffix2_[static_cast<std::size_t>(s)] = best2_;
    suffix_point_[static_cast<std::size_t>(s)] = best_point_;
  }

  /// Contacts order[s..k) chosen, partial sum stack_[k]; contacts order[k..n) remain.
  void search(int s, int k) {
    ++nodes;
    const Vec6& a = stack_[static_cast<std::size_t>(k)];
    const double a2 = a.squaredNorm();
    const int c = order_[static_cast<std::size_t>(k)];
    if (k == n_ - 1) {  // the last contact: max(|a|^2, max_j |a + w_j|^2) directly
      double best = a2;
      int arg = -1;
      for (int j = 0; j < m_; ++j) {
        const double v = a2 + 2.0 * a.dot(edge(c, j)) + norm2_[static_cast<std::size_t>(c * m_ + j)];
        if (v > best) {
          best = v;
          arg = j;
        }
      }
      if (best > best2_) {
        best2_ = best;
        best_point_ = arg < 0 ? Vec6(a) : Vec6(a + edge(c, arg));
      }
      return;
    }
    if (k > s) {
      // Bound: |a|^2 + 2 h_k(a) + P_k^2 (first the cheaper |a| + P_k >= |a + r|).
      const double pk2 = suffix2_[static_cast<std::size_t>(k)];
      const double loose = std::sqrt(a2) + std::sqrt(pk2);
      if (loose * loose <= best2_) return;
      double h = 0.0;
      for (int q = k; q < n_; ++q) {
        const int cq = order_[static_cast<std::size_t>(q)];
        double mx = 0.0;
        for (int j = 0; j < m_; ++j) mx = std::max(mx, a.dot(edge(cq, j)));
        h += mx;
      }
      if (a2 + 2.0 * h + pk2 <= best2_) return;
    }
    Vec6& next = stack_[static_cast<std::size_t>(k) + 1];
    next = a;
    search(s, k + 1);  // contact c adds nothing
    for (int j = 0; j < m_; ++j) {
      stack_[static_cast<std::size_t>(k) + 1] = stack_[static_cast<std::size_t>(k)] + edge(c, j);
      search(s, k + 1);
    }
  }

  const double* prim_ = nullptr;
  int n_ = 0, m_ = 0;
  std::vector<int> order_;
  std::vector<double> norm2_, contact_max2_, suffix2_;
  std::vector<Vec6, Eigen::aligned_allocator<Vec6>> suffix_point_, stack_;
  double best2_ = 0.0;
  Vec6 best_point_ = Vec6::Zero();
};

}  // namespace grasp_tool::detail
