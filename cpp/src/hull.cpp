// convex_hull(): input checks, tolerance, rank and initial simplex, the QuickHull build,
// the extreme-vertex filter, rank-deficient input, and the result.
#include "grasp_tool/hull.hpp"

#include "check.hpp"
#include "hull_quickhull.hpp"
#include "hull_workspace.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

namespace grasp_tool {

HullWorkspace::HullWorkspace() : impl_(new Impl) {}
HullWorkspace::~HullWorkspace() = default;
HullWorkspace::HullWorkspace(HullWorkspace&&) noexcept = default;
HullWorkspace& HullWorkspace::operator=(HullWorkspace&&) noexcept = default;

namespace {

using hull_detail::QuickHull;
using Impl = HullWorkspace::Impl;
using detail::format_g;

struct Input {
  const double* data;
  Eigen::Index stride;  // between columns
  int d;
  int n;
  const double* col(int i) const { return data + std::ptrdiff_t(i) * stride; }
};

void check_input(const Eigen::Ref<const Eigen::MatrixXd>& points, const HullOptions& options) {
  const auto d = points.rows(), n = points.cols();
  if (d < 2 || d > hull_detail::kMaxHullDim)
    throw std::invalid_argument("convex_hull: points must be d x N with d = 2..8 (one point per column), got " +
                                std::to_string(d) + " x " + std::to_string(n));
  if (n == 0)
    throw std::invalid_argument("convex_hull: no points (points is " + std::to_string(d) + " x 0)");
  if (!(options.relative_tolerance >= 0.0) || !std::isfinite(options.relative_tolerance))
    throw std::invalid_argument("convex_hull: relative_tolerance must be finite and >= 0, got " +
                                format_g(options.relative_tolerance));
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < d; ++i)
      if (!std::isfinite(points(i, j)))
        throw std::invalid_argument("convex_hull: points column " + std::to_string(j) + " (row " +
                                    std::to_string(i) + ") is " +
                                    (std::isnan(points(i, j)) ? "NaN" : "infinite") +
                                    "; every coordinate must be finite");
}

/// Greedy initial simplex over w.ids: the two extremes along the axis of largest extent, then
/// repeatedly the point furthest from the affine hull of those chosen. Stops when no point is
/// further than tol: the number of steps is the rank of the affine hull. Fills w.simplex
/// (rank + 1 ids) and the first `rank` columns of w.basis (orthonormal, d x d column-major).
/// Every point's residual is kept and updated by one projection per new basis vector
/// (modified Gram-Schmidt, O(d) per point and step) to pick the furthest point; the chosen
/// point's residual is recomputed from scratch in two passes for the basis vector itself.
template <int D>
int select_simplex(Impl& w, const Input& in, double tol) {
  const int d = hull_detail::dim_of<D>(in.d);
  w.simplex.clear();
  w.basis.resize(std::size_t(d) * d);
  int i0 = w.ids[0], i1 = w.ids[0];
  double extent = -1.0;
  for (int a = 0; a < d; ++a) {
    int lo = w.ids[0], hi = w.ids[0];
    for (int q : w.ids) {
      if (in.col(q)[a] < in.col(lo)[a]) lo = q;
      if (in.col(q)[a] > in.col(hi)[a]) hi = q;
    }
    const double e = in.col(hi)[a] - in.col(lo)[a];
    if (e > extent) {
      extent = e;
      i0 = lo;
      i1 = hi;
    }
  }
  w.simplex.push_back(i0);
  const int m = static_cast<int>(w.ids.size());
  if (w.resid.size() < std::size_t(m) * d) w.resid.resize(std::size_t(m) * d);
  double* R = w.resid.data();
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < d; ++j) R[std::size_t(i) * d + j] = in.col(w.ids[i])[j] - in.col(i0)[j];
  double r[hull_detail::kMaxHullDim];
  int next = i1;
  for (int k = 0; k < d; ++k) {
    // The first step takes the other extreme along that axis, unless the extent there is
    // within tol: then the point furthest from i0 (a set whose extent is within tol on every
    // axis can still have a point sqrt(d) tol from i0, which is rank 1; found by fuzzing).
    if (k > 0 || !(extent > tol)) {
      next = -1;
      double best = tol * tol;
      for (int i = 0; i < m; ++i) {
        double n2 = 0.0;
        for (int j = 0; j < d; ++j) n2 += R[std::size_t(i) * d + j] * R[std::size_t(i) * d + j];
        if (n2 > best) {
          best = n2;
          next = w.ids[i];
        }
      }
      if (next < 0) return k;
    }
    for (int j = 0; j < d; ++j) r[j] = in.col(next)[j] - in.col(i0)[j];
    for (int pass = 0; pass < 2; ++pass)  // twice: Gram-Schmidt loses orthogonality once
      for (int c = 0; c < k; ++c) {
        const double* b = &w.basis[std::size_t(c) * d];
        double t = 0.0;
        for (int j = 0; j < d; ++j) t += r[j] * b[j];
        for (int j = 0; j < d; ++j) r[j] -= t * b[j];
      }
    double n2 = 0.0;
    for (int j = 0; j < d; ++j) n2 += r[j] * r[j];
    const double len = std::sqrt(n2);
    if (!(len > tol)) return k;
    double* b = &w.basis[std::size_t(k) * d];
    for (int j = 0; j < d; ++j) b[j] = r[j] / len;
    w.simplex.push_back(next);
    if (k + 1 < d)
      for (int i = 0; i < m; ++i) {
        double* x = R + std::size_t(i) * d;
        double t = 0.0;
        for (int j = 0; j < d; ++j) t += x[j] * b[j];
        for (int j = 0; j < d; ++j) x[j] -= t * b[j];
      }
  }
  return d;
}

/// select_simplex with the dimension fixed at compile time where the hull has a fixed path.
int select_simplex_any(Impl& w, const Input& in, double tol, bool general) {
  if (in.d == 6 && !general) return select_simplex<6>(w, in, tol);
  if (in.d == 3 && !general) return select_simplex<3>(w, in, tol);
  return select_simplex<Eigen::Dynamic>(w, in, tol);
}

void reset_ids(Impl& w, int n) {
  w.ids.resize(n);
  for (int i = 0; i < n; ++i) w.ids[i] = i;
}

/// Marks the hull vertices whose incident facet normals span R^d (true vertices of the
/// polytope). A vertex of the simplicial complex whose normals span less (up to
/// angle_tol) lies inside a face: a point on a facet or edge that an earlier, smaller hull
/// made a vertex. Works on the written result (compact arrays). Sets w.flag[q] to 1 for
/// extreme vertices, 0 for the others, -1 for non-vertices; returns whether every vertex is
/// extreme.
template <int D>
bool mark_extreme(Impl& w, const HullResult& res, const Input& in, double angle_tol) {
  const int d = hull_detail::dim_of<D>(in.d);
  const int nv = static_cast<int>(res.vertices.size()), nf = res.num_facets();
  for (int i = 0; i < in.n; ++i) w.flag[i] = -1;
  for (int s = 0; s < nv; ++s) w.flag[res.vertices[s]] = s;
  w.vrank.assign(nv, 0);
  if (w.vbasis.size() < std::size_t(nv) * d * d) w.vbasis.resize(std::size_t(nv) * d * d);
  int full = 0;
  for (int f = 0; f < nf && full < nv; ++f) {
    const double* a = &res.normals[std::size_t(f) * d];
    for (int j = 0; j < d; ++j) {
      const int s = w.flag[res.facets[std::size_t(f) * d + j]];
      int& k = w.vrank[s];
      if (k == d) continue;
      double* B = &w.vbasis[std::size_t(s) * d * d];
      double x[hull_detail::kMaxHullDim];
      for (int i = 0; i < d; ++i) x[i] = a[i];
      // Gram-Schmidt against the vertex's basis; a second pass only when the first removed
      // most of the (unit) normal, where one pass loses orthogonality ("twice is enough").
      double n2 = 1.0;
      for (int pass = 0; pass < 2 && n2 > angle_tol * angle_tol; ++pass) {
        // Classical Gram-Schmidt (the k dot products are independent, unlike modified GS's
        // chain); with the second pass as accurate as modified GS twice.
        double t[hull_detail::kMaxHullDim];
        for (int c = 0; c < k; ++c) {
          t[c] = 0.0;
          for (int i = 0; i < d; ++i) t[c] += x[i] * B[c * d + i];
        }
        for (int c = 0; c < k; ++c)
          for (int i = 0; i < d; ++i) x[i] -= t[c] * B[c * d + i];
        n2 = 0.0;
        for (int i = 0; i < d; ++i) n2 += x[i] * x[i];
        if (n2 > 0.5) break;
      }
      const double len = std::sqrt(n2);
      if (len > angle_tol) {
        for (int i = 0; i < d; ++i) B[k * d + i] = x[i] / len;
        if (++k == d) ++full;
      }
    }
  }
  bool all = true;
  for (int i = 0; i < in.n; ++i) {
    if (w.flag[i] < 0) continue;
    const bool ext = w.vrank[w.flag[i]] == d;
    all = all && ext;
    w.flag[i] = ext ? 1 : 0;
  }
  return all;
}

/// Whether every point is within tol of every facet and every facet's vertex order agrees
/// with its outward normal (QuickHull::orientation > 0). The second fails where a cone facet
/// inherited its vertex order from a flat sliver: a facet with two near-duplicate vertices
/// (v_k within about 1e-10 of the affine hull of its other vertices) whose ridge with the
/// horizon facet g is non-convex within the tolerance (v_k just above g), so that "f with v_k
/// replaced by p" gets the wrong orientation although p is well above f (3 facets of 849k in
/// the seeds 3 to 6 sweep of test_hull.cpp). Neither the pencil nor a bound tells it cheaply
/// in build_cone; such builds are risky (a sliver was met), so it is checked here.
template <int D>
bool valid_hull(const QuickHull<D>& qh, const Input& in, double tol) {
  for (int f = 0; f < qh.pool_size(); ++f) {
    if (!qh.alive(f)) continue;
    if (!(qh.orientation(f) > 0.0)) return false;
    for (int q = 0; q < in.n; ++q)
      if (qh.distance(f, q) > tol) return false;
  }
  return true;
}

/// After a risky build (QuickHull::risky), whether the hull is valid (valid_hull); if not,
/// sets w.widen for convex_hull to retry with a larger tolerance. Not checked when it would
/// cost more than about 50 ms (5e7 distances; large 3-D clouds): such near-degenerate input is
/// left unverified (docs/hull.md).
template <int D>
bool verified(Impl& w, const QuickHull<D>& qh, const Input& in, double tol) {
  const double facets = double(qh.pool_size()) - double(w.free_ids.size());
  if (!qh.risky() || double(in.n) * facets > 5e7 || valid_hull(qh, in, tol)) return true;
  w.widen = true;
  return false;
}

template <int D>
void write_result(Impl& w, const QuickHull<D>& qh, const Input& in, const HullOptions& options,
                  HullResult& res) {
  const int d = hull_detail::dim_of<D>(in.d);
  const int pool = qh.pool_size();
  if (w.out_index.size() < std::size_t(pool)) w.out_index.resize(pool);
  int* out = w.out_index.data();
  int nf = 0;
  for (int f = 0; f < pool; ++f) {
    const bool live = qh.alive(f);
    out[f] = live ? nf : -1;
    nf += live;
  }
  res.facets.resize(std::size_t(nf) * d);
  res.normals.resize(std::size_t(nf) * d);
  res.offsets.resize(nf);
  res.neighbors.resize(options.compute_neighbors ? std::size_t(nf) * d : 0);
  int* flag = w.flag.data();
  for (int i = 0; i < in.n; ++i) flag[i] = 0;
  int* facets = res.facets.data();
  double* normals = res.normals.data();
  int* neighbors = res.neighbors.data();
  double vol = 0.0;
  for (int f = 0; f < pool; ++f) {
    const int o = out[f];
    if (o < 0) continue;
    const int* v = qh.verts(f);
    const auto a = qh.normal(f);
    for (int j = 0; j < d; ++j) {
      facets[std::size_t(o) * d + j] = v[j];
      flag[v[j]] = 1;
      normals[std::size_t(o) * d + j] = a(j);
    }
    if (options.compute_neighbors)
      for (int j = 0; j < d; ++j) neighbors[std::size_t(o) * d + j] = out[qh.neighbors(f)[j]];
    res.offsets[o] = qh.offset(f);
    if (options.compute_volume) vol += qh.cone_volume(f);
  }
  res.vertices.clear();
  for (int i = 0; i < in.n; ++i)
    if (flag[i]) res.vertices.push_back(i);
  if (options.compute_volume) {
    double fact = 1.0;
    for (int k = 2; k <= d; ++k) fact *= k;
    res.volume = vol / fact;
  }
}

template <int D>
void hull_full_rank(Impl& w, const Input& in, double tol, double scale, const HullOptions& options,
                    HullResult& res) {
  QuickHull<D> qh(w, in.data, in.stride, in.d, in.n, tol, scale);
  qh.build();
  if (!verified(w, qh, in, tol)) return;
  write_result(w, qh, in, options, res);
  const double angle_tol = 10.0 * tol / scale;
  if (!mark_extreme<D>(w, res, in, angle_tol)) {
    // Points inside faces became vertices of an intermediate hull. Rebuild from the extreme
    // vertices only; keep that hull if it still contains every point within tol.
    w.ids.clear();
    for (int i = 0; i < in.n; ++i)
      if (w.flag[i] == 1) w.ids.push_back(i);
    bool ok = static_cast<int>(w.ids.size()) > in.d && select_simplex<D>(w, in, tol) == in.d;
    if (ok) {
      qh.build();
      ok = valid_hull(qh, in, tol);
    }
    if (!ok) {
      reset_ids(w, in.n);
      select_simplex<D>(w, in, tol);
      qh.build();
      if (!verified(w, qh, in, tol)) return;
    }
    write_result(w, qh, in, options, res);
  }
}

void hull_with_tolerance(const Eigen::Ref<const Eigen::MatrixXd>& points, double tol,
                         const HullOptions& options, HullWorkspace& ws, HullResult& res);

/// Rank < d: vertices of the hull within the affine hull (in its own coordinates), no facets.
void hull_low_rank(Impl& w, const Input& in, int rank, double tol, const HullOptions& options,
                   HullResult& res) {
  const int d = in.d;
  res.facets.clear();
  res.normals.clear();
  res.offsets.clear();
  res.neighbors.clear();
  res.vertices.clear();
  res.volume = 0.0;
  const double* o = in.col(0);
  if (rank == 0) {
    res.vertices.push_back(0);
    return;
  }
  if (rank == 1) {
    const double* u = &w.basis[0];
    int lo = 0, hi = 0;
    double tlo = 0.0, thi = 0.0;
    for (int q = 0; q < in.n; ++q) {
      double t = 0.0;
      for (int j = 0; j < d; ++j) t += u[j] * (in.col(q)[j] - o[j]);
      if (t < tlo) {
        tlo = t;
        lo = q;
      }
      if (t > thi) {
        thi = t;
        hi = q;
      }
    }
    res.vertices.push_back(std::min(lo, hi));
    res.vertices.push_back(std::max(lo, hi));
    return;
  }
  w.projected.resize(rank, in.n);
  for (int q = 0; q < in.n; ++q)
    for (int c = 0; c < rank; ++c) {
      double t = 0.0;
      for (int j = 0; j < d; ++j) t += w.basis[std::size_t(c) * d + j] * (in.col(q)[j] - o[j]);
      w.projected(c, q) = t;
    }
  if (!w.sub) w.sub = std::make_unique<HullWorkspace>();
  if (!w.sub_result) w.sub_result = std::make_unique<HullResult>();
  HullOptions sub_options = options;
  sub_options.compute_volume = false;
  sub_options.compute_neighbors = false;
  w.sub->impl().coplanar_limit = w.coplanar_limit;
  hull_with_tolerance(w.projected, tol, sub_options, *w.sub, *w.sub_result);
  w.widen = w.sub->impl().widen;  // a failed hull in the flat fails this one too
  res.vertices = w.sub_result->vertices;
}

void hull_with_tolerance(const Eigen::Ref<const Eigen::MatrixXd>& points, double tol,
                         const HullOptions& options, HullWorkspace& ws, HullResult& res) {
  Impl& w = ws.impl();
  const Input in{points.data(), points.outerStride(), static_cast<int>(points.rows()),
                 static_cast<int>(points.cols())};
  res.dim = in.d;
  res.num_points = in.n;
  res.tolerance = tol;
  w.widen = false;
  res.volume = 0.0;
  if (static_cast<int>(w.flag.size()) < in.n) w.flag.resize(in.n);
  reset_ids(w, in.n);
  const int rank = select_simplex_any(w, in, tol, options.force_general_path);
  res.rank = rank;
  res.affine_origin = points.col(0);
  if (rank < in.d) {
    res.affine_basis.resize(in.d, rank);
    for (int c = 0; c < rank; ++c)
      for (int j = 0; j < in.d; ++j) res.affine_basis(j, c) = w.basis[std::size_t(c) * in.d + j];
    hull_low_rank(w, in, rank, tol, options, res);
    return;
  }
  res.affine_basis.setIdentity(in.d, in.d);
  const double scale = points.cwiseAbs().maxCoeff();
  if (in.d == 6 && !options.force_general_path)
    hull_full_rank<6>(w, in, tol, scale, options, res);
  else if (in.d == 3 && !options.force_general_path)
    hull_full_rank<3>(w, in, tol, scale, options, res);
  else
    hull_full_rank<Eigen::Dynamic>(w, in, tol, scale, options, res);
}

}  // namespace

void convex_hull(const Eigen::Ref<const Eigen::MatrixXd>& points, const HullOptions& options,
                 HullWorkspace& ws, HullResult& result) {
  check_input(points, options);
  const double scale = points.cwiseAbs().maxCoeff();
  // Near-degenerate input (points about 10 tolerances apart, or off a common hyperplane) can
  // make a sliver facet that rounding tilts by more than tol; the build reports such cases and
  // the hull is verified. If a point is outside by more than tol (or the facet complex broke),
  // the hull is recomputed with a 10x larger tolerance, up to 1e-6 of the scale: result.tolerance
  // says which was used.
  double tol = options.relative_tolerance * scale;
  const double cap = std::max(tol, 1e-6 * scale);
  // The coplanarity margin (hull_quickhull.hpp) is the tolerance, capped at 1e-10 of the
  // scale (a large user tolerance would make the cone dip by that much); widened with it.
  ws.impl().coplanar_limit = 1e-10 * scale;
  for (;;) {
    bool failed;
    try {
      hull_with_tolerance(points, tol, options, ws, result);
      failed = ws.impl().widen;
    } catch (const std::runtime_error&) {
      if (tol >= cap) throw;
      failed = true;
    }
    if (!failed) return;
    if (tol >= cap)
      throw std::runtime_error(
          "convex_hull: the points are too close to degenerate to be hulled reliably (a point "
          "stayed outside the hull with tolerances up to " + format_g(cap) +
          "); merge near-duplicate points or pass a larger relative_tolerance");
    tol = std::min(cap, std::max(10.0 * tol, 1e-12 * scale));
    ws.impl().coplanar_limit *= 10.0;
  }
}

HullResult convex_hull(const Eigen::Ref<const Eigen::MatrixXd>& points, const HullOptions& options) {
  HullWorkspace ws;
  HullResult result;
  convex_hull(points, options, ws, result);
  return result;
}

}  // namespace grasp_tool
