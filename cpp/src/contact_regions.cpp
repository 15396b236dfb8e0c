// Independent contact regions (contact_regions.hpp; the proof is in docs/regions.md).
#include "grasp_tool/contact_regions.hpp"

#include "check.hpp"

#include <algorithm>
#include <cmath>
#include <deque>

namespace grasp_tool {
namespace {

// A kNN edge joins samples whose normals are less than 120 degrees apart: across a convex or
// concave edge of the surface, but not through a thin wall to its opposite face (-1).
constexpr double kMinNormalDot = -0.5;

using RowsX6 = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;

/// The test of one finger: for each hull vertex among its primitive wrenches, the rows
/// [start[v], start[v + 1]) of `normals` and `floors` (zones: the incident facets' a_k and
/// floors; Hausdorff: unused) and the vertex wrench itself.
struct FingerTest {
  std::vector<Wrench, Eigen::aligned_allocator<Wrench>> vertices;
  std::vector<int> start{0};
  RowsX6 normals;
  Eigen::VectorXd floors;
};

struct Thresholds {
  double eps_floor = 0.0;   // r
  double ext_floor = 0.0;   // r2
  double prec_ceiling = std::numeric_limits<double>::infinity();
  double delta = 0.0;       // Hausdorff
};

std::vector<FingerTest> finger_tests(const WrenchMatrix& wrenches, const HullResult& hull, int n,
                                     int m, const WrenchSpaceOptions& o, const Thresholds& t) {
  std::vector<std::vector<int>> incident(static_cast<std::size_t>(wrenches.cols()));
  for (int f = 0; f < hull.num_facets(); ++f)
    for (int j = 0; j < 6; ++j)
      incident[static_cast<std::size_t>(hull.facets[static_cast<std::size_t>(f * 6 + j)])].push_back(f);
  std::vector<FingerTest> tests(static_cast<std::size_t>(n));
  std::vector<int> rows(static_cast<std::size_t>(n), 0);
  for (int v : hull.vertices) rows[static_cast<std::size_t>(v / m)] += static_cast<int>(incident[static_cast<std::size_t>(v)].size());
  for (int i = 0; i < n; ++i) {
    tests[static_cast<std::size_t>(i)].normals.resize(rows[static_cast<std::size_t>(i)], 6);
    tests[static_cast<std::size_t>(i)].floors.resize(rows[static_cast<std::size_t>(i)]);
  }
  for (int v : hull.vertices) {  // ascending, so a finger's vertices come in column order
    FingerTest& ft = tests[static_cast<std::size_t>(v / m)];
    int row = ft.start.back();
    for (int f : incident[static_cast<std::size_t>(v)]) {
      const Eigen::Map<const Wrench> a(hull.normals.data() + static_cast<std::ptrdiff_t>(f) * 6);
      ft.normals.row(row) = a.transpose();
      // Condition 1: a . w' >= r; condition 2: a . (w' + w_ext) >= r2.
      double floor = t.eps_floor;
      if (o.has_external_wrench) floor = std::max(floor, t.ext_floor - a.dot(o.external_wrench));
      ft.floors(row++) = floor;
    }
    ft.start.push_back(row);
    ft.vertices.push_back(wrenches.col(v));
  }
  return tests;
}

bool in_zone(const Eigen::Ref<const Eigen::MatrixXd>& c);

/// Does the sample whose m primitive wrenches are `w` (6 x m) pass finger test `ft`?
bool passes(const FingerTest& ft, const Eigen::Ref<const WrenchMatrix>& w, RegionMethod method,
            double delta, Eigen::MatrixXd& products) {
  const int nv = static_cast<int>(ft.vertices.size());
  if (method == RegionMethod::Hausdorff) {
    for (int v = 0; v < nv; ++v) {
      const double d2 = (w.colwise() - ft.vertices[static_cast<std::size_t>(v)]).colwise().squaredNorm().minCoeff();
      if (!(d2 <= delta * delta)) return false;
    }
    return true;
  }
  products.noalias() = ft.normals * w;  // rows x m: a_k . w'_j
  products.colwise() -= ft.floors;       // >= 0: the facet's floor is met
  for (int v = 0; v < nv; ++v) {
    const int s = ft.start[static_cast<std::size_t>(v)], e = ft.start[static_cast<std::size_t>(v) + 1];
    if (!in_zone(products.middleRows(s, e - s))) return false;
  }
  return true;
}

/// Is some point of the segments between two columns of the sample's wrenches in the zone,
/// given `c` (rows x m) = a_k . w'_j - floor_k? On the segment x = t w'_a + (1 - t) w'_b every
/// row is linear in t, so each row bounds t from one side: an interval per pair, exact.
/// (t = 0 or 1 is a single cone edge; the segment is in conv(W'), so it may be the partner.)
bool in_zone(const Eigen::Ref<const Eigen::MatrixXd>& c) {
  const int m = static_cast<int>(c.cols());
  for (int a = 0; a < m; ++a)
    if ((c.col(a).array() >= 0).all()) return true;
  for (int a = 0; a < m; ++a)
    for (int b = a + 1; b < m; ++b) {
      double lo = 0, hi = 1;  // x = t w'_a + (1 - t) w'_b: row value t ca + (1 - t) cb
      for (Eigen::Index r = 0; r < c.rows() && lo <= hi; ++r) {
        const double ca = c(r, a), cb = c(r, b), slope = ca - cb;
        if (slope > 0) lo = std::max(lo, -cb / slope);
        else if (slope < 0) hi = std::min(hi, -cb / slope);
        else if (cb < 0) hi = -1;
      }
      if (lo <= hi) return true;
    }
  return false;
}

}  // namespace

ContactRegionsResult contact_regions(const SearchProblem& problem, const std::vector<int>& indices,
                                     const RegionOptions& options) {
  const double f = options.fraction;
  if (!(std::isfinite(f) && f > 0 && f <= 1)) detail::fail("fraction", "a number in (0, 1]", f);
  if (!(std::isfinite(options.relative_margin) && options.relative_margin >= 0 &&
        options.relative_margin < 1))
    detail::fail("relative_margin", "a number in [0, 1)", options.relative_margin);
  const GraspProblem& gp = problem.grasp_problem();
  const WrenchSpaceOptions& o = gp.options();
  if (o.gws != GwsType::L1)
    detail::fail("gws", "L1 (the contact regions are proved for the L1 GWS only)", "Linf");
  const int n = problem.contacts();
  if (static_cast<int>(indices.size()) != n)
    detail::fail("indices", std::to_string(n) + " sample indices (one per contact)", indices.size());
  const int K = gp.num_samples();
  for (int i = 0; i < n; ++i) {
    const int k = indices[static_cast<std::size_t>(i)];
    if (k < 0 || k >= K)
      detail::fail("indices", "sample indices in [0, " + std::to_string(K) + ")",
                   std::to_string(k) + " at position " + std::to_string(i));
    if (!problem.is_allowed(k))
      detail::fail("indices", "allowed samples (not masked or excluded)",
                   std::to_string(k) + " at position " + std::to_string(i));
  }

  GraspWorkspace ws;
  ContactRegionsResult out;
  out.quality = evaluate_grasp(gp, indices.data(), n, ws, EvalMethod::FullHull);
  const GraspQuality& q = out.quality;
  if (!qualifies(q))
    detail::fail("indices", "a qualifying grasp (force closure and condition 2)",
                 q.force_closure ? "a grasp failing condition 2" : "a grasp that is not force closure");
  const HullResult& hull = ws.hull();
  const bool precision = problem.type() == GraspType::Precision;

  // The wrench scale S of the safety margins: precision bounds every region grasp's wrenches
  // by Q / fraction; a power region grasp's wrenches by the largest sample wrench.
  double S = 0.0;
  if (precision) {
    S = q.precision / f;
  } else {
    for (int k : problem.allowed_samples()) S = std::max(S, problem.sample_wrench_norm(k));
  }
  const double s = options.relative_margin * S;
  Thresholds t;
  t.eps_floor = precision ? s : std::max(f * q.epsilon, s);
  t.ext_floor = o.has_external_wrench ? s : 0.0;
  if (precision) t.prec_ceiling = S;
  if (q.epsilon < t.eps_floor)
    detail::fail("indices", "a grasp with epsilon >= the safety margin " + std::to_string(s) + " N",
                 q.epsilon);
  if (o.has_external_wrench && !(q.external_margin >= t.ext_floor))
    detail::fail("indices", "a grasp with external margin >= the safety margin " + std::to_string(s) + " N",
                 q.external_margin);
  t.delta = q.epsilon - t.eps_floor;
  if (o.has_external_wrench) t.delta = std::min(t.delta, q.external_margin - t.ext_floor);

  out.epsilon_floor = t.eps_floor;
  out.external_floor = t.ext_floor;
  out.precision_ceiling = t.prec_ceiling;
  out.delta = options.method == RegionMethod::Hausdorff ? t.delta : 0.0;
  out.hull_vertices = static_cast<int>(hull.vertices.size());
  out.hull_facets = hull.num_facets();

  const int m = gp.cone_edges();
  const std::vector<FingerTest> tests = finger_tests(ws.wrenches(), hull, n, m, o, t);
  const WrenchMatrix& sw = gp.sample_wrenches();
  const Eigen::Matrix3Xd& normals = gp.normals();
  Eigen::MatrixXd products;
  std::vector<char> seen(static_cast<std::size_t>(K));
  std::deque<int> queue;
  out.regions.resize(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const FingerTest& ft = tests[static_cast<std::size_t>(i)];
    ContactRegion& region = out.regions[static_cast<std::size_t>(i)];
    region.contact = indices[static_cast<std::size_t>(i)];
    std::fill(seen.begin(), seen.end(), 0);
    // The contact is the grasp itself (it passes its own test up to rounding at fraction 1).
    region.samples.push_back(region.contact);
    region.parent.push_back(-1);
    seen[static_cast<std::size_t>(region.contact)] = 1;
    for (std::size_t head = 0; head < region.samples.size(); ++head) {
      const int a = region.samples[head];
      const int* nb = problem.neighbors(a);
      for (int e = 0; e < problem.num_neighbors(); ++e) {
        const int b = nb[e];
        if (b < 0 || seen[static_cast<std::size_t>(b)]) continue;
        if (!(normals.col(a).dot(normals.col(b)) > kMinNormalDot)) continue;
        seen[static_cast<std::size_t>(b)] = 1;
        if (precision && !(problem.sample_wrench_norm(b) <= t.prec_ceiling)) continue;
        if (!passes(ft, sw.middleCols(static_cast<Eigen::Index>(b) * m, m), options.method,
                    t.delta, products))
          continue;
        region.samples.push_back(b);
        region.parent.push_back(static_cast<int>(head));
      }
    }
  }
  return out;
}

RegionLocation locate_in_region(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                                const ContactRegion& region, const Eigen::Vector3d& point,
                                double max_distance) {
  if (!(max_distance >= 0)) detail::fail("max_distance", "a distance >= 0 (m)", max_distance);
  if (region.samples.empty()) detail::fail("region", "a region with at least one sample", "an empty one");
  if (!point.allFinite()) detail::fail("point", "3 finite coordinates (m)", "a NaN or Inf");
  const Eigen::Index K = points.cols();
  for (int k : region.samples)
    if (k < 0 || k >= K)
      detail::fail("region", "sample indices in [0, " + std::to_string(K) + ")", k);
  Eigen::Index nearest_all = 0;
  const double d2_all = (points.colwise() - point).colwise().squaredNorm().minCoeff(&nearest_all);
  RegionLocation loc;
  double best = std::numeric_limits<double>::infinity();
  for (int k : region.samples) {
    const double d2 = (points.col(k) - point).squaredNorm();
    if (d2 < best || (d2 == best && k < loc.nearest)) { best = d2; loc.nearest = k; }
    if (k == nearest_all) loc.inside = d2_all <= max_distance * max_distance;
  }
  loc.distance = std::sqrt(best);
  return loc;
}

}  // namespace grasp_tool
