#pragma once
// Epsilon (the distance from the origin to the boundary of conv(P), P in R^6, the origin
// strictly inside) by an expanding polytope that only grows towards its nearest facet, the
// fast path's alternative to the full hull (the idea of GJK's EPA and of the ray-shooting
// methods for this measure, e.g. Y. Zheng's). Private to the library.
//
// Invariants: Q = conv(vertices) ⊂ conv(P) is a simplicial polytope containing the origin in
// its interior, so each facet's plane a.x = b is found from its 6 vertices v_k by solving
// v_k . u = 1 (a = u / |u|, b = 1 / |u| > 0: outward by construction). Take the facet with
// the smallest b; the support point s of P along a decides:
//   a.s <= b + tol: that plane supports conv(P), so eps(P) <= a.s <= b + tol, and
//                   eps(P) >= eps(Q) = b: epsilon = b (to tol), weakest direction a;
//   otherwise:      add s (remove the facets that see s, cone the horizon to s) and repeat.
// Each point of P is added at most once. A new facet's plane comes from the pencil of planes
// through the ridge it inherits (its two old facets' planes, O(6)); the facet that ends the
// search has its plane solved again from its vertices. Numerical trouble (a singular facet,
// an inconsistent horizon, a start that does not enclose the origin) returns false and the
// caller builds the full hull instead.
#include <Eigen/Core>
#include <Eigen/LU>

#include "grasp_tool/hull.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace grasp_tool::detail {

class ExpandingPolytope {
 public:
  using Vec6 = Eigen::Matrix<double, 6, 1>;

  struct Result {
    double epsilon = 0.0;
    Vec6 direction = Vec6::Zero();
    int facets_created = 0;
    int vertices = 0;
  };

  /// @param simplex  6 x 7 vertices of a simplex of points of P with the origin inside.
  /// @param support  support(a, s): writes argmax_{p in P} a.p to s, returns a.s.
  /// @param scale    max |p| over P (tolerances are relative to it).
  template <class Support>
  bool run(const Eigen::Matrix<double, 6, 7>& simplex, Support& support, double scale, Result& out) {
    reset();
    for (int k = 0; k < 7; ++k) vertices_.push_back(simplex.col(k));
    simplex_facets();
    if (!simplex_planes()) return false;
    return start(support, scale, out, false);  // simplex_planes() checked the origin inside
  }

  /// Same from a 5-simplex `base` (6 x 6) with the origin in its relative interior and two
  /// points of P strictly on either side of its hyperplane (what the min-norm-point test
  /// leaves when the origin lies on a face of its last simplex): the simplex base + apex_plus
  /// has the origin on its base facet; adding apex_minus makes it interior.
  template <class Support>
  bool run(const Eigen::Matrix<double, 6, 6>& base, const Vec6& apex_plus, const Vec6& apex_minus,
           Support& support, double scale, Result& out) {
    reset();
    for (int k = 0; k < 6; ++k) vertices_.push_back(base.col(k));
    vertices_.push_back(apex_plus);
    simplex_facets();
    for (int k = 0; k < 6; ++k)
      if (!plane(facets_[static_cast<std::size_t>(k)])) return false;
    // Facet 6 (the base) passes through the origin: no plane u.x = 1, but it sees apex_minus.
    facets_[6].u.setZero();
    facets_[6].a.setZero();
    facets_[6].b = 0.0;
    if (!add_point(6, apex_minus, 1e-13 * scale, true)) return false;
    return start(support, scale, out);
  }

  /// The same, started from a simplicial polytope Q inside conv(P) with the origin inside:
  /// the hull of some points of P (a HullResult with its neighbour table), e.g. the L1 hull
  /// for the L-infinity set, which contains it.
  /// @param points  6 x N points the hull was built from.
  template <class Support>
  bool run(const Eigen::Ref<const Eigen::Matrix<double, 6, Eigen::Dynamic>>& points,
           const HullResult& hull, Support& support, double scale, Result& out) {
    reset();
    const int F = hull.num_facets();
    if (hull.dim != 6 || F == 0 || hull.neighbors.size() != static_cast<std::size_t>(F) * 6 ||
        hull.vertices.size() >= 65535)
      return false;
    local_.assign(static_cast<std::size_t>(hull.num_points), -1);
    for (int v : hull.vertices) {
      local_[static_cast<std::size_t>(v)] = static_cast<int>(vertices_.size());
      vertices_.push_back(points.col(v));
    }
    for (int f = 0; f < F; ++f) {
      Facet g;
      for (int k = 0; k < 6; ++k) {
        g.v[k] = local_[static_cast<std::size_t>(hull.facets[static_cast<std::size_t>(6 * f + k)])];
        g.nb[k] = hull.neighbors[static_cast<std::size_t>(6 * f + k)];
        if (g.v[k] < 0 || g.nb[k] < 0) return false;
      }
      if (!plane(g)) return false;
      facets_.push_back(g);
    }
    return start(support, scale, out);
  }

  /// The 6 vertices (columns of V, 6 x 6) of the facet the last successful run ended on:
  /// the weakest facet, whose plane gave epsilon. False before any such run.
  bool final_facet(Eigen::Matrix<double, 6, 6>& V) const {
    if (final_facet_ < 0 || final_facet_ >= static_cast<int>(facets_.size())) return false;
    const Facet& f = facets_[static_cast<std::size_t>(final_facet_)];
    for (int k = 0; k < 6; ++k) V.col(k) = vertices_[static_cast<std::size_t>(f.v[k])];
    return true;
  }

 private:
  struct Facet {
    int v[6];
    int nb[6];
    Vec6 u;  // the plane u.x = 1 (a = u / |u|, b = 1 / |u|)
    Vec6 a;
    double b = 0.0;
    int visit = 0;
    bool alive = true;
    bool exact = true;  // u solved from the 6 vertices (not updated from the neighbours)
  };
  struct HeapOrder {
    bool operator()(const std::pair<double, int>& x, const std::pair<double, int>& y) const {
      return x.first > y.first || (x.first == y.first && x.second > y.second);  // min-heap
    }
  };

  void reset() {
    final_facet_ = -1;
    if (facets_.capacity() == 0) {  // typical sizes up front, so warm-up sees them all
      facets_.reserve(4096);
      vertices_.reserve(256);
      heap_.reserve(4096);
      visible_.reserve(1024);
      horizon_.reserve(1024);
      table_.resize(4096);
    }
    facets_.clear();
    vertices_.clear();
    heap_.clear();
    stamp_ = 0;
  }

  /// The 7 facets of the simplex of vertices 0..6: facet k omits vertex k; across the
  /// ridge that also omits vertex j lies facet j.
  void simplex_facets() {
    for (int k = 0; k < 7; ++k) {
      Facet f;
      f.u.setZero();  // the planes come after (simplex_planes(), plane())
      f.a.setZero();
      int slot = 0;
      for (int j = 0; j < 7; ++j)
        if (j != k) {
          f.v[slot] = j;
          f.nb[slot] = j;
          ++slot;
        }
      facets_.push_back(f);
    }
  }

  /// The planes of the 7 facets of the simplex of vertices 0..6 from one factorisation
  /// (instead of seven 6 x 6 ones): with rows [v_j^T 1] in A, column k of A^-1 is [r; c]
  /// with v_j . r + c = delta_jk, so facet k (every vertex but k) is u . x = 1 with
  /// u = -r / c, and c = the origin's barycentric coordinate on vertex k (> 0: inside).
  /// Each plane then passes plane()'s residual check.
  bool simplex_planes() {
    // Gauss-Jordan with partial pivoting on [A | I] (Eigen's inverse() takes its blocked
    // general path at this size: 5x the work).
    double M[7][14];
    for (int j = 0; j < 7; ++j) {
      for (int i = 0; i < 6; ++i) M[j][i] = vertices_[static_cast<std::size_t>(j)][i];
      M[j][6] = 1.0;
      for (int i = 0; i < 7; ++i) M[j][7 + i] = i == j ? 1.0 : 0.0;
    }
    for (int col = 0; col < 7; ++col) {
      int piv = col;
      for (int r = col + 1; r < 7; ++r)
        if (std::abs(M[r][col]) > std::abs(M[piv][col])) piv = r;
      if (!(std::abs(M[piv][col]) > 0)) return false;  // singular: a flat simplex
      if (piv != col)
        for (int i = 0; i < 14; ++i) std::swap(M[piv][i], M[col][i]);
      const double inv = 1.0 / M[col][col];
      for (int i = col; i < 14; ++i) M[col][i] *= inv;
      for (int r = 0; r < 7; ++r) {
        if (r == col) continue;
        const double f = M[r][col];
        if (f != 0.0)
          for (int i = col; i < 14; ++i) M[r][i] -= f * M[col][i];
      }
    }
    for (int k = 0; k < 7; ++k) {  // column k of A^-1 is M[.][7 + k]
      const double c = M[6][7 + k];
      if (!(c > 0)) return false;  // the origin is not strictly inside the simplex
      Facet& f = facets_[static_cast<std::size_t>(k)];
      Vec6 u;
      for (int i = 0; i < 6; ++i) u[i] = -M[i][7 + k] / c;
      const double len = u.norm();
      if (!std::isfinite(len) || !(len > 0)) return false;
      double residual = 0.0;
      for (int j = 0; j < 6; ++j)
        residual = std::max(residual, std::abs(vertices_[static_cast<std::size_t>(f.v[j])].dot(u) - 1.0));
      if (!(residual <= 1e-9)) return false;
      f.u = u;
      f.b = 1.0 / len;
      f.a = u * f.b;
      f.exact = true;
    }
    return true;
  }

  /// Checks (unless the caller has: `check` false) that the starting polytope has the origin inside (every vertex off a facet lies
  /// strictly on the origin's side, u.x < 1), then expands it.
  template <class Support>
  bool start(Support& support, double scale, Result& out, bool check = true) {
    for (std::size_t fi = 0; fi < facets_.size(); ++fi) {
      const Facet& f = facets_[fi];
      if (!f.alive) continue;
      for (std::size_t k = 0; check && k < vertices_.size(); ++k)
        if (std::find(f.v, f.v + 6, static_cast<int>(k)) == f.v + 6 && !(f.u.dot(vertices_[k]) < 1.0))
          return false;
      push_heap(static_cast<int>(fi));
    }
    return expand(support, scale, out);
  }

  template <class Support>
  bool expand(Support& support, double scale, Result& out) {
    const double stop_tol = 1e-12 * scale;     // support gap that ends the search
    const double visible_tol = 1e-13 * scale;  // a point this close to a plane does not see it
    const double resolve_gap = 1e-7 * scale;   // closer to stopping: solve the plane exactly
    out.facets_created = static_cast<int>(facets_.size());
    while (!heap_.empty()) {
      std::pop_heap(heap_.begin(), heap_.end(), HeapOrder{});
      const int fi = heap_.back().second;
      heap_.pop_back();
      if (!facets_[static_cast<std::size_t>(fi)].alive) continue;
      Vec6 s;
      double h = support(facets_[static_cast<std::size_t>(fi)].a, s);
      if (!facets_[static_cast<std::size_t>(fi)].exact &&
          h <= facets_[static_cast<std::size_t>(fi)].b + resolve_gap) {
        // Planes of new facets come from their neighbours' (cheap, see pencil(), accurate
        // to ~1e-10 relative). Far from stopping that is enough to pick the next point (the
        // support moves by at most |da| scale); the facet that may decide gets its plane
        // solved from its vertices, and goes back if that moved it behind another.
        if (!plane(facets_[static_cast<std::size_t>(fi)])) return false;
        if (!heap_.empty() && facets_[static_cast<std::size_t>(fi)].b > heap_.front().first) {
          push_heap(fi);
          continue;
        }
        h = support(facets_[static_cast<std::size_t>(fi)].a, s);
      }
      const Facet& f = facets_[static_cast<std::size_t>(fi)];
      if (h <= f.b + stop_tol) {
        final_facet_ = fi;
        out.epsilon = f.b;
        out.direction = f.a;
        out.vertices = static_cast<int>(vertices_.size());
        return true;
      }
      const std::size_t first_new = facets_.size();
      if (!add_point(fi, s, visible_tol, false)) return false;
      for (std::size_t ni = first_new; ni < facets_.size(); ++ni) push_heap(static_cast<int>(ni));
      out.facets_created += static_cast<int>(facets_.size() - first_new);
    }
    return false;
  }

  /// Adds s (a new vertex) to the polytope: removes the facets that see it, starting from
  /// the visible facet fi, and cones the horizon to s (new facets' planes by pencil() unless
  /// `exact`). False on an inconsistent horizon or a singular facet.
  bool add_point(int fi, const Vec6& s, double visible_tol, bool exact) {
    if (vertices_.size() >= 65535) return false;
    const int vid = static_cast<int>(vertices_.size());
    vertices_.push_back(s);
    // Facets that see s: connected, found from fi through neighbours.
    ++stamp_;
    visible_.clear();
    horizon_.clear();
    visible_.push_back(fi);
    facets_[static_cast<std::size_t>(fi)].visit = stamp_;
    for (std::size_t q = 0; q < visible_.size(); ++q) {
      const Facet& g = facets_[static_cast<std::size_t>(visible_[q])];
      for (int k = 0; k < 6; ++k) {
        const int ni = g.nb[k];
        Facet& nbf = facets_[static_cast<std::size_t>(ni)];
        if (nbf.visit == stamp_) continue;
        if (nbf.a.dot(s) > nbf.b + visible_tol) {
          nbf.visit = stamp_;
          visible_.push_back(ni);
        } else {
          horizon_.push_back({visible_[q], k});
        }
      }
    }
    // Cone the horizon to s: the new facet keeps the ridge and puts s in the slot of the
    // vertex it replaces, so its neighbour there is the hidden facet across the ridge.
    const std::size_t first_new = facets_.size();
    for (const auto& hr : horizon_) {
      const Facet& g = facets_[static_cast<std::size_t>(hr.first)];
      const int hidden = g.nb[hr.second];
      Facet nf;
      for (int k = 0; k < 6; ++k) {
        nf.v[k] = g.v[k];
        nf.nb[k] = -1;
      }
      nf.v[hr.second] = vid;
      nf.nb[hr.second] = hidden;
      if (!((!exact && pencil(g, facets_[static_cast<std::size_t>(hidden)], s, nf)) || plane(nf))) return false;
      const int gi = hr.first;
      facets_.push_back(nf);
      const int ni = static_cast<int>(facets_.size()) - 1;
      Facet& hf = facets_[static_cast<std::size_t>(hidden)];
      bool linked = false;
      for (int k = 0; k < 6; ++k)
        if (hf.nb[k] == gi) {
          hf.nb[k] = ni;
          linked = true;
          break;
        }
      if (!linked) return false;
    }
    for (int vi : visible_) facets_[static_cast<std::size_t>(vi)].alive = false;
    if (!link_new_facets(first_new, vid)) return false;
    return true;
  }

  /// Links the new facets to each other: two of them share a ridge made of s (vertex vid)
  /// and 4 other vertices; those 4-vertex keys are matched in an open-addressing table.
  /// With at most 64 vertices (every grasp of up to 8 contacts x 8 edges) a key is the bit
  /// set of its 4 vertices; beyond, a facet's 5 other vertices are sorted once, so each of
  /// its 5 keys (one vertex left out) comes sorted. Table slots of earlier calls count as empty by their generation
  /// (no clearing per call). This is the expanding polytope's hottest loop.
  bool link_new_facets(std::size_t first_new, int vid) {
    const std::size_t keys = 5 * (facets_.size() - first_new);
    std::size_t size = 16;
    while (size < 2 * keys) size *= 2;
    if (table_.size() < size) table_.resize(size);
    if (++generation_ == 0) {  // wrapped: every slot empty again
      std::fill(table_.begin(), table_.end(), Slot{});
      generation_ = 1;
    }
    std::size_t matched = 0;
    // Up to 64 vertices a ridge's key is the bit set of its 4 vertices besides s: no sort.
    const bool bits = vertices_.size() <= 64;
    auto link = [&](std::uint64_t key, std::size_t ni, int slot_in_facet) {
      const int here = static_cast<int>(ni) * 8 + slot_in_facet;
      std::size_t h = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> 32) & (size - 1);
      while (table_[h].generation == generation_ && table_[h].key != key) h = (h + 1) & (size - 1);
      Slot& slot = table_[h];
      if (slot.generation != generation_) {
        slot.key = key;
        slot.ref = here;
        slot.generation = generation_;
      } else if (slot.ref == -2) {
        return false;  // a ridge shared by more than two new facets
      } else {
        const int other = slot.ref;
        facets_[static_cast<std::size_t>(other >> 3)].nb[other & 7] = static_cast<int>(ni);
        facets_[ni].nb[slot_in_facet] = other >> 3;
        slot.ref = -2;
        ++matched;
      }
      return true;
    };
    for (std::size_t ni = first_new; bits && ni < facets_.size(); ++ni) {
      const Facet& g = facets_[ni];
      std::uint64_t all = 0;
      int others = 0;
      for (int k = 0; k < 6; ++k)
        if (g.v[k] != vid) {
          const std::uint64_t bit = std::uint64_t(1) << g.v[k];
          if (all & bit) return false;  // a vertex twice
          all |= bit;
          ++others;
        }
      if (others != 5) return false;  // s is not a vertex of this facet
      for (int k = 0; k < 6; ++k)
        if (g.v[k] != vid && !link(all & ~(std::uint64_t(1) << g.v[k]), ni, k)) return false;
    }
    for (std::size_t ni = first_new; !bits && ni < facets_.size(); ++ni) {
      const Facet& g = facets_[ni];
      int ids[5], slots[5], c = 0;
      for (int k = 0; k < 6; ++k)
        if (g.v[k] != vid) {
          if (c == 5) return false;  // s is not a vertex of this facet
          int j = c++;
          while (j > 0 && ids[j - 1] > g.v[k]) {
            ids[j] = ids[j - 1];
            slots[j] = slots[j - 1];
            --j;
          }
          ids[j] = g.v[k];
          slots[j] = k;
        }
      if (c != 5) return false;
      for (int d = 0; d < 5; ++d) {
        // The ridge opposite slot slots[d]: s and the 4 vertices other than ids[d], sorted.
        std::uint64_t key = 0;
        for (int e = 0; e < 5; ++e)
          if (e != d) key = (key << 16) | std::uint64_t(ids[e]);
        if (!link(key, ni, slots[d])) return false;
      }
    }
    return 2 * matched == keys;  // every ridge shared by exactly two new facets
  }

  /// The plane of the new facet nf (visible facet g with one vertex replaced by s) from the
  /// pencil of hyperplanes through the ridge g shares with the hidden facet h:
  /// u = u_g + t (u_h - u_g) with u.s = 1 (6 multiplications instead of a 6 x 6 solve).
  /// False when that is ill-conditioned or its residual on the 6 vertices is not small.
  bool pencil(const Facet& g, const Facet& h, const Vec6& s, Facet& nf) const {
    const double gs = g.u.dot(s), hs = h.u.dot(s);
    const double den = gs - hs;  // > 0: g sees s, h does not
    if (!(den > 1e-6 * std::abs(gs))) return false;
    const Vec6 u = g.u + ((gs - 1.0) / den) * (h.u - g.u);
    double residual = 0.0;
    for (int k = 0; k < 6; ++k)
      residual = std::max(residual, std::abs(vertices_[static_cast<std::size_t>(nf.v[k])].dot(u) - 1.0));
    const double len = u.norm();
    if (!(residual <= 1e-10) || !std::isfinite(len) || !(len > 0)) return false;
    nf.u = u;
    nf.b = 1.0 / len;
    nf.a = u * nf.b;  // (a multiplication: 6 divisions per created facet cost more than the rest)
    nf.exact = false;
    return true;
  }

  bool plane(Facet& f) const {
    Eigen::Matrix<double, 6, 6> M;
    for (int k = 0; k < 6; ++k) M.row(k) = vertices_[static_cast<std::size_t>(f.v[k])].transpose();
    Eigen::PartialPivLU<Eigen::Matrix<double, 6, 6>> lu(M);
    const Vec6 u = lu.solve(Vec6::Ones());
    const double len = u.norm();
    if (!std::isfinite(len) || !(len > 0)) return false;
    // Residual check: a near-singular M (a flat facet) gives an unreliable plane.
    if ((M * u - Vec6::Ones()).cwiseAbs().maxCoeff() > 1e-9) return false;
    f.u = u;
    f.b = 1.0 / len;
    f.a = u * f.b;
    f.exact = true;
    return true;
  }

  void push_heap(int fi) {
    heap_.push_back({facets_[static_cast<std::size_t>(fi)].b, fi});
    std::push_heap(heap_.begin(), heap_.end(), HeapOrder{});
  }

  struct Slot {
    std::uint64_t key = 0;
    int ref = -1;  // -2 matched, else facet * 8 + slot
    std::uint32_t generation = 0;  // the link_new_facets() call that filled it; else empty
  };

  std::vector<Facet> facets_;
  int final_facet_ = -1;  // the facet the last expand() ended on
  std::vector<int> local_;  // hull point index -> vertex id (the hull start)
  std::vector<Vec6, Eigen::aligned_allocator<Vec6>> vertices_;
  std::vector<std::pair<double, int>> heap_;
  std::vector<int> visible_;
  std::vector<std::pair<int, int>> horizon_;
  std::vector<Slot> table_;
  int stamp_ = 0;
  std::uint32_t generation_ = 0;  // of link_new_facets() calls (Slot::generation)
};

}  // namespace grasp_tool::detail
