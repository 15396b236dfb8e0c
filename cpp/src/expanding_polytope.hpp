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
// Each point of P is added at most once. Numerical trouble (a singular facet, an
// inconsistent horizon) returns false and the caller builds the full hull instead.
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
    facets_.clear();
    vertices_.clear();
    heap_.clear();
    for (int k = 0; k < 7; ++k) vertices_.push_back(simplex.col(k));
    // The 7 facets of the simplex: facet k omits vertex k; across the ridge that also omits
    // vertex j lies facet j.
    for (int k = 0; k < 7; ++k) {
      Facet f;
      int slot = 0;
      for (int j = 0; j < 7; ++j)
        if (j != k) {
          f.v[slot] = j;
          f.nb[slot] = j;  // the ridge opposite vertex j (slot) is shared with facet j
          ++slot;
        }
      if (!plane(f)) return false;
      facets_.push_back(f);
      push_heap(k);
    }
    out.facets_created = 7;
    return grow(support, scale, out);
  }

  /// The same, started from a simplicial polytope Q inside conv(P) with the origin inside:
  /// the hull of some points of P (a HullResult with its neighbour table), e.g. the L1 hull
  /// for the L-infinity set, which contains it.
  /// @param points  6 x N points the hull was built from.
  template <class Support>
  bool run(const Eigen::Ref<const Eigen::Matrix<double, 6, Eigen::Dynamic>>& points,
           const HullResult& hull, Support& support, double scale, Result& out) {
    facets_.clear();
    vertices_.clear();
    heap_.clear();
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
      push_heap(f);
    }
    out.facets_created = F;
    return grow(support, scale, out);
  }

 private:
  template <class Support>
  bool grow(Support& support, double scale, Result& out) {
    const double stop_tol = 1e-12 * scale;     // support gap that ends the search
    const double visible_tol = 1e-13 * scale;  // a point this close to a plane does not see it
    int stamp = 0;
    while (!heap_.empty()) {
      std::pop_heap(heap_.begin(), heap_.end(), HeapOrder{});
      const int fi = heap_.back().second;
      heap_.pop_back();
      if (!facets_[static_cast<std::size_t>(fi)].alive) continue;
      const Facet& f = facets_[static_cast<std::size_t>(fi)];
      Vec6 s;
      const double h = support(f.a, s);
      if (h <= f.b + stop_tol) {
        out.epsilon = f.b;
        out.direction = f.a;
        out.vertices = static_cast<int>(vertices_.size());
        return true;
      }
      if (vertices_.size() >= 65535) return false;
      const int vid = static_cast<int>(vertices_.size());
      vertices_.push_back(s);
      // Facets that see s: connected, found from fi through neighbours.
      ++stamp;
      visible_.clear();
      horizon_.clear();
      visible_.push_back(fi);
      facets_[static_cast<std::size_t>(fi)].visit = stamp;
      for (std::size_t q = 0; q < visible_.size(); ++q) {
        const Facet& g = facets_[static_cast<std::size_t>(visible_[q])];
        for (int k = 0; k < 6; ++k) {
          const int ni = g.nb[k];
          Facet& nbf = facets_[static_cast<std::size_t>(ni)];
          if (nbf.visit == stamp) continue;
          if (nbf.a.dot(s) > nbf.b + visible_tol) {
            nbf.visit = stamp;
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
        Facet nf;
        for (int k = 0; k < 6; ++k) {
          nf.v[k] = g.v[k];
          nf.nb[k] = -1;
        }
        nf.v[hr.second] = vid;
        nf.nb[hr.second] = g.nb[hr.second];
        if (!plane(nf)) return false;
        const int hidden = g.nb[hr.second];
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
      // Link the new facets to each other: two of them share a ridge made of s and 4 other
      // vertices; match those 4-vertex keys by sorting.
      keys_.clear();
      for (std::size_t ni = first_new; ni < facets_.size(); ++ni) {
        const Facet& g = facets_[ni];
        for (int j = 0; j < 6; ++j) {
          if (g.v[j] == vid) continue;
          int ids[4], c = 0;
          for (int k = 0; k < 6; ++k)
            if (k != j && g.v[k] != vid) ids[c++] = g.v[k];
          std::sort(ids, ids + 4);
          const std::uint64_t key = (std::uint64_t(ids[0]) << 48) | (std::uint64_t(ids[1]) << 32) |
                                    (std::uint64_t(ids[2]) << 16) | std::uint64_t(ids[3]);
          keys_.push_back({key, static_cast<int>(ni) * 8 + j});
        }
      }
      std::sort(keys_.begin(), keys_.end());
      if (keys_.size() % 2) return false;
      for (std::size_t q = 0; q < keys_.size(); q += 2) {
        if (keys_[q].first != keys_[q + 1].first ||
            (q + 2 < keys_.size() && keys_[q + 2].first == keys_[q].first))
          return false;  // a ridge not shared by exactly two new facets
        const int a = keys_[q].second, b = keys_[q + 1].second;
        facets_[static_cast<std::size_t>(a / 8)].nb[a % 8] = b / 8;
        facets_[static_cast<std::size_t>(b / 8)].nb[b % 8] = a / 8;
      }
      for (std::size_t ni = first_new; ni < facets_.size(); ++ni) push_heap(static_cast<int>(ni));
      out.facets_created += static_cast<int>(facets_.size() - first_new);
    }
    return false;
  }

  struct Facet {
    int v[6];
    int nb[6];
    Vec6 a;
    double b = 0.0;
    int visit = 0;
    bool alive = true;
  };
  struct HeapOrder {
    bool operator()(const std::pair<double, int>& x, const std::pair<double, int>& y) const {
      return x.first > y.first || (x.first == y.first && x.second > y.second);  // min-heap
    }
  };

  bool plane(Facet& f) const {
    Eigen::Matrix<double, 6, 6> M;
    for (int k = 0; k < 6; ++k) M.row(k) = vertices_[static_cast<std::size_t>(f.v[k])].transpose();
    Eigen::PartialPivLU<Eigen::Matrix<double, 6, 6>> lu(M);
    const Vec6 u = lu.solve(Vec6::Ones());
    const double len = u.norm();
    if (!std::isfinite(len) || !(len > 0)) return false;
    // Residual check: a near-singular M (a flat facet) gives an unreliable plane.
    if ((M * u - Vec6::Ones()).cwiseAbs().maxCoeff() > 1e-9) return false;
    f.a = u / len;
    f.b = 1.0 / len;
    return true;
  }

  void push_heap(int fi) {
    heap_.push_back({facets_[static_cast<std::size_t>(fi)].b, fi});
    std::push_heap(heap_.begin(), heap_.end(), HeapOrder{});
  }

  std::vector<Facet> facets_;
  std::vector<int> local_;  // hull point index -> vertex id (the hull start)
  std::vector<Vec6, Eigen::aligned_allocator<Vec6>> vertices_;
  std::vector<std::pair<double, int>> heap_;
  std::vector<int> visible_;
  std::vector<std::pair<int, int>> horizon_;
  std::vector<std::pair<std::uint64_t, int>> keys_;
};

}  // namespace grasp_tool::detail
