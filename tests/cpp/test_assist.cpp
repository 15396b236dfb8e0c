// Live assistance: the mesh's nearest-point index against brute force, the assignment
// against all permutations, the session's frames (slip, off-surface, pose, bad input),
// directions that never lower the quality, convergence from perturbed optimal grasps on
// the built-in screwdriver and a YCB scan, and no allocation per frame after warm-up.
#include <gtest/gtest.h>

#include "grasp_tool/assignment.hpp"
#include "grasp_tool/assist.hpp"
#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/mesh_io.hpp"
#include "grasp_tool/search.hpp"
#include "grasp_tool/surface_index.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "malloc_counter.hpp"

using namespace grasp_tool;

namespace {

GraspObject ycb_screwdriver() {
  LoadedMesh lm = load_mesh(std::string(GRASP_TOOL_TEST_DATA_DIR) + "/ycb/043_phillips_screwdriver.stl");
  ObjectOptions oo;
  oo.samples = 1500;
  oo.seed = 3;
  return make_object(std::move(lm.mesh), std::move(lm.report), "043_phillips_screwdriver", oo);
}

GraspObject screwdriver() {
  ObjectOptions oo;
  oo.samples = 1500;
  oo.seed = 3;
  return builtin_object("screwdriver", oo);
}

/// A good grasp of `obj` from the library's search (3 contacts, mu 0.5), as 3 x n points.
Eigen::Matrix3Xd optimal_grasp(const GraspObject& obj, GraspType type, int contacts = 3) {
  WrenchSpaceOptions wo;
  wo.torque_scale = obj.radius;
  const GraspProblem gp(obj.samples.points, obj.samples.normals, 0.5, wo);
  const SearchProblem sp(gp, contacts, type);
  SearchOptions so;
  so.seed = 1;
  so.threads = 1;
  so.max_evaluations = 3000;
  const SearchResult r = optimize_grasp(sp, so);
  EXPECT_TRUE(r.found);
  Eigen::Matrix3Xd pts(3, contacts);
  for (int i = 0; i < contacts; ++i) pts.col(i) = obj.samples.points.col(r.best.indices[static_cast<std::size_t>(i)]);
  return pts;
}

/// Walks `length` metres along the surface from p in a random tangent direction.
Eigen::Vector3d walk(const SurfaceIndex& index, Eigen::Vector3d p, double length, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  SurfacePoint sp = index.nearest(p);
  Eigen::Vector3d t(g(rng), g(rng), g(rng));
  const double h = 5e-4;
  for (double done = 0; done < length; done += h) {
    t -= t.dot(sp.normal) * sp.normal;
    t.normalize();
    sp = index.nearest(sp.point + h * t);
  }
  return sp.point;
}

Eigen::MatrixXd forces_at(int n, double f) { return Eigen::MatrixXd::Constant(1, n, f); }

}  // namespace

// ---- nearest point -----------------------------------------------------------------------

TEST(SurfaceIndex, ClosestPointOnTriangleMatchesDenseSampling) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector3d a(g(rng), g(rng), g(rng)), b(g(rng), g(rng), g(rng)), c(g(rng), g(rng), g(rng));
    const Eigen::Vector3d p = 2 * Eigen::Vector3d(g(rng), g(rng), g(rng));
    const Eigen::Vector3d q = closest_point_on_triangle(p, a, b, c);
    // q lies in the triangle: barycentric coordinates in [0, 1].
    Eigen::Matrix<double, 3, 2> E;
    E << b - a, c - a;
    const Eigen::Vector2d uv = E.colPivHouseholderQr().solve(q - a);
    EXPECT_GE(uv.minCoeff(), -1e-9);
    EXPECT_LE(uv.sum(), 1 + 1e-9);
    EXPECT_LT((a + E * uv - q).norm(), 1e-9);
    // No point of a dense barycentric grid is closer.
    const int N = 60;
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= N; ++i)
      for (int j = 0; i + j <= N; ++j)
        best = std::min(best, (a + E * Eigen::Vector2d(double(i) / N, double(j) / N) - p).norm());
    const double d = (q - p).norm();
    EXPECT_LE(d, best + 1e-12);
    EXPECT_GE(d, best - 0.05 * ((b - a).norm() + (c - a).norm()));  // grid spacing
  }
}

TEST(SurfaceIndex, NearestEqualsBruteForceOnYcbScan) {
  const GraspObject obj = ycb_screwdriver();
  const SurfaceIndex index(obj.mesh);
  const Mesh& M = obj.mesh;
  std::mt19937_64 rng(9);
  std::normal_distribution<double> g;
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d q = (trial % 2 ? 0.3 : 1.2) * obj.radius * Eigen::Vector3d(g(rng), g(rng), g(rng));
    double best = std::numeric_limits<double>::infinity();
    for (Eigen::Index f = 0; f < M.F.cols(); ++f)
      best = std::min(best, (closest_point_on_triangle(q, M.V.col(M.F(0, f)), M.V.col(M.F(1, f)), M.V.col(M.F(2, f))) - q).norm());
    const SurfacePoint sp = index.nearest(q);
    ASSERT_NEAR(sp.distance, best, 1e-12);
    EXPECT_NEAR((sp.point - q).norm(), sp.distance, 1e-12);
    // The normal is the face's inward unit normal inside the face, a mean of it and its
    // neighbours' on an edge or a vertex.
    const Eigen::Vector3d a = M.V.col(M.F(0, sp.face)), b = M.V.col(M.F(1, sp.face)), c = M.V.col(M.F(2, sp.face));
    const Eigen::Vector3d n = -(b - a).cross(c - a).normalized();
    EXPECT_NEAR(sp.normal.norm(), 1.0, 1e-12);
    EXPECT_GT(sp.normal.dot(n), 0.0);
  }
}

TEST(SurfaceIndex, EdgePointGetsOneNormalFromEitherFace) {
  // Two faces of a unit cube's corner region: the edge x = 1, y = 1 between the faces
  // x = 1 and y = 1 (inward normals -x and -y): the mean, whichever side the query is on.
  Mesh m;
  m.V.resize(3, 6);
  m.V << 1, 1, 1, 1, 0, 0,
         0, 1, 1, 0, 1, 1,
         0, 0, 1, 1, 0, 1;
  m.F.resize(3, 4);
  m.F << 0, 0, 1, 1,   // x = 1 face: (0, 1, 2), (0, 2, 3); y = 1 face: (1, 4, 5), (1, 5, 2)
         1, 2, 4, 5,
         2, 3, 5, 2;
  const SurfaceIndex index(m);
  const Eigen::Vector3d expected = -Eigen::Vector3d(1, 1, 0).normalized();
  for (const Eigen::Vector3d q : {Eigen::Vector3d(1.2, 1.1, 0.5), Eigen::Vector3d(1.1, 1.2, 0.5),
                                  Eigen::Vector3d(1, 1, 0.5)}) {
    const SurfacePoint sp = index.nearest(q);
    EXPECT_LT((sp.point - Eigen::Vector3d(1, 1, 0.5)).norm(), 1e-12);
    EXPECT_LT((sp.normal - expected).norm(), 1e-12) << sp.normal.transpose();
  }
  // Inside a face: that face's normal.
  EXPECT_LT((index.nearest(Eigen::Vector3d(1.3, 0.5, 0.5)).normal - Eigen::Vector3d(-1, 0, 0)).norm(), 1e-12);
}

// ---- assignment --------------------------------------------------------------------------

TEST(Assignment, EqualsBruteForceOverPermutations) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int rows = 3; rows <= 5; ++rows)
    for (int cols = 3; cols <= 5; ++cols)
      for (int trial = 0; trial < 60; ++trial) {
        Eigen::MatrixXd cost(rows, cols);
        for (int i = 0; i < rows; ++i)
          for (int j = 0; j < cols; ++j) cost(i, j) = trial % 3 == 0 ? std::floor(4 * u(rng)) : u(rng);
        Eigen::VectorXi a(rows);
        const double total = min_cost_assignment(cost, a);
        // Brute force: every injective map of the smaller side into the larger.
        const int n = std::min(rows, cols), m = std::max(rows, cols);
        std::vector<int> perm(static_cast<std::size_t>(m));
        std::iota(perm.begin(), perm.end(), 0);
        double best = std::numeric_limits<double>::infinity();
        do {
          double s = 0;
          for (int i = 0; i < n; ++i) s += rows <= cols ? cost(i, perm[static_cast<std::size_t>(i)]) : cost(perm[static_cast<std::size_t>(i)], i);
          best = std::min(best, s);
        } while (std::next_permutation(perm.begin(), perm.end()));
        ASSERT_NEAR(total, best, 1e-12) << rows << " x " << cols;
        // The reported assignment is injective and costs what it says.
        double check = 0;
        std::vector<int> seen(static_cast<std::size_t>(cols), 0);
        int assigned = 0;
        for (int i = 0; i < rows; ++i) {
          if (a[i] < 0) continue;
          ++assigned;
          ASSERT_LT(a[i], cols);
          ASSERT_EQ(seen[static_cast<std::size_t>(a[i])]++, 0);
          check += cost(i, a[i]);
        }
        EXPECT_EQ(assigned, n);
        EXPECT_NEAR(check, total, 1e-12);
      }
}

TEST(Assignment, RejectsBadInput) {
  Eigen::VectorXi a(2);
  EXPECT_THROW(min_cost_assignment(Eigen::MatrixXd::Constant(2, 2, std::nan("")), a), std::invalid_argument);
  EXPECT_THROW(min_cost_assignment(Eigen::MatrixXd::Zero(3, 2), a), std::invalid_argument);
  EXPECT_THROW(min_cost_assignment(Eigen::MatrixXd::Zero(2, kMaxAssignment + 1), a), std::invalid_argument);
}

// ---- session -----------------------------------------------------------------------------

class AssistTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    obj_ = new GraspObject(screwdriver());
    target_ = new Eigen::Matrix3Xd(optimal_grasp(*obj_, GraspType::Power));
  }
  static void TearDownTestSuite() {
    delete obj_;
    delete target_;
  }
  static GraspObject* obj_;
  static Eigen::Matrix3Xd* target_;
};
GraspObject* AssistTest::obj_ = nullptr;
Eigen::Matrix3Xd* AssistTest::target_ = nullptr;

TEST_F(AssistTest, TargetItselfHasValueOne) {
  AssistSession s(obj_->mesh, *target_);
  const AssistFrame& f = s.update(*target_, forces_at(3, 1.0), nullptr, 0.25);
  EXPECT_TRUE(f.error.empty()) << f.error;
  EXPECT_TRUE(f.force_closure);
  EXPECT_TRUE(f.reason.empty()) << f.reason;
  EXPECT_EQ(f.contacts, 3);
  EXPECT_DOUBLE_EQ(f.t, 0.25);
  EXPECT_NEAR(f.value, 1.0, 1e-12);
  EXPECT_NEAR(f.placement_value, 1.0, 1e-12);
  EXPECT_NEAR(f.quality, s.target_quality(), 1e-12);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(f.suggestions[static_cast<std::size_t>(i)].target_index, i);
    EXPECT_LT(f.suggestions[static_cast<std::size_t>(i)].displacement.norm(), 1e-12);
  }
  // Forces scale epsilon: all at 0.5 N halves it; placement is unchanged.
  const AssistFrame& h = s.update(*target_, forces_at(3, 0.5));
  EXPECT_NEAR(h.epsilon, 0.5 * s.target_quality(), 1e-9 * s.target_quality());
  EXPECT_NEAR(h.placement_value, 1.0, 1e-12);
  EXPECT_NEAR(h.value, 0.5, 1e-9);
  // Fingers on the weakest facet are told to squeeze back to f_max: + 0.5 N.
  int squeezing = 0;
  for (const auto& sg : h.suggestions) {
    if (sg.force_change > 0) {
      ++squeezing;
      EXPECT_NEAR(sg.force_change, 0.5, 1e-12);
      EXPECT_GT(sg.force_gain, 0);
    }
  }
  EXPECT_GE(squeezing, 1);
}

TEST_F(AssistTest, MeasuredForcesAgainstEvaluateContacts) {
  // The measured quality is exactly evaluate_contacts on the projected contacts.
  AssistSession s(obj_->mesh, *target_);
  Eigen::MatrixXd F(1, 3);
  F << 1.0, 0.5, 2.0;
  const AssistFrame& f = s.update(*target_, F);
  Contacts c;
  c.positions = s.target_points();
  c.normals = s.target_normals();
  c.mu = Eigen::VectorXd::Constant(1, 0.5);
  c.normal_forces = F.row(0).transpose();
  GraspWorkspace ws;
  const ContactQuality q = evaluate_contacts(c, s.wrench_options(), ws);
  EXPECT_EQ(f.force_closure, q.quality.force_closure);
  EXPECT_NEAR(f.epsilon, q.quality.epsilon, 1e-12);
  EXPECT_NEAR(f.precision, q.quality.precision, 1e-12);
  EXPECT_NE(f.epsilon, f.placement_epsilon);  // the forces matter (issue's example)
}

TEST_F(AssistTest, SlipFlaggedForForceOutsideCone) {
  AssistSession s(obj_->mesh, *target_);
  Eigen::MatrixXd F(3, 3);
  for (int i = 0; i < 3; ++i) F.col(i) = s.target_normals().col(i);
  const AssistFrame& ok = s.update(*target_, F);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(ok.slipping[static_cast<std::size_t>(i)]);
  // Finger 1: tangential 0.8 N against 1 N normal with mu 0.5: outside the cone.
  Eigen::Vector3d t = s.target_normals().col(1).unitOrthogonal();
  F.col(1) = s.target_normals().col(1) + 0.8 * t;
  const AssistFrame& slip = s.update(*target_, F);
  EXPECT_FALSE(slip.slipping[0]);
  EXPECT_TRUE(slip.slipping[1]);
  EXPECT_FALSE(slip.slipping[2]);
  // The normal force that brings it back into the cone: 0.8 / 0.5 - 1 = 0.6 N.
  EXPECT_NEAR(slip.suggestions[1].force_change, 0.6, 1e-9);
  // Inside the cone (0.4 N): no slip.
  F.col(1) = s.target_normals().col(1) + 0.4 * t;
  EXPECT_FALSE(s.update(*target_, F).slipping[1]);
  // Pulling: slip, and it contributes nothing.
  F.col(1) = -s.target_normals().col(1);
  const AssistFrame& pull = s.update(*target_, F);
  EXPECT_TRUE(pull.slipping[1]);
  EXPECT_FALSE(pull.force_closure);
  EXPECT_EQ(pull.normal_forces[1], 0.0);
}

TEST_F(AssistTest, OffSurfaceFingertipIsRejectedWithItsDistance) {
  AssistOptions o;
  o.contact_tolerance = 0.003;
  AssistSession s(obj_->mesh, *target_, o);
  Eigen::Matrix3Xd p = *target_;
  const Eigen::Vector3d out = -s.target_normals().col(2);  // outward
  p.col(2) += 0.01 * out;
  const AssistFrame& f = s.update(p, forces_at(3, 1.0));
  EXPECT_TRUE(f.error.empty());
  EXPECT_NEAR(f.distance[2], 0.01, 1e-6);
  EXPECT_FALSE(f.in_contact[2]);
  EXPECT_TRUE(f.in_contact[0] && f.in_contact[1]);
  EXPECT_EQ(f.contacts, 2);
  EXPECT_FALSE(f.force_closure);
  EXPECT_NE(f.reason.find("2 fingers in contact"), std::string::npos) << f.reason;
  EXPECT_EQ(f.suggestions[2].target_index, 2);  // still told where to go
  EXPECT_NEAR(f.suggestions[2].displacement.norm(), 0.0, 1e-9);
  // Just inside the tolerance: in contact again.
  p.col(2) = (*target_).col(2) + 0.0025 * out;
  EXPECT_EQ(s.update(p, forces_at(3, 1.0)).contacts, 3);
}

TEST_F(AssistTest, WorldFrameWithPoseEqualsObjectFrame) {
  AssistOptions o;
  o.frame_origin = Eigen::Vector3d(0.01, -0.02, 0.03);
  AssistSession s(obj_->mesh, *target_, o);
  std::mt19937_64 rng(2);
  Eigen::Matrix3Xd p = *target_;
  for (int i = 0; i < 3; ++i) p.col(i) = walk(s.surface(), p.col(i), 0.01, rng);
  Eigen::MatrixXd F(3, 3);
  for (int i = 0; i < 3; ++i) F.col(i) = 1.2 * s.surface().nearest(p.col(i)).normal + 0.1 * Eigen::Vector3d::UnitX();
  const AssistFrame a = s.update(p, F);
  AssistPose pose;
  pose.position = Eigen::Vector3d(0.4, -0.1, 0.9);
  const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  pose.quaternion = Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()) * 2.0;  // not unit: normalised
  const Eigen::Matrix3d R = q.toRotationMatrix();
  Eigen::Matrix3Xd pw(3, 3);
  Eigen::MatrixXd Fw(3, 3);
  for (int i = 0; i < 3; ++i) {
    pw.col(i) = R * (p.col(i) + o.frame_origin) + pose.position;
    Fw.col(i) = R * F.col(i);
  }
  auto same = [&](const AssistFrame& b) {
    ASSERT_TRUE(b.error.empty()) << b.error;
    EXPECT_EQ(a.force_closure, b.force_closure);
    EXPECT_NEAR(a.epsilon, b.epsilon, 1e-9 * s.target_quality());
    EXPECT_NEAR(a.placement_epsilon, b.placement_epsilon, 1e-9 * s.target_quality());
    EXPECT_LT((a.points - b.points).norm(), 1e-9);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(a.suggestions[static_cast<std::size_t>(i)].target_index, b.suggestions[static_cast<std::size_t>(i)].target_index);
      EXPECT_LT((a.suggestions[static_cast<std::size_t>(i)].displacement - b.suggestions[static_cast<std::size_t>(i)].displacement).norm(), 1e-9);
      EXPECT_LT((a.suggestions[static_cast<std::size_t>(i)].direction - b.suggestions[static_cast<std::size_t>(i)].direction).norm(), 1e-6);
      EXPECT_EQ(a.slipping[static_cast<std::size_t>(i)], b.slipping[static_cast<std::size_t>(i)]);
    }
  };
  same(s.update(pw, Fw, &pose));  // per frame
  s.set_pose(&pose);              // set once
  same(s.update(pw, Fw));
  s.set_pose(nullptr);
  same(s.update(p, F));
}

TEST_F(AssistTest, BadFramesGiveAnErrorAndTheSessionGoesOn) {
  AssistSession s(obj_->mesh, *target_);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto expect_error = [&](const AssistFrame& f, const char* word) {
    EXPECT_NE(f.error.find(word), std::string::npos) << f.error;
    EXPECT_FALSE(f.force_closure);
    EXPECT_EQ(f.value, 0.0);
  };
  expect_error(s.update(Eigen::MatrixXd::Zero(3, 2), forces_at(2, 1.0)), "points: expected 3 x 3");
  expect_error(s.update(*target_, forces_at(2, 1.0)), "forces");
  expect_error(s.update(*target_, Eigen::MatrixXd::Ones(2, 3)), "forces");
  Eigen::Matrix3Xd p = *target_;
  p(1, 1) = nan;
  expect_error(s.update(p, forces_at(3, 1.0)), "finger 1");
  Eigen::MatrixXd F = forces_at(3, 1.0);
  F(0, 2) = -0.1;
  expect_error(s.update(*target_, F), "forces: expected normal forces >= 0");
  F(0, 2) = nan;
  expect_error(s.update(*target_, F), "NaN");
  AssistPose bad;
  bad.quaternion.setZero();
  expect_error(s.update(*target_, forces_at(3, 1.0), &bad), "pose");
  EXPECT_THROW(s.set_pose(&bad), std::invalid_argument);
  // Too few fingers in contact: not an error, a reason.
  Eigen::Matrix3Xd far = *target_;
  far.col(0) *= 10;
  far.col(1) *= 10;
  const AssistFrame& few = s.update(far, forces_at(3, 1.0));
  EXPECT_TRUE(few.error.empty());
  EXPECT_FALSE(few.force_closure);
  EXPECT_NE(few.reason.find("1 finger in contact, force closure needs at least 3"), std::string::npos) << few.reason;
  // And the session goes on.
  const AssistFrame& good = s.update(*target_, forces_at(3, 1.0));
  EXPECT_TRUE(good.error.empty());
  EXPECT_NEAR(good.value, 1.0, 1e-12);
}

TEST_F(AssistTest, BadSessionArgumentsThrow) {
  AssistOptions o;
  o.mu = -1;
  EXPECT_THROW(AssistSession(obj_->mesh, *target_, o), std::invalid_argument);
  Eigen::Matrix3Xd off = *target_ * 3.0;
  EXPECT_THROW(AssistSession(obj_->mesh, off), std::invalid_argument);
  Eigen::Matrix3Xd two = target_->leftCols(2);
  EXPECT_THROW(AssistSession(obj_->mesh, two), std::invalid_argument);  // not force closure
}

TEST_F(AssistTest, NoAllocationPerFrameAfterWarmUp) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  AssistOptions o;
  o.fingers = 4;
  AssistSession s(obj_->mesh, *target_, o);
  std::mt19937_64 rng(4);
  // A sequence of frames: moving fingers, some off the surface, scalar and vector forces.
  std::vector<Eigen::Matrix3Xd> pts;
  std::vector<Eigen::MatrixXd> frc;
  for (int k = 0; k < 40; ++k) {
    Eigen::Matrix3Xd p(3, 4);
    for (int i = 0; i < 4; ++i) p.col(i) = walk(s.surface(), target_->col(i % 3), 0.002 * (k % 7) + 0.004 * i, rng);
    if (k % 5 == 3) p.col(3) *= 2.0;  // finger 3 leaves the surface
    pts.push_back(p);
    Eigen::MatrixXd F = k % 2 ? Eigen::MatrixXd(forces_at(4, 0.3 + 0.1 * (k % 4))) : Eigen::MatrixXd(3, 4);
    if (!(k % 2))
      for (int i = 0; i < 4; ++i) F.col(i) = s.surface().nearest(p.col(i)).normal + 0.2 * Eigen::Vector3d::UnitZ();
    frc.push_back(F);
  }
  for (int r = 0; r < 2; ++r)  // warm-up
    for (std::size_t k = 0; k < pts.size(); ++k) s.update(pts[k], frc[k]);
  const long before = g_allocations.load();
  int fc = 0;
  for (int r = 0; r < 3; ++r)
    for (std::size_t k = 0; k < pts.size(); ++k) fc += s.update(pts[k], frc[k]).force_closure;
  EXPECT_EQ(g_allocations.load() - before, 0) << "allocations in 120 frames after warm-up";
  EXPECT_GT(fc, 0);
}

// ---- directions and convergence ------------------------------------------------------------

struct Case {
  const char* name;
  bool ycb;
  GraspType type;
};

class AssistConvergence : public ::testing::TestWithParam<Case> {};

TEST_P(AssistConvergence, DisplacementsReachTheTargetAndDirectionsNeverLowerQuality) {
  const Case c = GetParam();
  const GraspObject obj = c.ycb ? ycb_screwdriver() : screwdriver();
  const Eigen::Matrix3Xd target = optimal_grasp(obj, c.type);
  AssistOptions o;
  o.grasp = c.type == GraspType::Power ? QualityType::Power : QualityType::Precision;
  AssistSession s(obj.mesh, target, o);
  const double tq = s.target_quality();
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> len(0.01, 0.03);
  int checked_steps = 0;
  for (int start = 0; start < 4; ++start) {
    // Each contact moved 1-3 cm along the surface; fingers in shuffled order.
    Eigen::Matrix3Xd p(3, 3);
    std::vector<int> order{0, 1, 2};
    std::shuffle(order.begin(), order.end(), rng);
    for (int i = 0; i < 3; ++i) p.col(i) = walk(s.surface(), target.col(order[static_cast<std::size_t>(i)]), len(rng), rng);
    for (int iter = 0; iter < 40; ++iter) {
      const AssistFrame f = s.update(p, forces_at(3, 1.0));
      ASSERT_TRUE(f.error.empty()) << f.error;
      // A step along each direction never lowers the placement quality, and the session's
      // re-evaluation is what a fresh frame gives.
      if (f.placement_force_closure) {
        for (int i = 0; i < 3; ++i) {
          const FingerSuggestion& sg = f.suggestions[static_cast<std::size_t>(i)];
          if (sg.direction.isZero()) continue;
          EXPECT_NEAR(sg.direction.norm(), 1.0, 1e-12);
          EXPECT_NEAR(sg.direction.dot(f.normals.col(i)), 0.0, 1e-9);  // tangent
          EXPECT_GT(sg.predicted_gain, 0);
          Eigen::Matrix3Xd q = f.points;
          q.col(i) = s.surface().nearest(f.points.col(i) + sg.step * sg.direction).point;
          const AssistFrame g = s.update(q, forces_at(3, 1.0));
          const double gain = c.type == GraspType::Power ? g.placement_quality - f.placement_quality
                                                         : f.placement_quality - g.placement_quality;
          EXPECT_TRUE(g.placement_force_closure);
          EXPECT_GT(gain, 0);
          EXPECT_NEAR(gain, sg.checked_gain, 1e-9 * tq);
          ++checked_steps;
        }
      }
      // Move each finger a third of the way towards its target, onto the surface.
      for (int i = 0; i < 3; ++i)
        p.col(i) = s.surface().nearest(f.points.col(i) + f.suggestions[static_cast<std::size_t>(i)].displacement / 3.0).point;
    }
    const AssistFrame& end = s.update(p, forces_at(3, 1.0));
    EXPECT_TRUE(end.force_closure) << c.name << " start " << start;
    EXPECT_NEAR(end.quality, tq, 0.01 * tq) << c.name << " start " << start;
    EXPECT_NEAR(end.value, 1.0, 0.01);
  }
  EXPECT_GT(checked_steps, 0);
}

INSTANTIATE_TEST_SUITE_P(Objects, AssistConvergence,
                         ::testing::Values(Case{"screwdriver power", false, GraspType::Power},
                                           Case{"screwdriver precision", false, GraspType::Precision},
                                           Case{"ycb power", true, GraspType::Power},
                                           Case{"ycb precision", true, GraspType::Precision}),
                         [](const auto& info) {
                           std::string n = info.param.name;
                           std::replace(n.begin(), n.end(), ' ', '_');
                           return n;
                         });

TEST_F(AssistTest, PredictedGainIsFirstOrderAccurate) {
  // With small steps on flat faces, the facet derivative predicts the re-evaluated gain.
  AssistOptions o;
  o.step = 2e-5;
  AssistSession s(obj_->mesh, *target_, o);
  std::mt19937_64 rng(23);
  std::vector<double> rel;
  for (int trial = 0; trial < 30; ++trial) {
    Eigen::Matrix3Xd p(3, 3);
    for (int i = 0; i < 3; ++i) p.col(i) = walk(s.surface(), target_->col(i), 0.004 + 0.01 * (trial % 3), rng);
    const AssistFrame& f = s.update(p, forces_at(3, 1.0));
    for (const auto& sg : f.suggestions)
      if (sg.step == o.step && sg.predicted_gain > 0) rel.push_back(std::abs(sg.checked_gain / sg.predicted_gain - 1));
  }
  ASSERT_GE(rel.size(), 20u);
  std::sort(rel.begin(), rel.end());
  EXPECT_LT(rel[rel.size() / 2], 0.05) << "median relative error of the predicted gain";
}
