// Force closure and quality measures (docs/conventions.md) with the fast path:
//   rank (cheap Gram certificate)  ->  origin outside conv(force parts)?  ->  outside
//   conv(torque parts)?  ->  outside conv(W) in 6-D?  (Wolfe min-norm-point certificates)
//   ->  for the survivors, epsilon by a polytope expanded only towards its nearest facet
//   (expanding_polytope.hpp), started from the simplex around the origin that the 6-D test
//   ends with (or from 6 of its points and the two support points on either side of their
//   hyperplane when the origin lies on a face of that simplex); the full hull only when
//   that fails numerically or the volume is asked for.
// The tests only ever *reject* with a separating-hyperplane certificate, and a grasp whose
// origin is outside conv(W) has a facet with b <= 0 < tol, so the full hull would reject it
// too; the expanding polytope returns the hull's minimum facet offset to 1e-12 * scale: both
// methods give the same answers (tested on >= 10k grasps).
// L-infinity (the Minkowski sum of the contacts' conv({0} U {w_ij})): condition 1 is decided
// on the L1 set (the same condition), epsilon by the expanding polytope on its support
// function sum_i max(0, max_j u . w_ij), precision by branch and bound; its (m + 1)^n points
// are formed only for a full hull (fallback, volume, EvalMethod::FullHull).
#include "grasp_tool/quality.hpp"

#include "check.hpp"
#include "expanding_polytope.hpp"
#include "quality_hints.hpp"
#include "min_norm_point.hpp"
#include "minkowski_precision.hpp"
#include "thread_count.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <Eigen/SVD>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>

namespace grasp_tool {

FastPathStats& FastPathStats::operator+=(const FastPathStats& o) {
  evaluated += o.evaluated;
  degenerate += o.degenerate;
  rejected_force += o.rejected_force;
  rejected_torque += o.rejected_torque;
  rejected_exact += o.rejected_exact;
  nearest_facet += o.nearest_facet;
  full_hull += o.full_hull;
  force_closure += o.force_closure;
  return *this;
}

struct GraspWorkspace::Impl {
  WrenchMatrix primitive;  // 6 x (n m): the primitive wrenches of the grasp
  // The L-infinity point set, pruned to hull vertices (full-hull path only), and the next
  // contact's sums while pruning: capacity buffers, grown and never shrunk (Eigen reallocates
  // at every size change), their first columns in use (linf_points() returns how many).
  WrenchMatrix sums;
  WrenchMatrix sums_next;
  Eigen::Matrix3Xd positions;  // 3 x n contact positions (for the contact-pair certificate)
  const WrenchMatrix* points = &primitive;  // the GWS point set of the last evaluation
  HullWorkspace hull_ws;
  HullResult hull;
  detail::ExpandingPolytope expanding;
  detail::MinkowskiPrecision precision;  // the L-infinity precision measure
  Eigen::VectorXd forces_used;  // evaluate_contacts
  bool skip_part_tests = false;  // detail::expect_force_closure()
  // detail::start_simplex_hint(): the columns of the simplex found around the origin.
  detail::SimplexHint simplex_hint = detail::SimplexHint::None;
  bool simplex_known = false;
  int simplex_columns[7] = {0, 0, 0, 0, 0, 0, 0};
  // ... and of the weakest facet with the column most opposite to it (the better start).
  bool facet_known = false;
  int facet_columns[7] = {0, 0, 0, 0, 0, 0, 0};
};

GraspWorkspace::GraspWorkspace() : impl_(new Impl) {}

void detail::expect_force_closure(GraspWorkspace& ws, bool expect) { ws.impl().skip_part_tests = expect; }
void detail::start_simplex_hint(GraspWorkspace& ws, SimplexHint hint) { ws.impl().simplex_hint = hint; }
GraspWorkspace::~GraspWorkspace() = default;
GraspWorkspace::GraspWorkspace(GraspWorkspace&&) noexcept = default;
GraspWorkspace& GraspWorkspace::operator=(GraspWorkspace&&) noexcept = default;
const WrenchMatrix& GraspWorkspace::wrenches() const { return *impl_->points; }
const HullResult& GraspWorkspace::hull() const { return impl_->hull; }

namespace {

constexpr double kRankTolerance = 1e-9;      // singular values below this * sigma_max are 0
constexpr double kSeparationMargin = 1e-12;  // certificate margin, relative to the scale

/// Rank of a 6 x N set from the R factor of its transpose (accurate, a few microseconds).
/// R is accumulated block by block, R'^T R' = R^T R + B B^T for the next columns B, by the QR
/// of [R; B^T] in a matrix of fixed capacity: nothing is allocated, whatever N (this runs for
/// every grasp below rank 6: all of 2 contacts, duplicates, mu = 0).
int precise_rank(const Eigen::Ref<const WrenchMatrix>& w, double relative_tolerance) {
  if (w.cols() == 0) return 0;
  constexpr int kRows = 48;  // capacity of the stacked matrix: R and up to 42 more columns
  using Stack = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::ColMajor, kRows, 6>;
  Eigen::Matrix<double, 6, 6> R = Eigen::Matrix<double, 6, 6>::Zero();
  if (w.cols() < 6) {
    R.leftCols(w.cols()) = w;  // same singular values as w
  } else {
    Stack stack;
    Eigen::HouseholderQR<Stack> qr(kRows, 6);
    Eigen::Index done = 0;
    while (done < w.cols()) {
      const Eigen::Index r0 = done ? 6 : 0;  // the first block has no R yet
      const Eigen::Index k = std::min<Eigen::Index>(kRows - r0, w.cols() - done);
      stack.resize(r0 + k, 6);
      if (r0) stack.topRows<6>() = R;
      stack.bottomRows(k) = w.middleCols(done, k).transpose();
      qr.compute(stack);  // >= 6 rows: the first block has all of w's columns or 48
      R = qr.matrixQR().topRows<6>().triangularView<Eigen::Upper>();
      done += k;
    }
  }
  Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(R);
  const auto& s = svd.singularValues();
  if (!(s[0] > 0)) return 0;
  int rank = 0;
  for (int k = 0; k < 6; ++k)
    if (s[k] > relative_tolerance * s[0]) ++rank;
  return rank;
}

/// Rank with a cheap certificate for the common full-rank case: with G = W W^T = L L^T,
/// lambda_min(G) >= 1 / trace(G^-1) = 1 / |L^-1|_F^2. When that bound shows
/// sigma_min / sigma_max > 1e-6 (far above kRankTolerance) the rank is 6; otherwise the
/// accurate method decides, so the answer is always the accurate method's.
int fast_rank(const Eigen::Ref<const WrenchMatrix>& w) {
  // Fixed-size loops: Eigen's rankUpdate and triangular solve on these shapes take its
  // general blocked (GEMM) paths, 7% of an assist frame.
  if (w.cols() >= 6) {
    double G[6][6] = {};  // lower triangle of w w^T
    for (Eigen::Index j = 0; j < w.cols(); ++j) {
      const double* x = w.data() + 6 * j;
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c <= r; ++c) G[r][c] += x[r] * x[c];
    }
    double trace = 0.0;
    for (int r = 0; r < 6; ++r) trace += G[r][r];
    // Cholesky G = L L^T (in place, lower), then |L^-1|_F^2 by forward substitution.
    bool ok = trace > 0;
    for (int c = 0; c < 6 && ok; ++c) {
      double d = G[c][c];
      for (int k = 0; k < c; ++k) d -= G[c][k] * G[c][k];
      if (!(d > 0)) {
        ok = false;
        break;
      }
      G[c][c] = std::sqrt(d);
      for (int r = c + 1; r < 6; ++r) {
        double v = G[r][c];
        for (int k = 0; k < c; ++k) v -= G[r][k] * G[c][k];
        G[r][c] = v / G[c][c];
      }
    }
    if (ok) {
      double frob = 0.0;  // |L^-1|_F^2, column by column of L^-1 (L x = e_k)
      for (int k = 0; k < 6; ++k) {
        double x[6] = {};
        for (int r = k; r < 6; ++r) {
          double v = r == k ? 1.0 : 0.0;
          for (int q = k; q < r; ++q) v -= G[r][q] * x[q];
          x[r] = v / G[r][r];
          frob += x[r] * x[r];
        }
      }
      const double lambda_min_bound = 1.0 / frob;
      if (lambda_min_bound > 1e-12 * trace) return 6;
    }
  }
  return precise_rank(w, kRankTolerance);
}

/// Linear minimisation oracle over the rows [row0, row0 + D) of a GWS point set shifted by
/// `shift`: the L1 set (a scan of the primitive wrenches) or the L-infinity Minkowski sum of
/// conv({0} U {w_i1..w_im}) (per contact its minimiser, or 0 when every edge is above 0), so
/// the (m + 1)^n sums are never formed here.
template <int D>
struct Oracle {
  using Vec = Eigen::Matrix<double, D, 1>;
  const double* data;  // 6 x (n m) primitive wrenches, column-major
  int n, m, row0;
  bool minkowski;
  Vec shift;

  double operator()(const Vec& x, Vec& p) const {
    if (!minkowski) {
      const int count = n * m;
      double best = std::numeric_limits<double>::infinity();
      int arg = 0;
      for (int j = 0; j < count; ++j) {
        const double* c = data + 6 * j + row0;
        double v = 0.0;
        for (int r = 0; r < D; ++r) v += x[r] * c[r];
        if (v < best) {
          best = v;
          arg = j;
        }
      }
      p = Eigen::Map<const Vec>(data + 6 * arg + row0) + shift;
      return best + x.dot(shift);
    }
    p = shift;
    for (int i = 0; i < n; ++i) {
      double best = 0.0;  // the contact's zero force
      int arg = -1;
      for (int j = 0; j < m; ++j) {
        const double* c = data + 6 * (i * m + j) + row0;
        double v = 0.0;
        for (int r = 0; r < D; ++r) v += x[r] * c[r];
        if (v < best) {
          best = v;
          arg = j;
        }
      }
      if (arg >= 0) p += Eigen::Map<const Vec>(data + 6 * (i * m + arg) + row0);
    }
    return x.dot(p);
  }

  /// A point of the set to start from (not the origin: a start at x = 0 ends at once).
  Vec start() const {
    Vec p = shift;
    if (!minkowski) return p + Eigen::Map<const Vec>(data + row0);
    for (int i = 0; i < n; ++i) p += Eigen::Map<const Vec>(data + 6 * i * m + row0);
    return p;
  }
};

/// Outcome of the cheap tests for one (shifted) origin.
struct Certificate {
  DecisionStage stage = DecisionStage::FullHull;  // FullHull: not certified outside
  bool has_simplex = false;  // the 6-D test ended on 7 points around the origin
  Eigen::Matrix<double, 6, 7> simplex;
  // Or on 6 points with the origin on their 5-simplex (near the force-closure boundary,
  // e.g. near-antipodal grasps), and points of the GWS strictly on both sides of its
  // hyperplane: the expanding polytope starts from their hull.
  bool has_bipyramid = false;
  Eigen::Matrix<double, 6, 6> base;
  Wrench apex_plus, apex_minus;
};

/// Which cheap test certifies that the (shifted) origin is not strictly inside the GWS (so
/// not force closure); FullHull if none does.
void certify_outside(const WrenchMatrix& prim, int n, int m, bool minkowski, const Wrench& shift,
                     double scale, double boundary_tol, const Eigen::Matrix3Xd& positions,
                     const WrenchSpaceOptions& o, bool skip_part_tests, Certificate& c) {
  const double margin = kSeparationMargin * scale;
  const double scale2 = scale * scale;
  c.has_simplex = c.has_bipyramid = false;
  if (!skip_part_tests) {
    Oracle<3> force{prim.data(), n, m, 0, minkowski, shift.head<3>()};
    detail::MinNormPoint<3> mnp;
    if (mnp.separated(force, force.start(), margin, scale2)) {
      c.stage = DecisionStage::ForceTest;
      return;
    }
  }
  if (!skip_part_tests) {
    Oracle<3> torque{prim.data(), n, m, 3, minkowski, shift.tail<3>()};
    detail::MinNormPoint<3> mnp;
    if (mnp.separated(torque, torque.start(), margin, scale2)) {
      c.stage = DecisionStage::TorqueTest;
      return;
    }
  }
  Oracle<6> full{prim.data(), n, m, 0, minkowski, shift};
  detail::MinNormPoint<6> mnp;
  if (mnp.separated(full, full.start(), margin, scale2)) {
    c.stage = DecisionStage::ExactTest;
    return;
  }
  c.stage = DecisionStage::FullHull;
  // Converged on the origin inside a full corral: a simplex of points of the GWS around it.
  if (mnp.size == 7 && (mnp.lambda.array() > 1e-12).all()) {
    c.has_simplex = true;
    c.simplex = mnp.corral;
    return;
  }
  // Otherwise the origin is (numerically) in the affine hull of at most 6 corral points,
  // usually on the boundary of W. Any unit u bounds eps <= h(u) = max_p u.p, so
  // h(u) <= tol / 2 certifies "not force closure" (the full hull finds min b <= h(u) < tol).
  Wrench p_plus = Wrench::Zero(), p_minus = Wrench::Zero();  // set by every support call
  auto certified_by = [&](const Wrench& u) {
    const double h_plus = -full(-u, p_plus);    // max_p u.p
    const double h_minus = -full(u, p_minus);  // max_p (-u).p
    return h_plus <= 0.5 * boundary_tol || h_minus <= 0.5 * boundary_tol;
  };
  // Two contacts whose connecting line lies in both friction cones put all their wrenches in
  // the hyperplane "no moment about that line" through the origin: its normal, for the line
  // through p_i with direction d, is u = [-(d x (p_i - c)); rho d].
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const Eigen::Vector3d d = positions.col(j) - positions.col(i);
      const double len = d.norm();
      if (!(len > 1e-9 * o.torque_scale)) continue;
      Wrench u;
      u.head<3>() = -(d / len).cross(positions.col(i) - o.center);
      u.tail<3>() = o.torque_scale * d / len;
      if (certified_by(u / u.norm())) {
        c.stage = DecisionStage::ExactTest;
        return;
      }
    }
  // Directions orthogonal to the corral points that carry weight.
  Eigen::Matrix<double, 6, 6> C = Eigen::Matrix<double, 6, 6>::Zero();
  int cols = 0;
  for (int k = 0; k < mnp.size && cols < 6; ++k)
    if (mnp.lambda[k] > 1e-12) C.col(cols++) = mnp.corral.col(k);
  Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(C, Eigen::ComputeFullU);
  const auto& sv = svd.singularValues();
  int null_directions = 0;
  for (int k = 0; k < 6; ++k)
    if (!(sv[k] > 1e-9 * sv[0])) {
      ++null_directions;
      if (certified_by(svd.matrixU().col(k))) {
        c.stage = DecisionStage::ExactTest;
        return;
      }
    }
  // Six affinely independent corral points span a hyperplane through the origin (its normal
  // the one null direction, the last tried, so p_plus and p_minus are its support points),
  // and the GWS has points beyond it on both sides: together they enclose the origin.
  if (cols == 6 && null_directions == 1) {
    c.has_bipyramid = true;
    c.base = C;
    c.apex_plus = p_plus;
    c.apex_minus = p_minus;
  }
}

/// Distance from the (shifted) origin to the boundary of the GWS by the expanding polytope.
bool nearest_facet(const WrenchMatrix& prim, int n, int m, bool minkowski, const Wrench& shift,
                   double scale, const Certificate& c, detail::ExpandingPolytope& epa,
                   detail::ExpandingPolytope::Result& r) {
  if (!c.has_simplex && !c.has_bipyramid) return false;
  Oracle<6> oracle{prim.data(), n, m, 0, minkowski, shift};
  auto support = [&oracle](const Wrench& a, Wrench& s) { return -oracle(-a, s); };
  if (c.has_simplex) return epa.run(c.simplex, support, scale, r);
  return epa.run(c.base, c.apex_plus, c.apex_minus, support, scale, r);
}

/// The figures of a hull taken as the GWS: full-dimensional, its minimum facet offset and
/// that facet, and (with `ext`) the margin min_k (b_k + a_k . ext) of -ext.
struct HullFigures {
  bool full = false;
  double bmin = 0.0;
  int arg = 0;
  double margin = std::numeric_limits<double>::quiet_NaN();
};

HullFigures hull_figures(const HullResult& hull, int rank, const Wrench* ext) {
  HullFigures h;
  h.full = hull.rank == 6 && hull.num_facets() > 0 && rank == 6;
  if (!h.full) return h;
  h.bmin = hull.offsets[0];
  for (int f = 1; f < hull.num_facets(); ++f)
    if (hull.offsets[static_cast<std::size_t>(f)] < h.bmin) {
      h.bmin = hull.offsets[static_cast<std::size_t>(f)];
      h.arg = f;
    }
  if (ext) {
    h.margin = std::numeric_limits<double>::infinity();
    for (int f = 0; f < hull.num_facets(); ++f) {
      const Eigen::Map<const Wrench> a(hull.normals.data() + 6 * f);
      h.margin = std::min(h.margin, hull.offsets[static_cast<std::size_t>(f)] + a.dot(*ext));
    }
  }
  return h;
}

Wrench facet_normal(const HullResult& hull, int f) {
  return Eigen::Map<const Wrench>(hull.normals.data() + 6 * f);
}

/// Condition 2 from HullFigures computed with the external wrench.
void set_external(const HullFigures& h, double tol, GraspQuality& q) {
  q.external_ok = h.full && h.margin > tol;
  if (h.full) q.external_margin = h.margin;
}

/// Fills the hull-derived fields of q (condition 1 and 2, epsilon, weakest direction), the
/// hull being that of the GWS.
void fill_from_hull(const HullResult& hull, const WrenchSpaceOptions& o, double scale,
                    GraspQuality& q) {
  q.num_facets = hull.num_facets();
  q.volume = o.compute_volume ? hull.volume : 0.0;
  const double tol = o.relative_tolerance * scale;
  const HullFigures h = hull_figures(hull, q.rank, o.has_external_wrench ? &o.external_wrench : nullptr);
  q.force_closure = h.full && h.bmin > tol;
  if (q.force_closure) {
    q.epsilon = h.bmin;
    q.weakest_direction = facet_normal(hull, h.arg);
  }
  if (o.has_external_wrench) set_external(h, tol, q);
}

/// Distance from -shift to the boundary of the L-infinity set by the expanding polytope:
/// from the simplex of `c` when it has one (points of the L1 set are points of the
/// L-infinity set), else, or when that fails numerically, from the simplex Wolfe's algorithm
/// ends with on the L-infinity set itself (the origin is deeper inside it than inside the L1
/// set, so its corral is usually full). False: -shift is outside (`outside` set), or no
/// simplex worked (the caller builds the hull of the (m + 1)^n points).
bool linf_distance(const WrenchMatrix& prim, int n, int m, const Wrench& shift, double scale,
                   const Certificate* c, detail::ExpandingPolytope& epa,
                   detail::ExpandingPolytope::Result& r, bool& outside) {
  outside = false;
  if (c && nearest_facet(prim, n, m, true, shift, scale, *c, epa, r)) return true;
  Oracle<6> full{prim.data(), n, m, 0, true, shift};
  detail::MinNormPoint<6> mnp;
  if (mnp.separated(full, full.start(), kSeparationMargin * scale, scale * scale)) {
    outside = true;
    return false;
  }
  if (!(mnp.size == 7 && (mnp.lambda.array() > 1e-12).all())) return false;
  Certificate own;
  own.has_simplex = true;
  own.simplex = mnp.corral;
  return nearest_facet(prim, n, m, true, shift, scale, own, epa, r);
}

/// Condition 1 and epsilon by the expanding polytope (the origin not certified outside the
/// L1 set; c is the L1 6-D test's outcome). Under L-infinity, condition 1 is decided on the
/// L1 set: it is the same condition (the origin is interior to either set iff the primitive
/// wrenches positively span R^6), so deciding it there makes the two GWS agree exactly, at
/// the tolerance too. eps_L1 >= eps_Linf / n, so a clear L-infinity epsilon decides it alone.
bool fast_power(const WrenchMatrix& prim, int n, int m, bool linf, double scale1,
                double scale_inf, double tol1, const Certificate& c, detail::ExpandingPolytope& epa,
                GraspQuality& q) {
  detail::ExpandingPolytope::Result r;
  bool outside = false;
  const bool ok = linf ? linf_distance(prim, n, m, Wrench::Zero(), scale_inf, &c, epa, r, outside)
                       : nearest_facet(prim, n, m, false, Wrench::Zero(), scale1, c, epa, r);
  if (!ok) return false;  // (outside the L-infinity set cannot happen: the L1 test let it in)
  bool fc = r.epsilon > tol1;
  if (linf && !(r.epsilon > n * tol1 + 1e-12 * scale_inf)) {
    detail::ExpandingPolytope::Result r1;
    if (!nearest_facet(prim, n, m, false, Wrench::Zero(), scale1, c, epa, r1)) return false;
    fc = r1.epsilon > tol1;
  }
  q.force_closure = fc;
  if (fc) {
    q.epsilon = r.epsilon;
    q.weakest_direction = r.direction;
  }
  return true;
}

/// Makes `buffer` hold at least `cols` columns: grows only, contents not kept.
void reserve_columns(WrenchMatrix& buffer, Eigen::Index cols) {
  if (buffer.cols() < cols) buffer.resize(6, cols);
}

/// Points whose hull is the L-infinity set conv(sum_i ({0} U {w_ij})), into the first
/// columns of w.sums (returns how many): the sums are formed contact by contact and, once a
/// partial sum is full-dimensional, cut back to its hull vertices, since
/// conv(A + B) = conv(vert A + vert B). The same hull as all (m + 1)^n sums (531441 points
/// for 6 contacts and 8 edges, a hull that does not finish), from a few thousand points.
/// Uses w.hull_ws and w.hull; w.sums and w.sums_next only grow, so nothing is allocated once
/// they are as large as the grasps need.
Eigen::Index linf_points(const WrenchMatrix& prim, int n, int m, GraspWorkspace::Impl& w) {
  constexpr Eigen::Index kPruneAbove = 512;  // smaller sets go to the next contact as they are
  WrenchMatrix& cur = w.sums;
  WrenchMatrix& next = w.sums_next;
  reserve_columns(cur, 1);
  cur.col(0).setZero();
  Eigen::Index k = 1;  // columns of cur in use
  HullOptions ho;
  ho.compute_neighbors = false;
  ho.compute_volume = false;
  for (int i = 0; i < n; ++i) {
    const Eigen::Index k_next = k * (m + 1);
    reserve_columns(next, k_next);
    next.leftCols(k) = cur.leftCols(k);  // contact i adds nothing
    for (int j = 0; j < m; ++j)
      next.middleCols((j + 1) * k, k) = cur.leftCols(k).colwise() + prim.col(i * m + j);
    if (i + 1 < n && k_next > kPruneAbove) {
      convex_hull(next.leftCols(k_next), ho, w.hull_ws, w.hull);
      if (w.hull.rank == 6) {  // a flat set has no vertex list: keep it whole
        k = static_cast<Eigen::Index>(w.hull.vertices.size());
        reserve_columns(cur, k);
        for (Eigen::Index v = 0; v < k; ++v) cur.col(v) = next.col(w.hull.vertices[static_cast<std::size_t>(v)]);
        continue;
      }
    }
    cur.swap(next);
    k = k_next;
  }
  return k;
}

/// The column of prim equal to v (the polytopes' vertices are copies of columns), or -1.
int column_of(const WrenchMatrix& prim, const double* v) {
  const int cols = static_cast<int>(prim.cols());
  for (int j = 0; j < cols; ++j) {
    const double* p = prim.data() + 6 * j;
    if (p[0] == v[0] && p[1] == v[1] && p[2] == v[2] && p[3] == v[3] && p[4] == v[4] && p[5] == v[5]) return j;
  }
  return -1;
}

/// Stores which columns of prim the 6-D test's simplex is made of (start_simplex_hint).
void remember_simplex(const WrenchMatrix& prim, const Certificate& c, GraspWorkspace::Impl& w) {
  w.simplex_known = false;
  w.facet_known = false;
  if (!c.has_simplex) return;
  for (int k = 0; k < 7; ++k) {
    w.simplex_columns[k] = column_of(prim, c.simplex.data() + 6 * k);
    if (w.simplex_columns[k] < 0) return;  // not a column (cannot happen: the oracle returns columns)
  }
  w.simplex_known = true;
}

/// Stores the columns of the weakest facet the expanding polytope ended on, and an apex
/// column behind it: for a grasp that differs little, that simplex has the origin inside
/// and a facet close to the weakest one, so the search from it ends in a few steps instead
/// of growing from the 6-D test's simplex again. The apex is the column w whose ray through
/// the origin meets the facet most centrally: with V the facet's vertices (6 x 6,
/// invertible: the facet's plane misses the origin), that point has barycentric coordinates
/// proportional to -V^-1 w, so w qualifies when V^-1 w < 0 and the smallest share is largest.
void remember_facet(const WrenchMatrix& prim, GraspWorkspace::Impl& w) {
  w.facet_known = false;
  Eigen::Matrix<double, 6, 6> V;
  if (!w.expanding.final_facet(V)) return;
  for (int k = 0; k < 6; ++k) {
    w.facet_columns[k] = column_of(prim, V.data() + 6 * k);
    if (w.facet_columns[k] < 0) return;
  }
  const Eigen::PartialPivLU<Eigen::Matrix<double, 6, 6>> lu(V);
  double best = 0.0;
  w.facet_columns[6] = -1;
  for (int j = 0; j < prim.cols(); ++j) {
    const Wrench y = lu.solve(prim.col(j));
    if (!(y.maxCoeff() < 0)) continue;
    const double share = y.maxCoeff() / y.sum();  // the smallest coordinate's share (> 0)
    if (share > best) {
      best = share;
      w.facet_columns[6] = j;
    }
  }
  w.facet_known = w.facet_columns[6] >= 0;
}

/// Condition 1 and epsilon (L1, no external wrench) by the expanding polytope started from
/// the remembered columns' simplex, when it still has the origin strictly inside (checked
/// by its planes). Any such simplex is a valid start, so the answer is the one the usual
/// path gives; false (nothing decided) when the simplex no longer fits.
bool start_from_known_simplex(const WrenchMatrix& prim, int n, int m, double scale1, double tol1,
                              GraspWorkspace::Impl& w, GraspQuality& q) {
  Oracle<6> oracle{prim.data(), n, m, 0, false, Wrench::Zero()};
  auto support = [&oracle](const Wrench& a, Wrench& s) { return -oracle(-a, s); };
  detail::ExpandingPolytope::Result r;
  const auto try_start = [&](bool known, const int* columns) {
    if (!known) return false;
    Eigen::Matrix<double, 6, 7> simplex;
    for (int k = 0; k < 7; ++k) {
      if (columns[k] >= prim.cols()) return false;
      simplex.col(k) = prim.col(columns[k]);
    }
    return w.expanding.run(simplex, support, scale1, r);
  };
  if (!try_start(w.facet_known, w.facet_columns) && !try_start(w.simplex_known, w.simplex_columns)) return false;
  q.stage = DecisionStage::NearestFacet;
  q.force_closure = r.epsilon > tol1;
  if (q.force_closure) {
    q.epsilon = r.epsilon;
    q.weakest_direction = r.direction;
  }
  return true;
}

/// Evaluates the grasp whose primitive wrenches (6 x n m) are in w.primitive.
GraspQuality evaluate_primitive(const WrenchSpaceOptions& o, int n, GraspWorkspace::Impl& w,
                                FastPathStats& stats, EvalMethod method) {
  const int m = o.cone_edges;
  const bool linf = o.gws == GwsType::LInfinity;
  const bool ext = o.has_external_wrench;
  const bool load_linf = ext && o.load_gws.value_or(o.gws) == GwsType::LInfinity;
  GraspQuality q;
  ++stats.evaluated;
  w.points = &w.primitive;
  const WrenchMatrix& prim = w.primitive;
  const double scale1 = prim.cols() ? std::sqrt(prim.colwise().squaredNorm().maxCoeff()) : 0.0;
  // The L-infinity set's scale is its precision measure, computed exactly without its
  // (m + 1)^n points (minkowski_precision.hpp).
  const double scale_inf =
      (linf || load_linf) && scale1 > 0 ? w.precision.run(prim.data(), n, m) : scale1;
  q.precision = linf ? scale_inf : scale1;
  // Both sets span the linear span of the primitive wrenches.
  q.rank = scale1 > 0 ? fast_rank(prim) : 0;
  if (q.rank < 6) {
    q.stage = DecisionStage::Degenerate;
    q.external_ok = !ext;
    ++stats.degenerate;
    return q;
  }
  const double tol1 = o.relative_tolerance * scale1;
  const double scale_load = load_linf ? scale_inf : scale1;
  const double tol_load = o.relative_tolerance * scale_load;
  const bool hint = method == EvalMethod::Fast && w.simplex_hint == detail::SimplexHint::Reuse &&
                    (w.simplex_known || w.facet_known) && !linf && !ext && !o.compute_volume;
  if (hint && start_from_known_simplex(prim, n, m, scale1, tol1, w, q)) {
    ++stats.nearest_facet;
    if (q.force_closure) ++stats.force_closure;
    return q;
  }
  if (method == EvalMethod::Fast) {
    Certificate c1, c2;
    certify_outside(prim, n, m, false, Wrench::Zero(), scale1, tol1, w.positions, o, w.skip_part_tests, c1);
    if (w.simplex_hint == detail::SimplexHint::Remember) remember_simplex(prim, c1, w);
    if (ext)
      certify_outside(prim, n, m, load_linf, o.external_wrench, scale_load, tol_load, w.positions, o,
                      w.skip_part_tests, c2);
    const bool out1 = c1.stage != DecisionStage::FullHull;
    const bool out2 = ext && c2.stage != DecisionStage::FullHull;
    if (out1 && (!ext || out2)) {
      q.stage = c1.stage;
      q.external_ok = !ext;
      if (c1.stage == DecisionStage::ForceTest) ++stats.rejected_force;
      if (c1.stage == DecisionStage::TorqueTest) ++stats.rejected_torque;
      if (c1.stage == DecisionStage::ExactTest) ++stats.rejected_exact;
      return q;
    }
    if (!o.compute_volume) {
      const bool ok1 = out1 || fast_power(prim, n, m, linf, scale1, scale_inf, tol1, c1, w.expanding, q);
      if (w.simplex_hint == detail::SimplexHint::Remember && !out1 && ok1 && q.force_closure && !linf && !ext)
        remember_facet(prim, w);
      bool ok2 = !ext || out2;
      if (ext) q.external_ok = false;
      if (ext && !out2) {
        detail::ExpandingPolytope::Result r2;
        bool outside = false;
        const bool ok = load_linf
            ? linf_distance(prim, n, m, o.external_wrench, scale_load, &c2, w.expanding, r2, outside)
            : nearest_facet(prim, n, m, false, o.external_wrench, scale_load, c2, w.expanding, r2);
        ok2 = ok || outside;
        if (ok) {
          q.external_ok = r2.epsilon > tol_load;
          q.external_margin = r2.epsilon;
        }
      }
      if (ok1 && ok2) {
        q.stage = DecisionStage::NearestFacet;
        if (q.force_closure) ++stats.force_closure;
        ++stats.nearest_facet;
        return q;
      }
      const double precision = q.precision;  // the full hulls below decide afresh
      q = GraspQuality{};
      q.precision = precision;
      q.rank = 6;
    }
  }
  // The full hulls: the L1 one decides condition 1 (and gives the L1 figures). The
  // L-infinity figures come from the expanding polytope when the fast path falls back here,
  // and from the hull of the (m + 1)^n sums only when that fails, when the volume is asked
  // for, or with EvalMethod::FullHull (the reference).
  constexpr double kLinfHullPoints = 6561;  // 9^4: 4 contacts x 8 edges (see below)
  double linf_points_total = 1;
  for (int i = 0; i < n; ++i) linf_points_total *= m + 1;
  // With the volume asked for, the hull is built anyway, unless it is too large: then the
  // expanding polytope still gives epsilon.
  const bool fast_linf = method == EvalMethod::Fast &&
                         (!o.compute_volume || (linf && linf_points_total > kLinfHullPoints));
  HullOptions ho;
  ho.compute_neighbors = linf && fast_linf;  // the expanding polytope starts from this hull
  ho.compute_volume = o.compute_volume && !linf;
  convex_hull(prim, ho, w.hull_ws, w.hull);
  ++stats.full_hull;
  q.stage = DecisionStage::FullHull;
  const HullFigures h1 = hull_figures(w.hull, q.rank, ext && !load_linf ? &o.external_wrench : nullptr);
  q.num_facets = w.hull.num_facets();
  q.force_closure = h1.full && h1.bmin > tol1;
  if (!linf) {
    q.volume = o.compute_volume ? w.hull.volume : 0.0;
    if (q.force_closure) {
      q.epsilon = h1.bmin;
      q.weakest_direction = facet_normal(w.hull, h1.arg);
    }
  }
  if (ext && !load_linf) set_external(h1, tol1, q);
  bool need_eps = linf && q.force_closure;
  bool need_ext = load_linf;
  if (fast_linf) {
    detail::ExpandingPolytope::Result r;
    bool outside = false;
    if (need_eps) {
      // Start from the L1 hull (inside the L-infinity set, the origin inside it), else from
      // Wolfe's corral on the L-infinity set.
      Oracle<6> oracle{prim.data(), n, m, 0, true, Wrench::Zero()};
      auto support = [&oracle](const Wrench& a, Wrench& s) { return -oracle(-a, s); };
      if (w.expanding.run(prim, w.hull, support, scale_inf, r) ||
          linf_distance(prim, n, m, Wrench::Zero(), scale_inf, nullptr, w.expanding, r, outside)) {
        q.epsilon = r.epsilon;
        q.weakest_direction = r.direction;
        need_eps = false;
      }
    }
    if (need_ext) {
      if (linf_distance(prim, n, m, o.external_wrench, scale_inf, nullptr, w.expanding, r, outside)) {
        q.external_ok = r.epsilon > tol_load;
        q.external_margin = r.epsilon;
        need_ext = false;
      } else if (outside) {
        q.external_ok = false;
        need_ext = false;
      }
    }
  }
  // The hull of the L-infinity set grows fast with the contacts (5 contacts x 8 edges:
  // ~470k facets, minutes; 6 contacts do not finish), so outside EvalMethod::FullHull it is
  // built only up to (m + 1)^n <= kLinfHullPoints. Beyond, what the expanding polytope could
  // not give is reported as not computed: epsilon, the load margin and the volume NaN (force
  // closure itself is exact: decided on the L1 set). Rare: the expanding polytope failed.
  if ((need_eps || need_ext || (linf && o.compute_volume)) && method != EvalMethod::FullHull &&
      linf_points_total > kLinfHullPoints) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (need_eps) {
      q.epsilon = nan;
      q.weakest_direction.setZero();
    }
    if (need_ext) {
      q.external_ok = false;
      q.external_margin = nan;
    }
    if (linf && o.compute_volume) q.volume = nan;
    need_eps = need_ext = false;
    if (q.force_closure) ++stats.force_closure;
    return q;
  }
  if (need_eps || need_ext || (linf && o.compute_volume)) {
    const Eigen::Index sums = linf_points(prim, n, m, w);
    ho.compute_volume = o.compute_volume && linf;
    convex_hull(w.sums.leftCols(sums), ho, w.hull_ws, w.hull);
    const HullFigures hi = hull_figures(w.hull, q.rank, load_linf ? &o.external_wrench : nullptr);
    q.num_facets = w.hull.num_facets();
    if (linf) {
      q.volume = o.compute_volume ? w.hull.volume : 0.0;
      if (q.force_closure && hi.full) {
        q.epsilon = hi.bmin;
        q.weakest_direction = facet_normal(w.hull, hi.arg);
      }
    }
    if (load_linf) set_external(hi, tol_load, q);
  }
  if (q.force_closure) ++stats.force_closure;
  return q;
}

void check_index(int index, int count, Eigen::Index row, Eigen::Index col) {
  if (index < 0 || index >= count)
    detail::fail("grasps", "indices in [0, " + std::to_string(count) + ")",
                 std::to_string(index) + " at row " + std::to_string(row) + ", column " +
                     std::to_string(col));
}

}  // namespace

GraspQuality evaluate_grasp(const GraspProblem& problem, const int* indices, int n,
                            GraspWorkspace& ws, EvalMethod method) {
  if (n < 1) detail::fail("indices", "at least one contact", n);
  const int K = problem.num_samples();
  for (int i = 0; i < n; ++i) check_index(indices[i], K, 0, i);
  const int m = problem.cone_edges();
  GraspWorkspace::Impl& w = ws.impl();
  w.primitive.resize(6, static_cast<Eigen::Index>(n) * m);  // no allocation once large enough
  w.positions.resize(3, n);
  for (int i = 0; i < n; ++i) w.positions.col(i) = problem.points().col(indices[i]);
  const double* src = problem.sample_wrenches().data();
  for (int i = 0; i < n; ++i)
    std::copy_n(src + static_cast<std::ptrdiff_t>(6) * m * indices[i], 6 * m,
                w.primitive.data() + static_cast<std::ptrdiff_t>(6) * m * i);
  return evaluate_primitive(problem.options(), n, w, ws.stats, method);
}

GraspQuality evaluate_grasp(const GraspProblem& problem,
                            const Eigen::Ref<const Eigen::VectorXi>& indices, GraspWorkspace& ws,
                            EvalMethod method) {
  return evaluate_grasp(problem, indices.data(), static_cast<int>(indices.size()), ws, method);
}

void evaluate_grasps(const GraspProblem& problem, const Eigen::Ref<const GraspIndexMatrix>& grasps,
                     int threads, std::vector<GraspQuality>& results,
                     std::vector<GraspWorkspace>& workspaces, EvalMethod method) {
  const Eigen::Index k = grasps.rows();
  const int n = static_cast<int>(grasps.cols());
  if (n < 1 && k > 0) detail::fail("grasps", "at least one contact per grasp (k x n, n >= 1)", n);
  const int K = problem.num_samples();
  for (Eigen::Index r = 0; r < k; ++r)
    for (int c = 0; c < n; ++c) check_index(grasps(r, c), K, r, c);
  threads = detail::thread_count(threads, "threads");
  if (static_cast<int>(workspaces.size()) < threads) workspaces.resize(static_cast<std::size_t>(threads));
  results.resize(static_cast<std::size_t>(k));
  std::exception_ptr error;
  // Each grasp is evaluated independently and deterministically, so the schedule (and the
  // thread count) cannot change any result.
#pragma omp parallel num_threads(threads)
  {
    GraspWorkspace& ws = workspaces[static_cast<std::size_t>(omp_get_thread_num())];
#pragma omp for schedule(dynamic, 64)
    for (Eigen::Index r = 0; r < k; ++r) {
      try {
        results[static_cast<std::size_t>(r)] = evaluate_grasp(problem, grasps.row(r).data(), n, ws, method);
      } catch (...) {
#pragma omp critical(grasp_tool_evaluate_grasps_error)
        if (!error) error = std::current_exception();
      }
    }
  }
  if (error) std::rethrow_exception(error);
}

std::vector<GraspQuality> evaluate_grasps(const GraspProblem& problem,
                                          const Eigen::Ref<const GraspIndexMatrix>& grasps,
                                          int threads, EvalMethod method) {
  std::vector<GraspQuality> results;
  std::vector<GraspWorkspace> workspaces;
  evaluate_grasps(problem, grasps, threads, results, workspaces, method);
  return results;
}

ContactQuality evaluate_contacts(const Contacts& c, const WrenchSpaceOptions& options,
                                 GraspWorkspace& ws, EvalMethod method) {
  ContactQuality out;
  evaluate_contacts(c, options, ws, out, method);
  return out;
}

void evaluate_contacts(const Contacts& c, const WrenchSpaceOptions& options, GraspWorkspace& ws,
                       ContactQuality& out, EvalMethod method) {
  validate(options);
  const Eigen::Index n = c.positions.cols();
  if (n == 0) detail::fail("positions", "at least one contact (3 x n, n >= 1)", "3 x 0");
  detail::check_points_normals(c.positions, c.normals, "positions", "normals");
  if (c.mu.size() != 1 && c.mu.size() != n)
    detail::fail("mu", "size 1 or " + std::to_string(n), c.mu.size());
  for (Eigen::Index i = 0; i < c.mu.size(); ++i)
    if (!(std::isfinite(c.mu[i]) && c.mu[i] >= 0)) detail::fail("mu", "finite values >= 0", c.mu[i]);
  if (c.normal_forces.size() && c.force_vectors.cols())
    detail::fail("forces", "at most one of normal_forces and force_vectors", "both");
  if (c.normal_forces.size() && c.normal_forces.size() != n)
    detail::fail("normal_forces", "size " + std::to_string(n), c.normal_forces.size());
  if (c.force_vectors.cols() && c.force_vectors.cols() != n)
    detail::fail("force_vectors", "3 x " + std::to_string(n), "3 x " + std::to_string(c.force_vectors.cols()));
  out.quality = GraspQuality{};
  out.slipping.assign(static_cast<std::size_t>(n), false);
  out.normal_forces.setConstant(n, options.f_max);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double mu = c.mu[c.mu.size() == 1 ? 0 : i];
    if (c.normal_forces.size()) {
      const double F = c.normal_forces[i];
      if (!(std::isfinite(F) && F >= 0)) detail::fail("normal_forces", "finite values >= 0", F);
      out.normal_forces[i] = F;
    } else if (c.force_vectors.cols()) {
      const Eigen::Vector3d f = c.force_vectors.col(i);
      if (!f.allFinite()) detail::fail("force_vectors", "finite values", detail::nan_at(i));
      const double fn = f.dot(c.normals.col(i));
      const double ft = (f - fn * c.normals.col(i)).norm();
      // Coulomb's (circular) cone with a relative tolerance; pulling is never accepted.
      out.slipping[static_cast<std::size_t>(i)] = !(fn > 0) || ft > mu * fn * (1 + 1e-9) + 1e-12 * f.norm();
      out.normal_forces[i] = std::max(fn, 0.0);
    }
  }
  // Contacts that push with zero force apply nothing: leave them out of the GWS.
  const int m = options.cone_edges;
  GraspWorkspace::Impl& w = ws.impl();
  int used = 0;
  w.primitive.resize(6, n * m);
  w.positions.resize(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(out.normal_forces[i] > 0)) continue;
    w.positions.col(used) = c.positions.col(i);
    detail::append_contact_wrenches(c.positions.col(i), c.normals.col(i),
                                    c.mu[c.mu.size() == 1 ? 0 : i], out.normal_forces[i], m,
                                    options.torque_scale, options.center,
                                    w.primitive.data() + 6 * used * m);
    ++used;
  }
  w.primitive.conservativeResize(6, used * m);
  w.positions.conservativeResize(3, used);
  if (used == 0) {
    out.quality.stage = DecisionStage::Degenerate;
    out.quality.external_ok = !options.has_external_wrench;
    w.points = &w.primitive;
    return;
  }
  out.quality = evaluate_primitive(options, used, w, ws.stats, method);
}

int wrench_rank(const Eigen::Ref<const WrenchMatrix>& wrenches, double relative_tolerance) {
  return precise_rank(wrenches, relative_tolerance);
}

GraspQuality quality_from_hull(const Eigen::Ref<const WrenchMatrix>& wrenches,
                               const HullResult& hull, const WrenchSpaceOptions& options) {
  if (hull.dim != 6 || hull.num_points != wrenches.cols())
    detail::fail("hull", "the 6-D hull of the " + std::to_string(wrenches.cols()) + " wrenches",
                 "a hull of " + std::to_string(hull.num_points) + " points in " +
                     std::to_string(hull.dim) + "-D");
  GraspQuality q;
  q.precision = wrenches.cols() ? std::sqrt(wrenches.colwise().squaredNorm().maxCoeff()) : 0.0;
  q.rank = precise_rank(wrenches, kRankTolerance);
  q.stage = q.rank < 6 ? DecisionStage::Degenerate : DecisionStage::FullHull;
  fill_from_hull(hull, options, q.precision, q);
  return q;
}

double value_function(double q_operator, double q_optimum, QualityType type) {
  if (!(std::isfinite(q_optimum) && q_optimum > 0))
    detail::fail("q_optimum", "a finite value > 0", q_optimum);
  if (std::isnan(q_operator)) detail::fail("q_operator", "a number", "NaN");
  if (type == QualityType::Power) return q_operator > 0 ? q_operator / q_optimum : 0.0;
  return (std::isfinite(q_operator) && q_operator > 0) ? q_optimum / q_operator : 0.0;
}

}  // namespace grasp_tool
