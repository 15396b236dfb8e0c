// Force closure and quality measures: hand-derived cases, the fast path against the full
// hull on the YCB test hammer, thread independence, and no allocation after warm-up.
#include <gtest/gtest.h>

#include "grasp_tool/quality.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/QR>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <new>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "malloc_counter.hpp"  // sees malloc too: Eigen allocates with it
#include "contacts_for_tests.hpp"

using namespace grasp_tool;
using grasp_tool::testing::make_contacts;

namespace {

// ---- a surface sample of a binary STL (independent of the objects module, issue 4) ---------
struct Sample {
  Eigen::Matrix3Xd points, normals;  // inward normals
  Eigen::Vector3d center;            // centroid of the solid
  double radius = 0;                 // max vertex distance from the centre (default rho)
};

Sample sample_stl(const std::string& path, int count, unsigned seed) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << "cannot open " << path;
  char header[80];
  in.read(header, 80);
  std::uint32_t tris = 0;
  in.read(reinterpret_cast<char*>(&tris), 4);
  std::vector<Eigen::Matrix3d> T(tris);
  for (std::uint32_t t = 0; t < tris; ++t) {
    float buf[12];
    in.read(reinterpret_cast<char*>(buf), 48);
    in.ignore(2);
    for (int v = 0; v < 3; ++v) T[t].col(v) = Eigen::Vector3d(buf[3 + 3 * v], buf[4 + 3 * v], buf[5 + 3 * v]);
  }
  Sample s;
  // Solid centroid from signed tetrahedra (origin, triangle).
  double vol = 0;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  std::vector<double> cdf(tris);
  double area = 0;
  for (std::uint32_t t = 0; t < tris; ++t) {
    const double v6 = T[t].col(0).dot(T[t].col(1).cross(T[t].col(2)));
    vol += v6;
    acc += v6 * (T[t].col(0) + T[t].col(1) + T[t].col(2)) / 4.0;
    area += 0.5 * (T[t].col(1) - T[t].col(0)).cross(T[t].col(2) - T[t].col(0)).norm();
    cdf[t] = area;
  }
  s.center = acc / vol;
  for (const auto& t : T)
    for (int v = 0; v < 3; ++v) s.radius = std::max(s.radius, (t.col(v) - s.center).norm());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  s.points.resize(3, count);
  s.normals.resize(3, count);
  for (int k = 0; k < count;) {
    const double r = U(rng) * area;
    const auto t = static_cast<std::size_t>(std::lower_bound(cdf.begin(), cdf.end(), r) - cdf.begin());
    const Eigen::Matrix3d& M = T[std::min<std::size_t>(t, tris - 1)];
    const Eigen::Vector3d n = (M.col(1) - M.col(0)).cross(M.col(2) - M.col(0));
    if (!(n.norm() > 0)) continue;
    double a = U(rng), b = U(rng);
    if (a + b > 1) {
      a = 1 - a;
      b = 1 - b;
    }
    s.points.col(k) = M.col(0) + a * (M.col(1) - M.col(0)) + b * (M.col(2) - M.col(0));
    s.normals.col(k) = -n.normalized();  // STL winding is outward: inward = -face normal
    ++k;
  }
  return s;
}

const std::string kYcb = GRASP_TOOL_TEST_DATA_DIR "/ycb";
const Sample& hammer() {
  static const Sample s = sample_stl(kYcb + "/048_hammer.stl", 2000, 7);
  return s;
}

GraspIndexMatrix random_grasps(int k, int n, int K, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> U(0, K - 1);
  GraspIndexMatrix g(k, n);
  for (int r = 0; r < k; ++r)
    for (int c = 0; c < n; ++c) g(r, c) = U(rng);
  return g;
}

WrenchSpaceOptions options_for(const Sample& s) {
  WrenchSpaceOptions o;
  o.torque_scale = s.radius;
  o.center = s.center;
  return o;
}

/// Random contacts on the cube [-1, 1]^3: a random face, a random point on it.
void cube_contacts(int n, std::mt19937& rng, Eigen::Matrix3Xd& p, Eigen::Matrix3Xd& nrm) {
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::uniform_int_distribution<int> F(0, 5);
  p.resize(3, n);
  nrm.resize(3, n);
  for (int i = 0; i < n; ++i) {
    const int f = F(rng), axis = f / 2;
    const double sign = f % 2 ? 1.0 : -1.0;
    p.col(i) = Eigen::Vector3d(U(rng), U(rng), U(rng));
    p(axis, i) = sign;
    nrm.col(i) = -sign * Eigen::Vector3d::Unit(axis);
  }
}

}  // namespace

// ---- hand-derived cases ---------------------------------------------------------------------

TEST(ForceClosure, FrictionlessNeedsSevenContacts) {
  // mu = 0: the m edges of a contact coincide, so n contacts give n distinct wrenches, and
  // fewer than 7 vectors cannot positively span R^6. So no grasp of <= 6 contacts is force
  // closure, whatever the object (here random contacts on a cube).
  std::mt19937 rng(3);
  WrenchSpaceOptions o;
  o.torque_scale = std::sqrt(3.0);
  GraspWorkspace ws;
  for (int n = 1; n <= 6; ++n)
    for (int trial = 0; trial < 50; ++trial) {
      Eigen::Matrix3Xd p, nrm;
      cube_contacts(n, rng, p, nrm);
      for (EvalMethod method : {EvalMethod::Fast, EvalMethod::FullHull}) {
        const ContactQuality c = evaluate_contacts(make_contacts(p, nrm, 0.0), o, ws, method);
        EXPECT_FALSE(c.quality.force_closure) << "n = " << n;
        EXPECT_EQ(c.quality.epsilon, 0.0);
        EXPECT_LE(c.quality.rank, n);
      }
    }
}

TEST(ForceClosure, FrictionlessSevenContactsEpsilonIsTheSimplexInradius) {
  // mu = 0 and 7 contacts: W is the simplex of the 7 wrenches w_k. The facet opposite w_k is
  // aff{w_j, j != k}: a . x = b with a = u / |u|, b = 1 / |u| where w_j . u = 1 (j != k).
  // Force closure iff the origin is strictly inside (all barycentric weights > 0), and then
  // epsilon = min_k b_k. Computed here by 6 x 6 solves, independently of the hull.
  std::mt19937 rng(11);
  WrenchSpaceOptions o;
  o.torque_scale = std::sqrt(3.0);
  GraspWorkspace ws;
  int fc = 0, not_fc = 0;
  for (int trial = 0; trial < 20000 && (fc < 5 || not_fc < 5); ++trial) {
    Eigen::Matrix3Xd p, nrm;
    cube_contacts(7, rng, p, nrm);
    Eigen::Matrix<double, 6, 7> w;
    for (int i = 0; i < 7; ++i) {
      w.col(i).head<3>() = nrm.col(i);
      w.col(i).tail<3>() = p.col(i).cross(nrm.col(i)) / o.torque_scale;
    }
    // Barycentric weights of the origin: [w; 1] lambda = [0; 1].
    Eigen::Matrix<double, 7, 7> A;
    A.topRows<6>() = w;
    A.row(6).setOnes();
    Eigen::Matrix<double, 7, 1> rhs = Eigen::Matrix<double, 7, 1>::Zero();
    rhs[6] = 1;
    const Eigen::Matrix<double, 7, 1> lambda = A.fullPivLu().solve(rhs);
    if (std::abs(A.determinant()) < 1e-6) continue;  // skip nearly flat simplices
    const bool inside = (lambda.array() > 1e-6).all();
    if (!inside && (lambda.array() > -1e-6).all()) continue;  // skip near-boundary cases
    double eps = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 7; ++k) {
      Eigen::Matrix<double, 6, 6> B;
      for (int j = 0, c = 0; j < 7; ++j)
        if (j != k) B.col(c++) = w.col(j);
      const Eigen::Matrix<double, 6, 1> u = B.transpose().fullPivLu().solve(Eigen::Matrix<double, 6, 1>::Ones());
      eps = std::min(eps, 1.0 / u.norm());
    }
    for (EvalMethod method : {EvalMethod::Fast, EvalMethod::FullHull}) {
      const ContactQuality c = evaluate_contacts(make_contacts(p, nrm, 0.0), o, ws, method);
      ASSERT_EQ(c.quality.force_closure, inside);
      if (inside) EXPECT_NEAR(c.quality.epsilon, eps, 1e-12 * eps);
      EXPECT_NEAR(c.quality.precision, std::sqrt(w.colwise().squaredNorm().maxCoeff()), 1e-12);
    }
    (inside ? fc : not_fc)++;
  }
  EXPECT_GE(fc, 5);
  EXPECT_GE(not_fc, 5);
}

TEST(ForceClosure, AntipodalPairIsNeverForceClosure) {
  // Two contacts: every force acts at a point of the line through both contacts, so the
  // torque about that line is zero for every wrench: rank <= 5, whatever mu.
  std::mt19937 rng(5);
  std::normal_distribution<double> N(0.0, 1.0);
  WrenchSpaceOptions o;
  o.torque_scale = 1.0;
  GraspWorkspace ws;
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d axis = Eigen::Vector3d(N(rng), N(rng), N(rng)).normalized();
    const Eigen::Vector3d mid(0.1 * N(rng), 0.1 * N(rng), 0.1 * N(rng));
    Eigen::Matrix3Xd p(3, 2), nrm(3, 2);
    p.col(0) = mid + axis;
    p.col(1) = mid - axis;
    nrm.col(0) = -axis;
    nrm.col(1) = axis;
    for (double mu : {0.3, 1.0, 3.0}) {
      const ContactQuality c = evaluate_contacts(make_contacts(p, nrm, mu), o, ws);
      EXPECT_FALSE(c.quality.force_closure);
      EXPECT_EQ(c.quality.rank, 5);
      EXPECT_EQ(c.quality.stage, DecisionStage::Degenerate);
    }
  }
}

TEST(ForceClosure, FrictionAntipodalPairPutsTheOriginOnTheBoundary) {
  // Cube [-1, 1]^3, mu = 0.3. Contacts at (+-1, 0, 0) pushing along -+x: their wrenches have no
  // moment about the x axis and include opposite forces along it, so the origin is in W, on
  // the hyperplane "moment about x = 0". The third contact at (0, 1, 0.5) pushes along -y with
  // |f_z| <= 0.3: its moment about x is f_z - 0.5 f_y = f_z + 0.5 in [0.2, 0.8] > 0. Nothing
  // gives a negative moment about x: not force closure, origin on the boundary (eps = 0). The
  // fast path certifies it by the contact-pair plane, without the hull.
  Eigen::Matrix3Xd p(3, 3), n(3, 3);
  p << 1, -1, 0, 0, 0, 1, 0, 0, 0.5;
  n << -1, 1, 0, 0, 0, -1, 0, 0, 0;
  WrenchSpaceOptions o;
  o.torque_scale = std::sqrt(3.0);
  GraspWorkspace ws;
  const ContactQuality full = evaluate_contacts(make_contacts(p, n, 0.3), o, ws, EvalMethod::FullHull);
  EXPECT_FALSE(full.quality.force_closure);
  EXPECT_EQ(full.quality.rank, 6);
  const ContactQuality fast = evaluate_contacts(make_contacts(p, n, 0.3), o, ws, EvalMethod::Fast);
  EXPECT_FALSE(fast.quality.force_closure);
  EXPECT_EQ(fast.quality.stage, DecisionStage::ExactTest);
  // Moving the third contact to z = 0 keeps the moment about x at f_z in [-0.3, 0.3]: both
  // signs, and the grasp becomes force closure (a classic three-finger grasp of a cube).
  p(2, 2) = 0.0;
  const ContactQuality fc = evaluate_contacts(make_contacts(p, n, 0.3), o, ws, EvalMethod::Fast);
  const ContactQuality fcf = evaluate_contacts(make_contacts(p, n, 0.3), o, ws, EvalMethod::FullHull);
  EXPECT_EQ(fc.quality.force_closure, fcf.quality.force_closure);
  EXPECT_NEAR(fc.quality.epsilon, fcf.quality.epsilon, 1e-12);
}

TEST(ForceClosure, SphereWithoutFrictionHasNoTorque) {
  // On a sphere every inward normal passes through the centre, so with mu = 0 all torques
  // about the centre vanish: rank <= 3 and never force closure, for any number of contacts.
  std::mt19937 rng(9);
  std::normal_distribution<double> N(0.0, 1.0);
  WrenchSpaceOptions o;
  o.torque_scale = 2.0;
  GraspWorkspace ws;
  for (int n : {7, 12, 30}) {
    Eigen::Matrix3Xd p(3, n), nrm(3, n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d d = Eigen::Vector3d(N(rng), N(rng), N(rng)).normalized();
      p.col(i) = 2.0 * d;
      nrm.col(i) = -d;
    }
    const ContactQuality c = evaluate_contacts(make_contacts(p, nrm, 0.0), o, ws);
    EXPECT_FALSE(c.quality.force_closure);
    EXPECT_EQ(c.quality.rank, 3);
    // With friction the same contacts resist torques too.
    const ContactQuality f = evaluate_contacts(make_contacts(p, nrm, 0.5), o, ws);
    EXPECT_EQ(f.quality.rank, 6);
  }
}

TEST(Quality, CrossPolytopeFromHull) {
  // W = {+-e_k}: the cross-polytope; its facets are the 64 sign patterns s . x = 1 with
  // normal s / sqrt(6), so epsilon = 1 / sqrt(6), precision = 1, 6-volume = 2^6 / 6!.
  WrenchMatrix w(6, 12);
  w.setZero();
  for (int k = 0; k < 6; ++k) {
    w(k, 2 * k) = 1;
    w(k, 2 * k + 1) = -1;
  }
  WrenchSpaceOptions o;
  o.torque_scale = 1;
  o.compute_volume = true;
  HullOptions ho;
  const HullResult hull = convex_hull(w, ho);
  const GraspQuality q = quality_from_hull(w, hull, o);
  EXPECT_TRUE(q.force_closure);
  EXPECT_NEAR(q.epsilon, 1 / std::sqrt(6.0), 1e-12);
  EXPECT_NEAR(q.precision, 1.0, 1e-15);
  EXPECT_NEAR(q.volume, 64.0 / 720.0, 1e-12);
  EXPECT_EQ(q.rank, 6);
  EXPECT_NEAR(q.weakest_direction.norm(), 1.0, 1e-12);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(std::abs(q.weakest_direction[k]), 1 / std::sqrt(6.0), 1e-12);
}

TEST(Quality, RankOfDegenerateSets) {
  WrenchMatrix w = WrenchMatrix::Random(6, 20);
  EXPECT_EQ(wrench_rank(w), 6);
  w.row(2).setZero();
  EXPECT_EQ(wrench_rank(w), 5);
  w.row(4) = 2.0 * w.row(1) - w.row(0);
  EXPECT_EQ(wrench_rank(w), 4);
  EXPECT_EQ(wrench_rank(WrenchMatrix::Zero(6, 5)), 0);
  EXPECT_EQ(wrench_rank(WrenchMatrix::Random(6, 3)), 3);
  EXPECT_EQ(wrench_rank(WrenchMatrix(6, 0)), 0);
}

TEST(Quality, ConditionTwoFailsPastEpsilonAlongTheWeakestDirection) {
  // The largest origin-centred ball in W has radius eps and touches the facet with normal a
  // (the weakest direction). The grasp must supply -w_ext: with w_ext = -t eps a, the point
  // t eps a is inside W for t < 1 (inside the ball) and outside for t > 1 (past the facet).
  const Sample& s = hammer();
  const GraspProblem problem(s.points, s.normals, 0.5, options_for(s));
  GraspWorkspace ws;
  const GraspIndexMatrix g = random_grasps(4000, 4, problem.num_samples(), 21);
  int tested = 0;
  for (Eigen::Index r = 0; r < g.rows() && tested < 20; ++r) {
    const GraspQuality q = evaluate_grasp(problem, g.row(r).transpose(), ws);
    if (!q.force_closure) continue;
    ++tested;
    for (double t : {0.0, 0.5, 0.99, 1.01, 2.0}) {
      WrenchSpaceOptions o = options_for(s);
      o.has_external_wrench = true;
      o.external_wrench = -t * q.epsilon * q.weakest_direction;
      const GraspProblem loaded(s.points, s.normals, 0.5, o);
      for (EvalMethod method : {EvalMethod::Fast, EvalMethod::FullHull}) {
        const GraspQuality ql = evaluate_grasp(loaded, g.row(r).transpose(), ws, method);
        EXPECT_EQ(ql.external_ok, t < 1.0) << "t = " << t;
        EXPECT_TRUE(ql.force_closure);
        // The fast path leaves the margin out (NaN) when it certifies -w_ext outside W.
        if (method == EvalMethod::FullHull || t < 1.0 || !std::isnan(ql.external_margin))
          EXPECT_NEAR(ql.external_margin, (1 - t) * q.epsilon, 1e-9 * q.precision) << "t = " << t;
      }
    }
  }
  EXPECT_EQ(tested, 20);
}

TEST(Quality, GravityLoadOnAForceClosureGrasp) {
  // Gravity through the centre: -w_ext = (0, 0, m g, 0, 0, 0); resisted iff m g is below the
  // support of W in... checked against the facet test computed here from the hull.
  const Sample& s = hammer();
  WrenchSpaceOptions o = options_for(s);
  const GraspProblem problem(s.points, s.normals, 0.5, o);
  GraspWorkspace ws;
  const GraspIndexMatrix g = random_grasps(2000, 4, problem.num_samples(), 33);
  int checked = 0;
  for (Eigen::Index r = 0; r < g.rows() && checked < 10; ++r) {
    if (!evaluate_grasp(problem, g.row(r).transpose(), ws, EvalMethod::FullHull).force_closure) continue;
    ++checked;
    for (double mass : {0.01, 0.1, 1.0}) {
      WrenchSpaceOptions lo = o;
      lo.has_external_wrench = true;
      lo.external_wrench = gravity_wrench(mass, Eigen::Vector3d(0, 0, -9.81), s.center, s.center, s.radius);
      const GraspProblem loaded(s.points, s.normals, 0.5, lo);
      const GraspQuality q = evaluate_grasp(loaded, g.row(r).transpose(), ws, EvalMethod::FullHull);
      const HullResult& h = ws.hull();
      bool ok = true;
      for (int f = 0; f < h.num_facets(); ++f)
        ok = ok && h.normal(f).dot(-lo.external_wrench) < h.offsets[f] - 1e-9 * q.precision;
      EXPECT_EQ(q.external_ok, ok);
    }
  }
  EXPECT_EQ(checked, 10);
}

TEST(Quality, ValueFunction) {
  EXPECT_DOUBLE_EQ(value_function(0.5, 1.0, QualityType::Power), 0.5);
  EXPECT_DOUBLE_EQ(value_function(2.0, 1.0, QualityType::Precision), 0.5);
  EXPECT_DOUBLE_EQ(value_function(0.0, 1.0, QualityType::Power), 0.0);
  EXPECT_THROW(value_function(1.0, 0.0, QualityType::Power), std::invalid_argument);
}

TEST(Contacts, SlipFlagsAndMeasuredForces) {
  // Three contacts on a cube; forces inside, on and outside the Coulomb cone (mu = 0.5).
  Eigen::Matrix3Xd p(3, 3), n(3, 3), f(3, 3);
  p.col(0) << 1, 0, 0;
  n.col(0) << -1, 0, 0;
  f.col(0) << -2, 0.5, 0;  // f_n = 2, |f_t| = 0.5 < mu f_n: holds
  p.col(1) << -1, 0, 0;
  n.col(1) << 1, 0, 0;
  f.col(1) << 1, 0, 0.5;  // f_n = 1, |f_t| = 0.5 = mu f_n: on the cone, holds
  p.col(2) << 0, 1, 0;
  n.col(2) << 0, -1, 0;
  f.col(2) << 0.9, -1, 0;  // f_n = 1, |f_t| = 0.9 > mu f_n: slips
  Contacts c = make_contacts(p, n, 0.5);
  c.force_vectors = f;
  WrenchSpaceOptions o;
  o.torque_scale = 1;
  GraspWorkspace ws;
  const ContactQuality q = evaluate_contacts(c, o, ws);
  ASSERT_EQ(q.slipping.size(), 3u);
  EXPECT_FALSE(q.slipping[0]);
  EXPECT_FALSE(q.slipping[1]);  // exactly on the cone: accepted (tolerance)
  EXPECT_TRUE(q.slipping[2]);
  EXPECT_NEAR(q.normal_forces[0], 2.0, 1e-15);
  EXPECT_NEAR(q.normal_forces[1], 1.0, 1e-15);
  // Pulling contact: flagged and left out of the GWS.
  c.force_vectors.col(0) = Eigen::Vector3d(1, 0, 0);
  const ContactQuality pull = evaluate_contacts(c, o, ws);
  EXPECT_TRUE(pull.slipping[0]);
  EXPECT_EQ(pull.normal_forces[0], 0.0);
  EXPECT_EQ(ws.wrenches().cols(), 2 * 8);
  // Both kinds of measured forces at once is an error.
  c.normal_forces = Eigen::VectorXd::Ones(3);
  EXPECT_THROW(evaluate_contacts(c, o, ws), std::invalid_argument);
  // Scalar normal forces scale the wrenches: epsilon scales linearly.
  Contacts s = make_contacts(p, n, 0.5);
  s.normal_forces = Eigen::VectorXd::Constant(3, 2.0);
  const ContactQuality q2 = evaluate_contacts(s, o, ws);
  o.f_max = 2.0;
  const ContactQuality q3 = evaluate_contacts(make_contacts(p, n, 0.5), o, ws);
  EXPECT_EQ(q2.quality.force_closure, q3.quality.force_closure);
  EXPECT_NEAR(q2.quality.precision, q3.quality.precision, 1e-15);
}

// ---- fast path against the full hull --------------------------------------------------------

namespace {
void expect_same(const GraspQuality& a, const GraspQuality& b, const std::string& where) {
  ASSERT_EQ(a.force_closure, b.force_closure) << where;
  ASSERT_EQ(a.external_ok, b.external_ok) << where;
  ASSERT_EQ(a.rank, b.rank) << where;
  // The expanding polytope returns the hull's minimum facet offset to 1e-12 * scale.
  ASSERT_NEAR(a.epsilon, b.epsilon, 1e-12 * b.precision) << where;
  ASSERT_NEAR(a.epsilon, b.epsilon, 1e-9 * b.epsilon) << where;
  ASSERT_EQ(a.precision, b.precision) << where;
  if (a.force_closure) {
    ASSERT_NEAR(a.weakest_direction.dot(b.weakest_direction), 1.0, 1e-9) << where;
  } else {
    ASSERT_TRUE(a.weakest_direction.isZero() && b.weakest_direction.isZero()) << where;
  }
  if (!std::isnan(a.external_margin) && !std::isnan(b.external_margin) && a.external_ok)
    ASSERT_NEAR(a.external_margin, b.external_margin, 1e-12 * b.precision) << where;
}
}  // namespace

TEST(FastPath, SameAnswersAsTheFullHullOnTheHammer) {
  const Sample& s = hammer();
  std::int64_t total = 0;
  FastPathStats all;
  for (double mu : {0.5, 0.3}) {
    const GraspProblem problem(s.points, s.normals, mu, options_for(s));
    for (int n : {3, 4, 5}) {
      const int k = n == 3 ? 3500 : n == 4 ? 1000 : 500;  // the full hull costs ~1-3 ms
      const GraspIndexMatrix g = random_grasps(k, n, problem.num_samples(), 100 * n + (mu > 0.4));
      GraspWorkspace fast, full;
      int fc = 0;
      for (int r = 0; r < k; ++r) {
        const GraspQuality a = evaluate_grasp(problem, g.row(r).transpose(), fast, EvalMethod::Fast);
        const GraspQuality b = evaluate_grasp(problem, g.row(r).transpose(), full, EvalMethod::FullHull);
        expect_same(a, b, "mu " + std::to_string(mu) + " n " + std::to_string(n) + " row " + std::to_string(r));
        fc += a.force_closure;
      }
      total += k;
      all += fast.stats;
      EXPECT_GT(fc, 0) << "no force-closure grasp: the comparison would be one-sided";
      EXPECT_LT(fc, k);
    }
  }
  EXPECT_GE(total, 10000);
  // The cheap tests must actually reject most non-force-closure grasps without a hull.
  EXPECT_GT(all.rejected_force + all.rejected_torque + all.rejected_exact,
            (all.evaluated - all.force_closure) / 2);
  EXPECT_GT(all.nearest_facet, all.full_hull) << "the expanding polytope should decide most survivors";
  std::printf("fast path: %lld evaluated, %lld degenerate, %lld force test, %lld torque test, "
              "%lld exact test, %lld nearest facet, %lld full hulls, %lld force closure\n",
              static_cast<long long>(all.evaluated), static_cast<long long>(all.degenerate),
              static_cast<long long>(all.rejected_force), static_cast<long long>(all.rejected_torque),
              static_cast<long long>(all.rejected_exact), static_cast<long long>(all.nearest_facet),
              static_cast<long long>(all.full_hull),
              static_cast<long long>(all.force_closure));
}

TEST(FastPath, SameAnswersWithAnExternalWrenchAndLInfinity) {
  const Sample& s = hammer();
  struct Case {
    GwsType gws;
    std::optional<GwsType> load;
    const char* name;
  };
  for (const Case& c : {Case{GwsType::L1, {}, "L1"}, Case{GwsType::LInfinity, {}, "Linf"},
                        Case{GwsType::L1, GwsType::LInfinity, "L1, load on Linf"},
                        Case{GwsType::LInfinity, GwsType::L1, "Linf, load on L1"}}) {
    WrenchSpaceOptions o = options_for(s);
    o.gws = c.gws;
    o.load_gws = c.load;
    const bool linf_hull = c.gws == GwsType::LInfinity || c.load == GwsType::LInfinity;
    o.cone_edges = linf_hull ? 4 : 8;  // the full-hull reference has (m + 1)^n points
    o.has_external_wrench = true;
    o.external_wrench = gravity_wrench(0.002, Eigen::Vector3d(0, 0, -9.81), s.center, s.center, s.radius);
    const GraspProblem problem(s.points, s.normals, 0.5, o);
    const GraspIndexMatrix g = random_grasps(linf_hull ? 300 : 400, 3, problem.num_samples(), 77);
    GraspWorkspace fast, full;
    int ext = 0, fc = 0;
    for (int r = 0; r < g.rows(); ++r) {
      const GraspQuality a = evaluate_grasp(problem, g.row(r).transpose(), fast, EvalMethod::Fast);
      const GraspQuality b = evaluate_grasp(problem, g.row(r).transpose(), full, EvalMethod::FullHull);
      expect_same(a, b, std::string(c.name) + " row " + std::to_string(r));
      ext += a.external_ok;
      fc += a.force_closure;
    }
    EXPECT_GT(ext, 0) << c.name;
    EXPECT_GT(fc, 0) << c.name;
  }
}

TEST(Batch, IndependentOfTheThreadCount) {
  const Sample& s = hammer();
  const GraspProblem problem(s.points, s.normals, 0.5, options_for(s));
  const GraspIndexMatrix g = random_grasps(3000, 4, problem.num_samples(), 5);
  const std::vector<GraspQuality> one = evaluate_grasps(problem, g, 1);
  const std::vector<GraspQuality> two = evaluate_grasps(problem, g, 2);
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t r = 0; r < one.size(); ++r) {
    ASSERT_EQ(one[r].force_closure, two[r].force_closure);
    ASSERT_EQ(std::memcmp(&one[r].epsilon, &two[r].epsilon, sizeof(double)), 0);  // bit-identical
    ASSERT_EQ(std::memcmp(&one[r].precision, &two[r].precision, sizeof(double)), 0);
    ASSERT_TRUE(one[r].weakest_direction == two[r].weakest_direction);
  }
  GraspIndexMatrix bad = g.topRows(2);
  bad(1, 2) = problem.num_samples();
  EXPECT_THROW(evaluate_grasps(problem, bad, 2), std::invalid_argument);
}

TEST(Workspace, NoAllocationAfterWarmUp) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  const Sample& s = hammer();
  const GraspProblem problem(s.points, s.normals, 0.5, options_for(s));
  const GraspIndexMatrix g = random_grasps(4000, 3, problem.num_samples(), 8);
  GraspWorkspace ws;
  // Warm-up; the fast path now rarely builds a hull, so the hull's buffers are sized by
  // full-hull evaluations of the same grasps too.
  for (int r = 0; r < 2000; ++r) {
    evaluate_grasp(problem, g.row(r).data(), 3, ws);
    evaluate_grasp(problem, g.row(r).data(), 3, ws, EvalMethod::FullHull);
  }
  const std::int64_t before = g_allocations.load();
  int hulls = 0;
  for (int r = 2000; r < 4000; ++r) hulls += evaluate_grasp(problem, g.row(r).data(), 3, ws).stage == DecisionStage::FullHull;
  EXPECT_GT(hulls, 0);
  EXPECT_EQ(g_allocations.load() - before, 0) << "allocations in 2000 evaluations after warm-up";
}

TEST(Workspace, TheCounterSeesMalloc) {
  // Eigen's dynamic matrices allocate with malloc, not operator new: the counter must see both.
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  const long c0 = g_allocations.load();
  Eigen::MatrixXd a = Eigen::MatrixXd::Random(40, 6);
  volatile double sink = Eigen::HouseholderQR<Eigen::MatrixXd>(a).matrixQR()(0, 0);
  static_cast<void>(sink);
  EXPECT_GE(g_allocations.load() - c0, 2);
}

TEST(Workspace, NoAllocationOnTwoContactAndDegenerateGrasps) {
  // Below rank 6 the cheap rank certificate fails and the accurate rank decides: every
  // 1- and 2-contact grasp (two contacts never resist a torque about the line through them),
  // grasps with a contact twice, and mu = 0 (each contact one wrench). For L1 and L-infinity.
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  const Sample& s = hammer();
  for (GwsType gws : {GwsType::L1, GwsType::LInfinity})
    for (double mu : {0.0, 0.5}) {
      WrenchSpaceOptions o = options_for(s);
      o.gws = gws;
      const GraspProblem problem(s.points, s.normals, mu, o);
      std::vector<GraspIndexMatrix> sets;
      for (int n = 1; n <= 4; ++n) {
        GraspIndexMatrix g = random_grasps(200, n, problem.num_samples(), 41 * n + 5);
        for (int r = 0; r < g.rows(); r += 2)
          if (n > 1) g(r, n - 1) = g(r, 0);
        sets.push_back(g);
      }
      GraspWorkspace ws;
      int degenerate = 0;
      for (const GraspIndexMatrix& g : sets) {
        const int n = static_cast<int>(g.cols());
        // Warm-up on the same grasps, both methods (buffers are sized per contact count:
        // Eigen's resize reallocates when the size changes).
        for (int r = 0; r < g.rows(); ++r) {
          evaluate_grasp(problem, g.row(r).data(), n, ws);
          evaluate_grasp(problem, g.row(r).data(), n, ws, EvalMethod::FullHull);
        }
        const long before = g_allocations.load();
        for (int r = 0; r < g.rows(); ++r) degenerate += evaluate_grasp(problem, g.row(r).data(), n, ws).rank < 6;
        EXPECT_EQ(g_allocations.load() - before, 0)
            << "allocations in 200 evaluations of " << n << " contacts, mu " << mu
            << (gws == GwsType::L1 ? ", L1" : ", L-infinity");
      }
      EXPECT_GT(degenerate, 400);  // at least every 1- and 2-contact grasp
    }
}

// ---- L-infinity: the Minkowski sum of the contacts' conv({0} U {w_ij}) (issue 21) ----------

TEST(LInfinity, PrecisionIsTheLargestNormOfTheSums) {
  // Branch and bound against the plain maximum over all (m + 1)^n sums, with duplicated
  // contacts and mu = 0 (every cone edge the same wrench) among them.
  const Sample& s = hammer();
  int checked = 0;
  for (double mu : {0.0, 0.5, 1.2}) {
    WrenchSpaceOptions o = options_for(s);
    o.gws = GwsType::LInfinity;
    o.cone_edges = 4;
    const GraspProblem problem(s.points, s.normals, mu, o);
    GraspWorkspace ws;
    for (int n = 1; n <= 6; ++n) {
      GraspIndexMatrix g = random_grasps(40, n, problem.num_samples(), 31 * n + 7);
      for (int r = 0; r < g.rows(); r += 4)
        if (n > 1) g(r, 1) = g(r, 0);
      for (int r = 0; r < g.rows(); ++r) {
        const GraspQuality q = evaluate_grasp(problem, g.row(r).data(), n, ws);
        WrenchMatrix prim(6, n * 4), sums;
        for (int i = 0; i < n; ++i)
          prim.middleCols(4 * i, 4) = problem.sample_wrenches().middleCols(4 * g(r, i), 4);
        minkowski_sum_wrenches(prim, n, sums);
        const double expected = sums.colwise().norm().maxCoeff();
        ASSERT_NEAR(q.precision, expected, 1e-12 * expected) << "mu " << mu << " n " << n << " row " << r;
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 3 * 6 * 40);
}

TEST(LInfinity, ForceClosureAsUnderL1AndEpsilonBetweenL1AndNTimesL1) {
  const Sample& s = hammer();
  int fc_total = 0, total = 0;
  for (double mu : {0.0, 0.3, 0.8}) {
    WrenchSpaceOptions o = options_for(s);
    const GraspProblem l1(s.points, s.normals, mu, o);
    o.gws = GwsType::LInfinity;
    const GraspProblem linf(s.points, s.normals, mu, o);
    for (int n = 3; n <= 6; ++n) {
      const GraspIndexMatrix g = random_grasps(500, n, l1.num_samples(), 17 * n + 3);
      const std::vector<GraspQuality> a = evaluate_grasps(l1, g, 2);
      const std::vector<GraspQuality> b = evaluate_grasps(linf, g, 2);
      for (int r = 0; r < g.rows(); ++r) {
        const GraspQuality& x = a[static_cast<std::size_t>(r)];
        const GraspQuality& y = b[static_cast<std::size_t>(r)];
        ASSERT_EQ(x.force_closure, y.force_closure) << "mu " << mu << " n " << n << " row " << r;
        ASSERT_EQ(x.rank, y.rank);
        if (!x.force_closure) continue;
        ASSERT_LE(x.epsilon, y.epsilon + 1e-12 * y.precision) << "mu " << mu << " n " << n << " row " << r;
        ASSERT_LE(y.epsilon, n * x.epsilon + 1e-12 * y.precision) << "mu " << mu << " n " << n << " row " << r;
        ASSERT_LE(x.precision, y.precision);
        ASSERT_LE(y.precision, n * x.precision);
        ++fc_total;
      }
      total += static_cast<int>(g.rows());
    }
  }
  EXPECT_GT(fc_total, total / 20);
}

TEST(LInfinity, NoAllocationAfterWarmUp) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  const Sample& s = hammer();
  WrenchSpaceOptions o = options_for(s);
  o.gws = GwsType::LInfinity;
  o.has_external_wrench = true;
  o.external_wrench = gravity_wrench(0.01, Eigen::Vector3d(0, 0, -9.81), s.center, s.center, s.radius);
  const GraspProblem problem(s.points, s.normals, 0.5, o);
  const GraspIndexMatrix g = random_grasps(1500, 4, problem.num_samples(), 12);
  GraspWorkspace ws;
  // Warm-up on the same grasps: the buffers (the rare full-hull fallback's too) then have the
  // size of the largest, so any allocation is one made per evaluation.
  for (int r = 0; r < 1500; ++r) evaluate_grasp(problem, g.row(r).data(), 4, ws);
  const std::int64_t before = g_allocations.load();
  int fc = 0;
  for (int r = 0; r < 1500; ++r) fc += evaluate_grasp(problem, g.row(r).data(), 4, ws).force_closure;
  EXPECT_GT(fc, 0);
  EXPECT_EQ(g_allocations.load() - before, 0) << "allocations in 1500 evaluations after warm-up";
}
