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
// joined to each other by matching their ridges' keys (vertex bit sets) in a hash table.
// The hot loops are written branch-free where the branch would be unpredictable (is this
// neighbour visible? is this ridge's partner already in the table?): for 24-64 points in 6-D
// a mispredicted branch costs more than the arithmetic it would skip.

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
      : w_(w), p_(points), stride_(stride), drt_(dim_of<D>(d)), n_(n), tol_(tol),
        rounding_(8.0 * d * std::numeric_limits<double>::epsilon() * scale),
        coplanar_(std::max(std::min(tol, w.coplanar_limit), 64.0 * rounding_)),
        fold_limit_(std::max(0.5 * tol, 64.0 * rounding_)),
        diameter_(2.0 * std::sqrt(double(d)) * scale),
        tsrt_(2 * drt_ + 4), gsrt_(drt_ + 2) {
    bind_pool();
  }

  /// Builds the hull of the points w.ids, starting from the full-dimensional simplex
  /// w.simplex (d + 1 point ids). Throws std::runtime_error if the facet complex breaks
  /// (never seen; a guard against a silently wrong hull).
  void build() {
    const int d = d_();
    w_.pool_size = 0;
    w_.free_ids.clear();
    w_.pending.clear();
    w_.dropped.clear();
    w_.near.clear();
    w_.excluded.clear();  // left by a build that threw (alloc resets the flags)
    dipped_ = false;
    ever_dipped_ = false;
    risky_ = false;
    if (static_cast<int>(w_.next.size()) < n_) w_.next.resize(n_);
    if (static_cast<int>(w_.flag.size()) < n_) w_.flag.resize(n_);
    reserve_pool(4 * (d + 1));
    // Ridge-key codes of the points (link_cone): bits when they fit in 64, else hashes.
    exact_codes_ = n_ <= 64;
    if (static_cast<int>(w_.code.size()) < n_) w_.code.resize(n_);
    for (int i = 0; i < n_; ++i) {
      std::uint64_t z = std::uint64_t(i) + 0x9E3779B97F4A7C15ull;  // splitmix64
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      w_.code[i] = exact_codes_ ? (std::uint64_t(1) << i) : (z ^ (z >> 31));
    }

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
      double bd = tol_, top = -1.0;
      for (int f = 0; f <= d; ++f) {
        const double dist = distance(f, q);
        top = std::max(top, dist);
        if (dist > bd) {
          bd = dist;
          best = f;
        }
      }
      if (best >= 0)
        add_outside(best, q, bd);
      else
        drop(q, top);
    }
    for (int f = 0; f <= d; ++f)
      if (w_.furthest[f] >= 0) w_.pending.push_back(f);

    for (int round = 0;; ++round) {
      while (!w_.pending.empty()) {
        const int f = w_.pending.back();
        w_.pending.pop_back();
        if (!alive(f) || w_.furthest[f] < 0) continue;
        add_point(f);
      }
      // A point dropped as inside while up to tol above a facet (w.near) is inside the hull
      // within tol only as far as that facet goes: near a sharp ridge it can be far outside
      // the hull in Euclidean distance, and a later facet cutting that ridge then has it above
      // by more than tol (seen: 1.13 tol, a duplicated 4-contact wrench set jittered by 1e-9).
      // So near points are tested again against the finished hull; those above a facet go
      // back into an outside set and the build goes on.
      // A cone over a facet visible as coplanar (p up to tol below it) dips below that
      // facet's plane, so any point dropped earlier can end up above a new facet by more
      // than tol: then every dropped point is tested again. (No dip: nothing to do; for grasp
      // wrench sets every point is a vertex and the lists are empty.)
      const bool all = dipped_ && !w_.dropped.empty();
      if (!all && w_.near.empty()) break;
      if (round > n_) throw std::runtime_error("convex_hull: points kept leaving the hull (numerical failure)");
      ever_dipped_ |= all;
      dipped_ = false;
      const int moved = (all ? retest(w_.dropped) : 0) + retest(w_.near);
      if (moved == 0) break;
    }
  }

  int pool_size() const { return w_.pool_size; }
  /// Whether the last build met a near-degenerate configuration (see build_cone) after
  /// which the hull should be checked against every point.
  bool risky() const { return risky_; }
  bool alive(int f) const { return (flags(f) & kAlive) != 0; }
  const int* verts(int f) const { return T_ + std::ptrdiff_t(f) * ts_(); }
  const int* neighbors(int f) const { return T_ + std::ptrdiff_t(f) * ts_() + d_(); }
  CMap normal(int f) const { return CMap(G_ + std::ptrdiff_t(f) * gs_(), d_()); }
  double offset(int f) const { return G_[std::ptrdiff_t(f) * gs_() + d_()]; }
  CMap pt(int i) const { return CMap(p_ + std::ptrdiff_t(i) * stride_, d_()); }
  const Vec& interior() const { return interior_; }

  /// Sign of det[a, v1 - v0, ..., v_{d-1} - v0]: > 0 is the orientation the hull keeps.
  double orientation(int f) const {
    const int d = d_();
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
    const int d = d_();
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
  // Compile-time constants for a fixed D: unrolled loops and constant record strides.
  int d_() const { return D == Eigen::Dynamic ? drt_ : D; }
  int ts_() const { return D == Eigen::Dynamic ? tsrt_ : 2 * D + 4; }
  int gs_() const { return D == Eigen::Dynamic ? gsrt_ : D + 2; }
  static constexpr int kVisible = 1, kAlive = 2, kExcluded = 4;

  // Topology record: verts[d], nb[d], mark, flags | apex_slot << 8, apex distance (a double
  // in two ints, accessed by memcpy).
  int* vmut(int f) { return T_ + std::ptrdiff_t(f) * ts_(); }
  int* nbmut(int f) { return T_ + std::ptrdiff_t(f) * ts_() + d_(); }
  int nb(int f, int j) const { return T_[std::ptrdiff_t(f) * ts_() + d_() + j]; }
  unsigned& mark(int f) { return reinterpret_cast<unsigned&>(T_[std::ptrdiff_t(f) * ts_() + 2 * d_()]); }
  int flags(int f) const { return T_[std::ptrdiff_t(f) * ts_() + 2 * d_() + 1]; }
  int& flags_mut(int f) { return T_[std::ptrdiff_t(f) * ts_() + 2 * d_() + 1]; }
  bool visible(int f) const { return (flags(f) & kVisible) != 0; }
  int apex_slot(int f) const { return flags(f) >> 8; }
  double apex_dist(int f) const {
    double x;
    std::memcpy(&x, T_ + std::ptrdiff_t(f) * ts_() + 2 * d_() + 2, sizeof x);
    return x;
  }
  void set_apex_dist(int f, double x) { std::memcpy(T_ + std::ptrdiff_t(f) * ts_() + 2 * d_() + 2, &x, sizeof x); }
  // Geometry record: normal[d], offset, error bound.
  MMap normal_mut(int f) { return MMap(G_ + std::ptrdiff_t(f) * gs_(), d_()); }
  double& offset_mut(int f) { return G_[std::ptrdiff_t(f) * gs_() + d_()]; }
  double& err(int f) { return G_[std::ptrdiff_t(f) * gs_() + d_() + 1]; }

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
                                : static_cast<int>(std::min({(w_.topo.size() - 16) / ts_(),
                                                             (w_.geo.size() - 8) / gs_(),
                                                             w_.out_head.size()}));
  }

  void reserve_pool(int nf) {
    if (nf <= capacity_) return;
    const std::size_t n = std::max<std::size_t>(nf, 2 * std::size_t(capacity_));
    // Keep the records of the facets built so far (alloc grows the pool mid-build).
    const std::size_t used = std::size_t(w_.pool_size);
    std::vector<int> topo(n * ts_() + 16);
    std::vector<double> geo(n * gs_() + 8);
    if (used > 0) {
      int* t = topo.data() + ((64 - reinterpret_cast<std::uintptr_t>(topo.data()) % 64) % 64) / 4;
      double* g = geo.data() + ((64 - reinterpret_cast<std::uintptr_t>(geo.data()) % 64) % 64) / 8;
      std::memcpy(t, T_, used * ts_() * sizeof(int));
      std::memcpy(g, G_, used * gs_() * sizeof(double));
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
    w_.furthest[f] = -1;  // furthest_dist is read only when furthest >= 0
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
    const int d = d_();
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
    for (int j = 0; j < d_(); ++j) r = std::max(r, std::abs(distance(f, verts(f)[j])));
    return r;
  }

  void next_epoch() {
    if (++w_.epoch == 0) {  // wrapped: clear the marks once
      for (int f = 0; f < capacity_; ++f) mark(f) = 0;
      w_.epoch = 1;
    }
  }

  /// A point found inside (within tol of every facet it was tested against, `top` the largest
  /// of those distances) leaves the build: into w.near when it was above one (build tests it
  /// again), else into w.dropped.
  void drop(int q, double top) { (top > 0.0 ? w_.near : w_.dropped).push_back(q); }

  /// Tests the points of `list` against every live facet: those more than tol above one go
  /// into its outside set (and it is queued), the others stay in the list. Returns how many
  /// moved.
  int retest(std::vector<int>& list) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const int q = list[i];
      int best = -1;
      double bd = tol_;
      for (int f = 0; f < w_.pool_size; ++f) {
        if (!alive(f)) continue;
        const double dist = distance(f, q);
        if (dist > bd) {
          bd = dist;
          best = f;
        }
      }
      if (best < 0) {
        list[kept++] = q;
      } else {
        if (w_.furthest[best] < 0) w_.pending.push_back(best);
        add_outside(best, q, bd);
      }
    }
    const int moved = static_cast<int>(list.size() - kept);
    list.resize(kept);
    return moved;
  }

  void add_point(int f0) {
    const int p = w_.furthest[f0];
    find_visible(f0, p);
    build_cone(p);
    // A cone facet folded over (see build_cone): its visible facet is kept, as a horizon
    // facet, and the step is done again.
    for (int round = 0; folded_ && round < num_visible_; ++round) {
      undo_cone();
      find_visible(f0, p);
      build_cone(p);
    }
    if (inverted_)
      throw std::runtime_error("convex_hull: a cone facet came out inverted (numerical failure)");
    if (exact_codes_)
      link_cone<true>();
    else
      link_cone<false>();
    reassign_outside(p);
    for (int f : w_.excluded) flags_mut(f) &= ~kExcluded;
    w_.excluded.clear();
  }

  /// Undoes build_cone (the new facets go back to the free list, the horizon facets' links
  /// back to the visible facets) and clears the visible marks for a new search.
  void undo_cone() {
    const int* hz = w_.horizon.data();
    for (int h = static_cast<int>(w_.new_list.size()) - 1; h >= 0; --h) {
      const int nf = w_.new_list[h], f = hz[h] >> 3, k = hz[h] & 7;
      const int g = nb(nf, k);
      nbmut(g)[find_slot(neighbors(g), nf)] = f;
      flags_mut(nf) = 0;
      w_.free_ids.push_back(nf);
    }
    w_.new_list.clear();
    for (int i = 0; i < num_visible_; ++i) flags_mut(w_.vis_list[i]) &= ~kVisible;
  }

  /// 1. The facets visible from p: breadth-first from f0 over facet neighbours, into
  ///    w.vis_list[0 .. num_visible_). A facet is visible when p is above it or less than
  ///    coplanar_ below it (and it is not kept out by build_cone's fold test): then p is at
  ///    least coplanar_ below every other horizon facet, so the new ridges there are convex by
  ///    a margin that rounding cannot undo (the visible region stays a topological ball for
  ///    degenerate input), and p is that far off the affine hull of their horizon ridges (no
  ///    flat new facet). It also lists the horizon ridges.
  ///    Branch-free: every neighbour's distance, mark and flag are written whether it was seen
  ///    before or not (the same values again), and it is appended to the list always but
  ///    counted only when new and visible; visibility is unpredictable, a mispredicted branch
  ///    costs more than the 6-D dot product.
  void find_visible(int f0, int p) {
    const int d = d_();
    next_epoch();
    const unsigned ep = w_.epoch;
    const auto P = pt(p);
    const std::size_t cap = std::size_t(w_.pool_size) + 2;  // bounds the visible count
    if (w_.vis_list.size() < cap) {
      w_.vis_list.resize(2 * cap);
      w_.new_begin.resize(2 * cap);
      w_.horizon.resize(2 * cap * d);
    }
    int* vis = w_.vis_list.data();
    int* hz = w_.horizon.data();
    int* begin = w_.new_begin.data();
    vis[0] = f0;
    int nv = 1, nh = 0;
    mark(f0) = ep;
    flags_mut(f0) |= kVisible;
    set_apex_dist(f0, w_.furthest_dist[f0]);
    for (int i = 0; i < nv; ++i) {
      const int f = vis[i];
      begin[i] = nh;
      for (int j = 0; j < d; ++j) {
        const int g = nb(f, j);
        const bool seen = mark(g) == ep;
        const double dist = normal(g).dot(P) - offset(g);
        const bool v = (dist > -coplanar_) & ((flags(g) & kExcluded) == 0);
        mark(g) = ep;
        set_apex_dist(g, dist);
        flags_mut(g) = (flags(g) & ~kVisible) | (v ? kVisible : 0);
        vis[nv] = g;
        nv += (!seen) & v;
        hz[nh] = (f << 3) | j;  // a horizon ridge when g is not visible
        nh += !v;
      }
    }
    begin[nv] = nh;
    num_visible_ = nv;
    num_horizon_ = nh;
  }

  /// 2. The cone over the horizon: each visible facet f with a non-visible neighbour g
  ///    across the ridge opposite slot k gives new facet "f with slot k replaced by p". The
  ///    horizon pairs were collected by find_visible (w.horizon; w.new_begin[i] is the first
  ///    of visible facet i); new facets come from the free list as it was before this step
  ///    (the visible facets are freed only at the end).
  void build_cone(int p) {
    const int d = d_();
    const int* hz = w_.horizon.data();
    const int nh = num_horizon_;
    w_.new_list.resize(nh);
    folded_ = false;
    inverted_ = false;
    for (int h = 0; h < nh; ++h) {
      const int f = hz[h] >> 3, k = hz[h] & 7;
      const int g = nb(f, k);
      const int nf = alloc();  // may move the pool: no record pointers held across it
      int* v = vmut(nf);
      int* n = nbmut(nf);
      const int* fv = verts(f);
      for (int j = 0; j < d; ++j) v[j] = fv[j];  // n[] other than n[k]: set by link_cone
      v[k] = p;
      flags_mut(nf) = kAlive | (k << 8);
      n[k] = g;
      nbmut(g)[find_slot(neighbors(g), f)] = nf;
      // The new hyperplane is the member of the pencil through the ridge (spanned by f's and
      // g's) that contains p. dg <= -coplanar_ (unless g was kept out of the visible set): p
      // is off aff(ridge) by at least that, so it is well defined. For df >= 0 it is a positive combination of outward normals, so outward
      // (a.c - b = df (a_g.c - b_g) - dg (a_f.c - b_f) < 0 at the interior point c); df < 0
      // (f visible as coplanar) can flip it: then orient by the interior point.
      const double df = apex_dist(f), dg = apex_dist(g);
      // p within a hundred coplanarity margins of both planes: a sliver whose plane rounding
      // tilts by more than tol far away (near-duplicate points): convex_hull then verifies.
      // (A thousand also caught neighbouring facets of dense spheres, 30k points and more.)
      const bool sliver = std::max(std::abs(df), std::abs(dg)) < 1e2 * coplanar_;
      risky_ |= sliver;
      MMap a = normal_mut(nf);
      a = df * normal(g) - dg * normal(f);
      const double b = df * offset(g) - dg * offset(f);
      const double inv_len = 1.0 / a.norm();
      dipped_ |= df < 0.0;
      // A dip beyond rounding (not exact coplanarity, df ~ -1e-17 in a wrench set) can leave
      // a vertex of a neighbouring facet that was within tol of f's plane above the new facet
      // by more than tol (not v_k: the fold test below covers that one; seen: 1.13 tol, a
      // duplicated wrench set jittered by 1e-9 at a widened tolerance): convex_hull verifies.
      risky_ |= df < -64.0 * rounding_;
      const double inv = (df < 0.0 && a.dot(interior_) > b) ? -inv_len : inv_len;
      a *= inv;
      offset_mut(nf) = b * inv;
      // Error on the vertices: the parents' on the ridge, plus rounding (p is exact).
      err(nf) = (std::abs(df) * err(g) + std::abs(dg) * err(f)) * inv_len +
                rounding_ * (1.0 + (std::abs(df) + std::abs(dg)) * inv_len);
      if (err(nf) > 0.1 * tol_) refine(nf);  // a tenth: decisions at tol keep a 10x margin
      w_.new_list[h] = nf;
      // A fold: for df < 0 the plane rotates inwards about the ridge, and f's vertex v_k ends
      // up above the new facet by -df times a lever arm that is huge when p is close to the
      // ridge's affine hull (seen: 1e7 for a near-duplicate of a ridge vertex, 5e-4 above a
      // facet with tol 1e-10). Or the pencil is noise (p on both planes: only when g was kept
      // out of the visible set). Then f is kept out of the visible set too (p is on or below
      // its plane, so keeping it is right) and the step is done again.
      // v_k is e = (df (a_g.v_k - b_g) - dg (a_f.v_k - b_f)) / |a| above the new facet, with
      // |a| >= |dg| - |df|, |a_g.v_k - b_g| <= diameter and |a_f.v_k - b_f| <= err(f): so a
      // fold needs |dg| (limit - err(f)) < -df (diameter + limit). That bound is tested first,
      // without branches (df < 0 for a third of the visible facets of a wrench set: exact
      // coplanarity, -1e-17), and e itself only when it passes (rare).
      const bool noise = !w_.excluded.empty() && std::abs(df) + std::abs(dg) < 64.0 * rounding_;
      const bool maybe = (df < 0.0) & (std::abs(dg) * (fold_limit_ - err(f)) < -df * (diameter_ + fold_limit_));
      if ((maybe || noise) && (noise || normal(nf).dot(pt(verts(f)[k])) - offset(nf) > fold_limit_))
        keep_out(f);
      // An inverted cone facet: "f with v_k replaced by p" has f's orientation only if p and
      // v_k are on the same side of the hyperplane through the ridge and the interior point.
      // A visible-as-coplanar f (df < 0) with p just below both f and g but beyond the ridge,
      // over g (f and g nearly coplanar: grids, duplicates jittered by 1e-11 to 1e-7), gives a
      // facet whose vertex order is inverted relative to its (right) normal: it overlaps g
      // and the facet complex covers the boundary with degrees +1, +1, -1 there. Seen mostly
      // with p within 25 coplanarity margins of both planes, so tested on slivers only (a
      // d x d determinant; never met in the wrench-set benchmark); f is then kept out of the
      // visible set like a fold (p is below its plane). If f cannot be (the first visible
      // facet), add_point fails the build (a wider tolerance is tried). Not caught here: a
      // cone facet over a flat sliver f (two near-duplicate vertices, v_k within rounding of
      // aff(ridge)) whose ridge with g is non-convex within tol inherits a wrong order even
      // with p well above f (3 facets of 849k in seeds 3 to 6 of the sweep); such builds are
      // risky, and convex_hull's check (valid_hull in hull.cpp) tests every facet's order.
      if (__builtin_expect(sliver, 0)) check_inverted(f, nf);
    }
  }

  /// build_cone's test of a sliver cone facet nf built over visible facet f (out of line:
  /// the determinant would crowd the hot loop).
  __attribute__((noinline, cold)) void check_inverted(int f, int nf) {
    if (orientation(nf) > 0.0) return;
    inverted_ = true;
    risky_ = true;
    keep_out(f);
  }

  /// Keeps visible facet f out of the visible set when this step is done again (folded_):
  /// not the first visible facet (p is above it), and not one already kept out.
  void keep_out(int f) {
    if (f == w_.vis_list[0] || (flags(f) & kExcluded) != 0) return;
    flags_mut(f) |= kExcluded;
    w_.excluded.push_back(f);
    folded_ = true;
    risky_ = true;
  }

  /// 3. Joins the new facets across their ridges through p. A ridge of new facet nf is nf
  ///    minus one vertex s (s != its apex slot); it is keyed by the sum of its vertices'
  ///    codes (w.code: bit i for n <= 64, which makes keys exact; else 64-bit hashes, and the
  ///    vertex sets are compared on a key match) in an open-addressing table. The first
  ///    facet on a ridge inserts it (and sets that neighbour to -1), the second matches it
  ///    and links both; a matched entry stays in the table, marked, so a ridge met once or
  ///    more than twice (four times when the visible region is pinched at a (d-2)-face, which
  ///    a skipped matched entry used to pair arbitrarily) leaves a negative neighbour that the
  ///    final check turns into a topology failure.
  template <bool Exact>
  void link_cone() {
    const int d = d_();
    const int nn = static_cast<int>(w_.new_list.size());
    int bits = 4;
    while ((1 << bits) < 4 * nn * (d - 1)) ++bits;  // load factor <= 1/8 (collisions mispredict)
    const std::size_t size = std::size_t(1) << bits, mask = size - 1;
    const int shift = 64 - bits;
    if (w_.ridge_key.size() < size) {
      w_.ridge_key.resize(size);
      w_.ridge_val.resize(size);
    }
    std::uint64_t* key = w_.ridge_key.data();
    int* val = w_.ridge_val.data();
    if (Exact)
      std::fill(key, key + size, std::uint64_t(0));  // 0: empty
    else
      std::fill(val, val + size, -1);  // -1 empty, <= -2 matched, else facet << 3 | slot
    const std::uint64_t* code = w_.code.data();
    const int* news = w_.new_list.data();
    // The ridges' keys first, then the table (two simple loops need fewer registers than
    // one: the probe loop then runs without spills).
    const int nr = nn * (d - 1);
    if (static_cast<int>(w_.ridge_id.size()) < nr) {
      w_.ridge_id.resize(2 * nr);
      w_.ridge_r.resize(2 * nr);
    }
    std::uint64_t* rr = w_.ridge_r.data();
    int* rid = w_.ridge_id.data();
    const bool strict = ever_dipped_ || dipped_ || !w_.excluded.empty();
    for (int i = 0, c = 0; i < nn; ++i) {
      const int nf = news[i], k = apex_slot(nf);
      const int* v = verts(nf);
      std::uint64_t h = 0;
      for (int j = 0; j < d; ++j) h += code[v[j]];
      for (int u = 0; u + 1 < d; ++u, ++c) {
        const int s = u + (u >= k);
        rr[c] = h - code[v[s]];
        rid[c] = (nf << 3) | s;
      }
    }
    for (int c = 0; c < nr; ++c) {
      const std::uint64_t r = rr[c];
      const int me = rid[c], nf = me >> 3, s = me & 7;
      std::size_t t = (r * 0x9E3779B97F4A7C15ull) >> shift;
      if (Exact) {
        // Keys are bit sets of d - 1 vertices: (key & ~r) == 0 means equal or empty (0),
        // one test. Which of the two it is is unpredictable: the rest selects by masks,
        // without branches. A matched entry keeps its key, its value gets the sign bit: a
        // third ridge with that key (a visible region pinched at a (d-2)-face: the ridge met
        // four times, which pairs facets arbitrarily and broke orientations) gets a
        // negative neighbour, a topology failure below.
        while ((key[t] & ~r) != 0) t = (t + 1) & mask;
        // (Written like this, the mask a 64-bit one, it costs 0.6% of a 24-point hull in
        // instructions; with a 32-bit mask the compiler's code cost 3%.)
        const std::uint64_t m64 = std::uint64_t(0) - std::uint64_t(key[t] != 0);
        const int m = static_cast<int>(m64);     // all ones when matched
        const int e = (val[t] & m) | (me & ~m);  // the partner, or this ridge itself
        const int live = e & std::numeric_limits<int>::max();
        nbmut(live >> 3)[live & 7] = nf;  // unmatched: a scratch write, overwritten next
        nbmut(nf)[s] = (e >> 3) | ~m;     // -1 when unmatched, < 0 on a third ridge
        key[t] = r;
        val[t] = me | (m & std::numeric_limits<int>::min());
      } else {
        // A matched entry keeps its first ridge as -2 - (facet << 3 | slot): a third ridge
        // on it is a topology failure (see the exact case). Probing matched entries costs 6%
        // of a 3-D sphere's hull, so only once a cone has dipped or facets were kept out
        // (in exact arithmetic the visible region is a ball while the hull is convex).
        int e;
        if (strict) {
          for (;; t = (t + 1) & mask) {
            e = val[t];
            const int x = e >= 0 ? e : -2 - e;
            if (e == -1 || (key[t] == r && same_ridge(nf, s, x >> 3, x & 7))) break;
          }
          if (e < -1) topology_failure();
        } else {
          for (;; t = (t + 1) & mask) {
            e = val[t];
            if (e == -1 || (e >= 0 && key[t] == r && same_ridge(nf, s, e >> 3, e & 7))) break;
          }
        }
        if (e >= 0) {
          nbmut(e >> 3)[e & 7] = nf;
          nbmut(nf)[s] = e >> 3;
          val[t] = -2 - e;
        } else {
          nbmut(nf)[s] = -1;
          key[t] = r;
          val[t] = me;
        }
      }
    }
    int all = 0;  // the sign bit of any -1 left
    for (int i = 0; i < nn; ++i)
      for (int j = 0; j < d; ++j) all |= nb(news[i], j);
    if (all < 0) topology_failure();
  }

  /// Whether facet a minus its slot sa has the vertices of facet b minus its slot sb.
  bool same_ridge(int a, int sa, int b, int sb) const {
    const int* va = verts(a);
    const int* vb = verts(b);
    for (int j = 0; j < d_(); ++j) {
      if (j == sa) continue;
      bool found = false;
      for (int t = 0; t < d_(); ++t) found |= (t != sb) & (vb[t] == va[j]);
      if (!found) return false;
    }
    return true;
  }

  /// 4. The outside sets of the visible facets go to the new facets (or are inside now);
  ///    then the visible facets are freed.
  void reassign_outside(int p) {
    const int nn = static_cast<int>(w_.new_list.size());
    for (int i = 0; i < num_visible_; ++i) {
      const int f = w_.vis_list[i];
      const int own0 = w_.new_begin[i], own1 = w_.new_begin[i + 1];
      for (int q = w_.out_head[f]; q >= 0;) {
        const int nq = w_.next[q];
        if (q != p) {
          bool placed = false;
          double top = -1.0;
          // The cone facets built on f's own horizon ridges are the likeliest.
          for (int t = own0; t < own1 && !placed; ++t) placed = try_place(w_.new_list[t], q, top);
          for (int t = 0; t < nn && !placed; ++t)
            if (t < own0 || t >= own1) placed = try_place(w_.new_list[t], q, top);
          if (!placed) drop(q, top);
        }
        q = nq;
      }
      flags_mut(f) = 0;  // dead
      w_.free_ids.push_back(f);
    }
    for (int nf : w_.new_list)
      if (w_.furthest[nf] >= 0) w_.pending.push_back(nf);
  }

  bool try_place(int f, int q, double& top) {
    const double dist = distance(f, q);
    top = std::max(top, dist);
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

  /// The slot of value v among the d entries at x (present by construction). Branch-free for
  /// a fixed dimension: these searches are short and unpredictable.
  int find_slot(const int* x, int v) const {
    if (D != Eigen::Dynamic) {
      int j = 0;
      for (int t = 1; t < kMax; ++t) j |= t & -static_cast<int>(x[t] == v);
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
  int drt_;  // the dimension at run time (D when fixed)
  int n_;
  double tol_;
  double rounding_;  // rounding error of one distance evaluation
  // A facet with p less than coplanar_ below it is visible (coplanar): tol, but at most
  // w.coplanar_limit (1e-10 of the scale unless convex_hull widened it) and at least 64
  // roundings (so tolerance 0 works too). Visible-as-coplanar facets keep the visible region
  // a ball for degenerate input (exactly coplanar points differ by rounding only), but the
  // cone over such a facet dips below its plane by up to coplanar_ (see build_cone's folds):
  // with a large user tolerance (1e-4) uncapped, a vertex ended up 0.2 above a facet.
  double coplanar_;
  double fold_limit_;  // how far a visible facet's vertex may end up above its cone facet
  double diameter_;    // bounds any distance between input points: 2 sqrt(d) scale
  int tsrt_, gsrt_;  // record sizes in ints and doubles (at run time)
  int* T_ = nullptr;
  double* G_ = nullptr;
  int capacity_ = 0;
  Vec interior_;
  int num_visible_ = 0, num_horizon_ = 0;
  bool dipped_ = false;  // a cone was built over a facet visible as coplanar
  bool ever_dipped_ = false;  // dipped_ was set in this build (and reset by build's rounds)
  bool folded_ = false;  // build_cone: a cone facet folded over (then undo_cone, again)
  bool inverted_ = false;  // build_cone: a cone facet came out inverted (see there)
  bool risky_ = false;   // a sliver or a fold was met: the caller should verify the hull
  bool exact_codes_ = false;  // ridge keys are vertex bit sets (n <= 64)
};

}  // namespace grasp_tool::hull_detail
