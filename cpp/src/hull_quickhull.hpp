#pragma once
// QuickHull in R^d (Barber, Dobkin, Huhdanpaa 1996), private to the library.
//
// Facets live in a pool with a free list, two records per facet in the workspace: topology
// (vertex ids, neighbour ids, visit mark, flags, distance of the current apex; 64 bytes for
// d = 6) and geometry (unit normal, offset, error bound; 64 bytes for d = 6), so that the walks
// below touch one cache line per facet. One step takes the furthest point p of a facet's
// outside set, finds the facets visible from p by a breadth-first walk over facet neighbours,
// and replaces them by the cone from p over the horizon: each visible facet f with a
// non-visible neighbour g across the ridge opposite slot k gives the new facet "f with slot k
// replaced by p" (which keeps the orientation of f).
// The new facet's hyperplane is the member of the pencil of hyperplanes through that ridge
// (spanned by f's and g's) that contains p: with df = dist(p, f) and dg = dist(p, g),
//     a = df a_g - dg a_f,  b = df b_g - dg b_f   (then normalised and oriented outward),
// O(d) instead of a d x d solve (for df >= 0 > dg a positive combination of outward
// normals). A bound on its error at the vertices is propagated from the parents'; when
// rounding has accumulated the hyperplane is recomputed from the vertices. New facets are
// joined to each other by walking around (d-3)-faces through the visible region.

#include "hull_linalg.hpp"
#include "hull_workspace.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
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
        rounding_(8.0 * d * std::numeric_limits<double>::epsilon() * scale), coplanar_(tol),
        ts_(2 * d_ + 4), gs_(d_ + 2) {
    bind_pool();
  }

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
      int* v = vmut(f);
      int s = 0;
      for (int j = 0; j <= d; ++j)
        if (j != i) v[s++] = w_.simplex[j];
      if (!hyperplane_from_vertices(f)) throw std::runtime_error("convex_hull: degenerate initial simplex");
      err(f) = residual(f) + rounding_;
      if (orientation(f) < 0) std::swap(v[0], v[1]);
    }
    for (int f = 0; f <= d; ++f)
      for (int j = 0; j < d; ++j) {
        const int v = verts(f)[j];
        int m = 0;
        while (w_.simplex[m] != v) ++m;
        nbmut(f)[j] = m;  // facet m omits simplex vertex m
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
      if (!alive(f) || w_.furthest[f] < 0) continue;
      add_point(f);
    }
  }

  int pool_size() const { return w_.pool_size; }
  bool alive(int f) const { return (flags(f) & kAlive) != 0; }
  const int* verts(int f) const { return T_ + std::ptrdiff_t(f) * ts_; }
  const int* neighbors(int f) const { return T_ + std::ptrdiff_t(f) * ts_ + d_; }
  CMap normal(int f) const { return CMap(G_ + std::ptrdiff_t(f) * gs_, d_); }
  double offset(int f) const { return G_[std::ptrdiff_t(f) * gs_ + d_]; }
  CMap pt(int i) const { return CMap(p_ + std::ptrdiff_t(i) * stride_, d_); }
  const Vec& interior() const { return interior_; }

  /// Sign of det[a, v1 - v0, ..., v_{d-1} - v0]: > 0 is the orientation the hull keeps.
  double orientation(int f) const {
    const int d = d_;
    double m[kMaxHullDim * kMaxHullDim];
    const int* v = verts(f);
    for (int j = 0; j < d; ++j) m[j] = normal(f)(j);
    for (int r = 1; r < d; ++r)
      for (int j = 0; j < d; ++j) m[r * d + j] = pt(v[r])(j) - pt(v[0])(j);
    return determinant<D>(m, d);
  }

  /// d! times the volume of the simplex (interior point, facet f): its height h = b - a.c
  /// times (d-1)! times the facet's (d-1)-volume, which is that of its projection along the
  /// axis i where |a_i| is largest, divided by |a_i| (a (d-1) x (d-1) determinant, not d x d).
  double cone_volume(int f) const {
    const int d = d_;
    const auto a = normal(f);
    int i = 0;
    for (int j = 1; j < d; ++j)
      if (std::abs(a(j)) > std::abs(a(i))) i = j;
    double m[kMaxHullDim * kMaxHullDim];
    const int* v = verts(f);
    for (int r = 1; r < d; ++r)
      for (int j = 0, c = 0; j < d; ++j)
        if (j != i) m[(r - 1) * (d - 1) + c++] = pt(v[r])(j) - pt(v[0])(j);
    constexpr int Dm1 = D == Eigen::Dynamic ? Eigen::Dynamic : D - 1;
    const double h = offset(f) - a.dot(interior_);
    return std::abs(h * determinant<Dm1>(m, d - 1) / a(i));
  }

  double distance(int f, int q) const { return normal(f).dot(pt(q)) - offset(f); }

 private:
  static constexpr int kVisible = 1, kAlive = 2;

  // Topology record: verts[d], nb[d], mark, flags | apex_slot << 8, apex distance (a double
  // in two ints, accessed by memcpy).
  int* vmut(int f) { return T_ + std::ptrdiff_t(f) * ts_; }
  int* nbmut(int f) { return T_ + std::ptrdiff_t(f) * ts_ + d_; }
  int nb(int f, int j) const { return T_[std::ptrdiff_t(f) * ts_ + d_ + j]; }
  unsigned& mark(int f) { return reinterpret_cast<unsigned&>(T_[std::ptrdiff_t(f) * ts_ + 2 * d_]); }
  int flags(int f) const { return T_[std::ptrdiff_t(f) * ts_ + 2 * d_ + 1]; }
  int& flags_mut(int f) { return T_[std::ptrdiff_t(f) * ts_ + 2 * d_ + 1]; }
  bool visible(int f) const { return (flags(f) & kVisible) != 0; }
  int apex_slot(int f) const { return flags(f) >> 8; }
  double apex_dist(int f) const {
    double x;
    std::memcpy(&x, T_ + std::ptrdiff_t(f) * ts_ + 2 * d_ + 2, sizeof x);
    return x;
  }
  void set_apex_dist(int f, double x) { std::memcpy(T_ + std::ptrdiff_t(f) * ts_ + 2 * d_ + 2, &x, sizeof x); }
  // Geometry record: normal[d], offset, error bound.
  MMap normal_mut(int f) { return MMap(G_ + std::ptrdiff_t(f) * gs_, d_); }
  double& offset_mut(int f) { return G_[std::ptrdiff_t(f) * gs_ + d_]; }
  double& err(int f) { return G_[std::ptrdiff_t(f) * gs_ + d_ + 1]; }

  /// Records start on 64-byte boundaries (the buffers carry 64 bytes of slack for that).
  void bind_pool() {
    auto align = [](auto* p) {
      const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(p);
      return reinterpret_cast<decltype(p)>((a + 63) & ~std::uintptr_t(63));
    };
    T_ = w_.topo.empty() ? nullptr : align(w_.topo.data());
    G_ = w_.geo.empty() ? nullptr : align(w_.geo.data());
    // Bounded by every per-facet buffer: a workspace used in another dimension before has
    // records of another size.
    capacity_ = w_.topo.empty() ? 0
                                : static_cast<int>(std::min({(w_.topo.size() - 16) / ts_,
                                                             (w_.geo.size() - 8) / gs_,
                                                             w_.out_head.size()}));
  }

  void reserve_pool(int nf) {
    if (nf <= capacity_) return;
    const std::size_t n = std::max<std::size_t>(nf, 2 * std::size_t(capacity_));
    // Keep the records of the facets built so far (alloc grows the pool mid-build).
    const std::size_t used = std::size_t(w_.pool_size);
    std::vector<int> topo(n * ts_ + 16);
    std::vector<double> geo(n * gs_ + 8);
    if (used > 0) {
      int* t = topo.data() + ((64 - reinterpret_cast<std::uintptr_t>(topo.data()) % 64) % 64) / 4;
      double* g = geo.data() + ((64 - reinterpret_cast<std::uintptr_t>(geo.data()) % 64) % 64) / 8;
      std::memcpy(t, T_, used * ts_ * sizeof(int));
      std::memcpy(g, G_, used * gs_ * sizeof(double));
    }
    w_.topo.swap(topo);
    w_.geo.swap(geo);
    if (w_.out_head.size() < n) {
      w_.out_head.resize(n);
      w_.furthest.resize(n);
      w_.furthest_dist.resize(n);
    }
    bind_pool();
  }

  int alloc() {
    int f;
    if (!w_.free_ids.empty()) {
      f = w_.free_ids.back();
      w_.free_ids.pop_back();
    } else {
      f = w_.pool_size;
      if (f + 1 > capacity_) reserve_pool(f + 1);
      ++w_.pool_size;
    }
    w_.out_head[f] = -1;
    w_.furthest[f] = -1;
    w_.furthest_dist[f] = 0.0;
    flags_mut(f) = kAlive;
    mark(f) = 0;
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
    const int* v = verts(f);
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
    offset_mut(f) = b;
    return true;
  }

  double residual(int f) const {
    double r = 0.0;
    for (int j = 0; j < d_; ++j) r = std::max(r, std::abs(distance(f, verts(f)[j])));
    return r;
  }

  void next_epoch() {
    if (++w_.epoch == 0) {  // wrapped: clear the marks once
      for (int f = 0; f < capacity_; ++f) mark(f) = 0;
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
    const auto P = pt(p);
    w_.vis_list.clear();
    w_.vis_list.push_back(f0);
    mark(f0) = ep;
    flags_mut(f0) |= kVisible;
    set_apex_dist(f0, w_.furthest_dist[f0]);
    for (std::size_t i = 0; i < w_.vis_list.size(); ++i) {
      const int f = w_.vis_list[i];
      for (int j = 0; j < d; ++j) {
        const int g = nb(f, j);
        if (mark(g) == ep) continue;
        mark(g) = ep;
        const double dist = normal(g).dot(P) - offset(g);
        set_apex_dist(g, dist);
        if (dist > -coplanar_) {
          flags_mut(g) |= kVisible;
          w_.vis_list.push_back(g);
        } else {
          flags_mut(g) &= ~kVisible;
        }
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
        const int g = nb(f, k);
        if (visible(g)) continue;
        const int nf = alloc();  // may move the pool: no record pointers held across it
        int* v = vmut(nf);
        int* n = nbmut(nf);
        const int* fv = verts(f);
        for (int j = 0; j < d; ++j) {
          v[j] = fv[j];
          n[j] = -1;
        }
        v[k] = p;
        flags_mut(nf) = kAlive | (k << 8);
        mark(nf) = ep;  // marked and not visible: a link into the cone
        n[k] = g;
        nbmut(g)[find_slot(neighbors(g), f)] = nf;
        nbmut(f)[k] = nf;  // f is going: its horizon links now lead to the cone
        // dg <= -tol: p is off aff(ridge) by at least tol, so the pencil member is well
        // defined. df < 0 (f visible as coplanar) can flip it: orient by the interior point.
        const double df = apex_dist(f), dg = apex_dist(g);
        MMap a = normal_mut(nf);
        a = df * normal(g) - dg * normal(f);
        const double b = df * offset(g) - dg * offset(f);
        double len = a.norm();
        if (a.dot(interior_) > b) len = -len;
        a /= len;
        offset_mut(nf) = b / len;
        // Error on the vertices: the parents' on the ridge, plus rounding (p is exact).
        const double alen = std::abs(len);
        err(nf) = (std::abs(df) * err(g) + std::abs(dg) * err(f)) / alen +
                  rounding_ * (1.0 + (std::abs(df) + std::abs(dg)) / alen);
        if (err(nf) > 1e-2 * tol_) refine(nf);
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
      flags_mut(f) = 0;  // dead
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
    const double b0 = offset(f), r0 = residual(f);
    double r1 = 0.0;
    if (!hyperplane_from_vertices(f) || (r1 = residual(f)) >= r0 || normal(f).dot(a0) <= 0.0) {
      normal_mut(f) = a0;
      offset_mut(f) = b0;
      err(f) = r0 + rounding_;
    } else {
      err(f) = r1 + rounding_;
    }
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
      const int nf = w_.new_list[i], f = w_.new_parent[i], k = apex_slot(nf);
      for (int s = 0; s < d; ++s) {
        if (s == k || nb(nf, s) >= 0) continue;
        const int n0 = nb(f, s);
        if (!visible(n0)) {  // f's slot s is on the horizon too: the neighbour is its cone facet
          nbmut(n0)[k] = nf;
          nbmut(nf)[s] = n0;
          continue;
        }
        int cur = f, ca = s, b = verts(f)[k];
        for (int step = 0;; ++step) {
          const int nx = nb(cur, ca);
          if (!visible(nx)) {  // a new facet, built from cur at slot ca
            int& back = nbmut(nx)[find_slot(verts(cur), b)];
            if (back >= 0 || step > max_steps) topology_failure();
            back = nf;
            nbmut(nf)[s] = nx;
            break;
          }
          if (step > max_steps) topology_failure();
          const int z = verts(nx)[find_slot(neighbors(nx), cur)];
          ca = find_slot(verts(nx), b);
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
  int ts_, gs_;      // record sizes in ints and doubles
  int* T_ = nullptr;
  double* G_ = nullptr;
  int capacity_ = 0;
  Vec interior_;
};

}  // namespace grasp_tool::hull_detail
