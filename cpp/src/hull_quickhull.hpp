#pragma once
// QuickHull in R^d (Barber, Dobkin, Huhdanpaa 1996), private to the library.
//
// Facets live in a pool (structure of arrays in the workspace) with a free list. One step
// takes the furthest point p of a facet's outside set, finds the facets visible from p by a
// breadth-first walk over facet neighbours, and replaces them by the cone from p over the
// horizon: each visible facet f with a non-visible neighbour g across the ridge opposite slot
// k gives the new facet "f with slot k replaced by p" (which keeps the orientation of f).
// The new facet's hyperplane is the member of the pencil of hyperplanes through that ridge
// (spanned by f's and g's) that contains p: with df = dist(p, f) and dg = dist(p, g),
//     a = df a_g - dg a_f,  b = df b_g - dg b_f   (then normalised and oriented outward),
// O(d) instead of a d x d solve (for df >= 0 > dg a positive combination of outward normals). Its residual on the facet's vertices is checked and, when rounding has accumulated,
// the hyperplane is recomputed from the vertices. New facets are joined to each other across
// their ridges through the apex by hashing the ridges' other d-2 vertex ids.

#include "hull_linalg.hpp"
#include "hull_workspace.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace grasp_tool::hull_detail {

template <int D>
class QuickHull {
 public:
  static constexpr int kMax = D == Eigen::Dynamic ? kMaxHullDim : D;
  using Vec = Eigen::Matrix<double, D, 1, 0, kMax, 1>;
  using CMap = Eigen::Map<const Vec>;
  using MMap = Eigen::Map<Vec>;

  QuickHull(HullWorkspace::Impl& w, const double* points, Eigen::Index stride, int d, int n,
            double tol, double scale)
      : w_(w), p_(points), stride_(stride), d_(dim_of<D>(d)), n_(n), tol_(tol),
        rounding_(8.0 * d * std::numeric_limits<double>::epsilon() * scale), coplanar_(tol) {}

  /// Builds the hull of the points w.ids, starting from the full-dimensional simplex
  /// w.simplex (d + 1 point ids). Throws std::runtime_error if the facet complex breaks
  /// (never seen; a guard against a silently wrong hull).
  void build() {
    const int d = d_;
    w_.pool_size = 0;
    w_.free_ids.clear();
    w_.pending.clear();
    if (static_cast<int>(w_.next.size()) < n_) w_.next.resize(n_);
    if (static_cast<int>(w_.flag.size()) < n_) w_.flag.resize(n_);
    reserve_pool(4 * (d + 1));

    // Interior point: the centroid of the initial simplex; every later hull contains it.
    interior_.setZero(d);
    for (int i = 0; i <= d; ++i) interior_ += pt(w_.simplex[i]);
    interior_ /= double(d + 1);

    // The d + 1 facets of the simplex: facet i omits simplex vertex i.
    for (int i = 0; i <= d; ++i) {
      const int f = alloc();
      int s = 0;
      for (int j = 0; j <= d; ++j)
        if (j != i) w_.verts[f * d + s++] = w_.simplex[j];
      if (!hyperplane_from_vertices(f)) throw std::runtime_error("convex_hull: degenerate initial simplex");
      w_.err[f] = residual(f) + rounding_;
      if (orientation(f) < 0) std::swap(w_.verts[f * d], w_.verts[f * d + 1]);
    }
    for (int f = 0; f <= d; ++f)
      for (int j = 0; j < d; ++j) {
        const int v = w_.verts[f * d + j];
        int m = 0;
        while (w_.simplex[m] != v) ++m;
        w_.nb[f * d + j] = m;  // facet m omits simplex vertex m
      }

    // Initial outside sets: each point goes to the facet it is furthest above.
    for (int q : w_.ids) w_.flag[q] = 0;
    for (int i = 0; i <= d; ++i) w_.flag[w_.simplex[i]] = 1;
    for (int q : w_.ids) {
      if (w_.flag[q]) continue;
      w_.flag[q] = 1;  // duplicates in ids are taken once
      int best = -1;
      double bd = tol_;
      for (int f = 0; f <= d; ++f) {
        const double dist = distance(f, q);
        if (dist > bd) {
          bd = dist;
          best = f;
        }
      }
      if (best >= 0) add_outside(best, q, bd);
    }
    for (int f = 0; f <= d; ++f)
      if (w_.furthest[f] >= 0) w_.pending.push_back(f);

    while (!w_.pending.empty()) {
      const int f = w_.pending.back();
      w_.pending.pop_back();
      if (!w_.alive[f] || w_.furthest[f] < 0) continue;
      add_point(f);
    }
  }

  int pool_size() const { return w_.pool_size; }
  bool alive(int f) const { return w_.alive[f] != 0; }
  CMap normal(int f) const { return CMap(w_.normal.data() + std::ptrdiff_t(f) * d_, d_); }
  CMap pt(int i) const { return CMap(p_ + std::ptrdiff_t(i) * stride_, d_); }
  const Vec& interior() const { return interior_; }

  /// Sign of det[a, v1 - v0, ..., v_{d-1} - v0]: > 0 is the orientation the hull keeps.
  double orientation(int f) const {
    const int d = d_;
    double m[kMaxHullDim * kMaxHullDim];
    const int* v = &w_.verts[f * d];
    for (int j = 0; j < d; ++j) m[j] = w_.normal[f * d + j];
    for (int r = 1; r < d; ++r)
      for (int j = 0; j < d; ++j) m[r * d + j] = pt(v[r])(j) - pt(v[0])(j);
    return determinant<D>(m, d);
  }

  /// d! times the volume of the simplex (interior point, facet f).
  double cone_volume(int f) const {
    const int d = d_;
    double m[kMaxHullDim * kMaxHullDim];
    const int* v = &w_.verts[f * d];
    for (int r = 0; r < d; ++r)
      for (int j = 0; j < d; ++j) m[r * d + j] = pt(v[r])(j) - interior_(j);
    return std::abs(determinant<D>(m, d));
  }

  double distance(int f, int q) const { return normal(f).dot(pt(q)) - w_.offset[f]; }

 private:
  MMap normal_mut(int f) { return MMap(w_.normal.data() + std::ptrdiff_t(f) * d_, d_); }

  void reserve_pool(int nf) {
    if (static_cast<int>(w_.offset.size()) >= nf &&
        w_.normal.size() >= std::size_t(nf) * static_cast<std::size_t>(d_))
      return;
    const std::size_t n = std::max<std::size_t>(nf, 2 * w_.offset.size());
    const std::size_t nd = n * static_cast<std::size_t>(d_);
    w_.normal.resize(std::max(w_.normal.size(), nd));
    w_.verts.resize(std::max(w_.verts.size(), nd));
    w_.nb.resize(std::max(w_.nb.size(), nd));
    w_.offset.resize(n);
    w_.err.resize(n);
    w_.apex_slot.resize(n);
    w_.out_head.resize(n);
    w_.furthest.resize(n);
    w_.furthest_dist.resize(n);
    w_.mark.resize(n, 0u);
    w_.apex_dist.resize(n);
    w_.visible.resize(n);
    w_.alive.resize(n);
  }

  int alloc() {
    int f;
    if (!w_.free_ids.empty()) {
      f = w_.free_ids.back();
      w_.free_ids.pop_back();
    } else {
      f = w_.pool_size++;
      if (f >= static_cast<int>(w_.offset.size()) ||
          std::size_t(f + 1) * static_cast<std::size_t>(d_) > w_.normal.size())
        reserve_pool(f + 1);
    }
    w_.out_head[f] = -1;
    w_.furthest[f] = -1;
    w_.furthest_dist[f] = 0.0;
    w_.alive[f] = 1;
    w_.visible[f] = 0;
    w_.apex_slot[f] = -1;
    w_.mark[f] = 0;
    return f;
  }

  void add_outside(int f, int q, double dist) {
    w_.next[q] = w_.out_head[f];
    w_.out_head[f] = q;
    if (dist > w_.furthest_dist[f] || w_.furthest[f] < 0) {
      w_.furthest[f] = q;
      w_.furthest_dist[f] = dist;
    }
  }

  /// Hyperplane through the facet's d vertices, oriented away from the interior point.
  bool hyperplane_from_vertices(int f) {
    const int d = d_;
    double m[kMaxHullDim * kMaxHullDim];
    const int* v = &w_.verts[f * d];
    for (int r = 1; r < d; ++r)
      for (int j = 0; j < d; ++j) m[(r - 1) * d + j] = pt(v[r])(j) - pt(v[0])(j);
    double x[kMaxHullDim];
    if (!null_vector<D>(m, d, x)) return false;
    MMap a = normal_mut(f);
    for (int j = 0; j < d; ++j) a(j) = x[j];
    // Offset averaged over the vertices: the plane fits all of them equally well.
    double b = 0.0;
    for (int r = 0; r < d; ++r) b += a.dot(pt(v[r]));
    b /= d;
    if (a.dot(interior_) > b) {
      a = -a;
      b = -b;
    }
    w_.offset[f] = b;
    return true;
  }

  double residual(int f) const {
    const int d = d_;
    double r = 0.0;
    for (int j = 0; j < d; ++j) r = std::max(r, std::abs(distance(f, w_.verts[f * d + j])));
    return r;
  }

  void next_epoch() {
    if (++w_.epoch == 0) {  // wrapped: clear the marks once
      std::fill(w_.mark.begin(), w_.mark.end(), 0u);
      w_.epoch = 1;
    }
  }

  void add_point(int f0) {
    const int d = d_;
    const int p = w_.furthest[f0];

    // 1. Visible facets: breadth-first from f0. A facet is visible when p is above it or
    //    on its hyperplane within tol: then p is at least tol below every horizon facet,
    //    so the new ridges there are convex by a margin that rounding cannot undo (the
    //    visible region stays a topological ball for degenerate input), and p is at least
    //    tol off the affine hull of every horizon ridge (no flat new facet).
    next_epoch();
    const unsigned ep = w_.epoch;
    w_.vis_list.clear();
    w_.vis_list.push_back(f0);
    w_.mark[f0] = ep;
    w_.visible[f0] = 1;
    w_.apex_dist[f0] = w_.furthest_dist[f0];
    for (std::size_t i = 0; i < w_.vis_list.size(); ++i) {
      const int f = w_.vis_list[i];
      for (int j = 0; j < d; ++j) {
        const int g = w_.nb[f * d + j];
        if (w_.mark[g] == ep) continue;
        w_.mark[g] = ep;
        const double dist = distance(g, p);
        w_.apex_dist[g] = dist;
        w_.visible[g] = dist > -coplanar_;
        if (dist > -coplanar_) w_.vis_list.push_back(g);
      }
    }

    // 2. The cone over the horizon. New facets come from the free list as it was before this
    //    step (the visible facets are freed only at the end).
    w_.new_list.clear();
    w_.new_parent.clear();
    if (w_.new_begin.size() < w_.vis_list.size() + 1) w_.new_begin.resize(2 * w_.vis_list.size() + 1);
    for (std::size_t i = 0; i < w_.vis_list.size(); ++i) {
      const int f = w_.vis_list[i];
      w_.new_begin[i] = static_cast<int>(w_.new_list.size());
      for (int k = 0; k < d; ++k) {
        const int g = w_.nb[f * d + k];
        if (w_.visible[g]) continue;
        const int nf = alloc();
        for (int j = 0; j < d; ++j) {
          w_.verts[nf * d + j] = w_.verts[f * d + j];
          w_.nb[nf * d + j] = -1;
        }
        w_.verts[nf * d + k] = p;
        w_.apex_slot[nf] = k;
        w_.nb[nf * d + k] = g;
        for (int j = 0; j < d; ++j)
          if (w_.nb[g * d + j] == f) {
            w_.nb[g * d + j] = nf;
            break;
          }
        w_.nb[f * d + k] = nf;  // f is going: its horizon links now lead to the cone
        // dg <= -tol: p is off aff(ridge) by at least tol, so the pencil member is well
        // defined. df < 0 (f visible as coplanar) can flip it: orient by the interior point.
        const double df = w_.apex_dist[f], dg = w_.apex_dist[g];
        MMap a = normal_mut(nf);
        a = df * normal(g) - dg * normal(f);
        double b = df * w_.offset[g] - dg * w_.offset[f];
        double len = a.norm();
        if (a.dot(interior_) > b) len = -len;
        a /= len;
        w_.offset[nf] = b / len;
        // Error on the vertices: the parents' on the ridge, plus rounding (p is exact).
        const double alen = std::abs(len);
        w_.err[nf] = (std::abs(df) * w_.err[g] + std::abs(dg) * w_.err[f]) / alen +
                     rounding_ * (1.0 + (std::abs(df) + std::abs(dg)) / alen);
        if (w_.err[nf] > 1e-2 * tol_) refine(nf);
        w_.new_list.push_back(nf);
        w_.new_parent.push_back(f);
      }
    }
    w_.new_begin[w_.vis_list.size()] = static_cast<int>(w_.new_list.size());

    // 3. Join the new facets across their ridges through p.
    link_new_facets();

    // 4. Outside sets of the visible facets go to the new facets (or are inside now).
    const int nn = static_cast<int>(w_.new_list.size());
    for (std::size_t i = 0; i < w_.vis_list.size(); ++i) {
      const int f = w_.vis_list[i];
      const int own0 = w_.new_begin[i], own1 = w_.new_begin[i + 1];
      for (int q = w_.out_head[f]; q >= 0;) {
        const int nq = w_.next[q];
        if (q != p) {
          bool placed = false;
          // The cone facets built on f's own horizon ridges are the likeliest.
          for (int t = own0; t < own1 && !placed; ++t) placed = try_place(w_.new_list[t], q);
          for (int t = 0; t < nn && !placed; ++t)
            if (t < own0 || t >= own1) placed = try_place(w_.new_list[t], q);
        }
        q = nq;
      }
      w_.alive[f] = 0;
      w_.free_ids.push_back(f);
    }
    for (int nf : w_.new_list)
      if (w_.furthest[nf] >= 0) w_.pending.push_back(nf);
  }

  bool try_place(int f, int q) {
    const double dist = distance(f, q);
    if (dist <= tol_) return false;
    add_outside(f, q, dist);
    return true;
  }

  /// Recomputes the hyperplane of new facet f from its vertices when that fits them better
  /// than the pencil's (rounding accumulated over many generations of facets).
  void refine(int f) {
    Vec a0 = normal(f);
    const double b0 = w_.offset[f], r0 = residual(f);
    double r1 = 0.0;
    if (!hyperplane_from_vertices(f) || (r1 = residual(f)) >= r0 || normal(f).dot(a0) <= 0.0) {
      normal_mut(f) = a0;
      w_.offset[f] = b0;
      w_.err[f] = r0 + rounding_;
    } else {
      w_.err[f] = r1 + rounding_;
    }
  }

  /// Hash of a vertex id; ridge keys are sums of these (order-free), so it must be
  /// non-linear, or keys would only depend on the sum of the ids.
  static unsigned mix(int v) {
    unsigned x = static_cast<unsigned>(v) * 0x9E3779B9u;
    x ^= x >> 16;
    x *= 0x85EBCA6Bu;
    x ^= x >> 13;
    x *= 0xC2B2AE35u;
    x ^= x >> 16;
    return x;
  }

  /// Joins the new facets across their ridges through the apex p. The ridge of new facet
  /// nf (built from visible f at slot k) opposite slot s is p + sigma, sigma = f minus its
  /// vertices a = f[s] and b = f[k]. The facets around the (d-3)-face sigma form a cycle; from
  /// f, walk it away from the horizon ridge through visible facets (each step crosses the ridge
  /// sigma + {b} into sigma + {b, z}, then continues opposite b) until a link leads to a new
  /// facet: the cone facet on the other horizon ridge through sigma, which is nf's neighbour.
  /// Visible facets' horizon links were redirected to their new facets for this.
  void link_new_facets() {
    const int d = d_;
    const int nn = static_cast<int>(w_.new_list.size());
    const int max_steps = static_cast<int>(w_.vis_list.size()) + 1;
    for (int i = 0; i < nn; ++i) {
      const int nf = w_.new_list[i], f = w_.new_parent[i], k = w_.apex_slot[nf];
      for (int s = 0; s < d; ++s) {
        if (s == k || w_.nb[nf * d + s] >= 0) continue;
        int cur = f, ca = s, b = w_.verts[f * d + k];
        for (int step = 0;; ++step) {
          const int nx = w_.nb[cur * d + ca];
          if (!w_.visible[nx]) {  // a new facet, built from cur at slot ca
            const int sb = slot_of(cur, b);
            int& back = w_.nb[nx * d + sb];
            if (back >= 0 || step > max_steps) topology_failure();
            back = nf;
            w_.nb[nf * d + s] = nx;
            break;
          }
          if (step > max_steps) topology_failure();
          const int z = w_.verts[nx * d + find_slot(&w_.nb[nx * d], cur)];
          ca = slot_of(nx, b);
          b = z;
          cur = nx;
        }
      }
    }
  }

  /// The slot of value v among the d entries at x (present by construction). Branch-free for
  /// a fixed dimension: the searches in the walk are short and unpredictable.
  int find_slot(const int* x, int v) const {
    if (D != Eigen::Dynamic) {
      int j = 0;
      for (int t = 0; t < kMax; ++t) j += (x[t] == v) ? t : 0;
      return j;
    }
    int j = 0;
    while (x[j] != v) ++j;
    return j;
  }
  int slot_of(int f, int v) const { return find_slot(&w_.verts[f * d_], v); }

  [[noreturn]] static void topology_failure() {
    throw std::runtime_error(
        "convex_hull: the visible region was not a topological ball (numerical failure)");
  }

  HullWorkspace::Impl& w_;
  const double* p_;
  Eigen::Index stride_;
  int d_;
  int n_;
  double tol_;
  double rounding_;  // rounding error of one distance evaluation
  double coplanar_;  // a facet with p less than this below it is visible (coplanar)
  Vec interior_;
};

}  // namespace grasp_tool::hull_detail
