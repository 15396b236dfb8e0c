// Tangent basis, friction cones, primitive wrenches, Minkowski sums, GraspProblem checks.
#include <gtest/gtest.h>

#include "grasp_tool/wrench_space.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <stdexcept>

using namespace grasp_tool;

TEST(TangentBasis, ConventionAndOrthonormality) {
  // n = z: the smallest |n.e| is a tie between x and y -> x (lowest index): t1 = x, t2 = z x x = y.
  Eigen::Vector3d t1, t2;
  tangent_basis(Eigen::Vector3d::UnitZ(), t1, t2);
  EXPECT_TRUE(t1.isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(t2.isApprox(Eigen::Vector3d::UnitY()));
  // n = (0.6, 0.8, 0): the smallest |n.e| is z -> t1 = z, t2 = n x z = (0.8, -0.6, 0).
  const Eigen::Vector3d n(0.6, 0.8, 0.0);
  tangent_basis(n, t1, t2);
  EXPECT_TRUE(t1.isApprox(Eigen::Vector3d::UnitZ()));
  EXPECT_TRUE(t2.isApprox(Eigen::Vector3d(0.8, -0.6, 0.0)));
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Vector3d r = Eigen::Vector3d::Random().normalized();
    tangent_basis(r, t1, t2);
    EXPECT_NEAR(t1.norm(), 1.0, 1e-12);
    EXPECT_NEAR(t2.norm(), 1.0, 1e-12);
    EXPECT_NEAR(t1.dot(r), 0.0, 1e-12);
    EXPECT_NEAR(t2.dot(r), 0.0, 1e-12);
    EXPECT_NEAR(r.cross(t1).dot(t2), 1.0, 1e-12);  // right-handed (n, t1, t2)
  }
}

TEST(FrictionCone, EdgesOnTheConeSurface) {
  const Eigen::Vector3d n = Eigen::Vector3d(1, 2, 2).normalized();
  const double mu = 0.4;
  const Eigen::Matrix3Xd e = friction_cone_edges(n, mu, 8);
  ASSERT_EQ(e.cols(), 8);
  Eigen::Vector3d t1, t2;
  tangent_basis(n, t1, t2);
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR(e.col(j).dot(n), 1.0, 1e-12);                      // unit normal component
    EXPECT_NEAR((e.col(j) - n).norm(), mu, 1e-12);                 // tangential part = mu
    const double theta = 2 * 3.14159265358979323846 * j / 8;
    EXPECT_NEAR((e.col(j) - n).dot(t1), mu * std::cos(theta), 1e-12);
    EXPECT_NEAR((e.col(j) - n).dot(t2), mu * std::sin(theta), 1e-12);
  }
  EXPECT_THROW(friction_cone_edges(n, mu, 2), std::invalid_argument);
  EXPECT_THROW(friction_cone_edges(n, -0.1, 8), std::invalid_argument);
}

TEST(PrimitiveWrenches, MatchTheFormula) {
  Eigen::Matrix3Xd p(3, 2), n(3, 2);
  p << 0.1, -0.1, 0.0, 0.02, 0.03, 0.0;
  n << -1, 1, 0, 0, 0, 0;
  const Eigen::Vector3d c(0.0, 0.01, 0.0);
  Eigen::VectorXd mu(2), F(2);
  mu << 0.5, 0.2;
  F << 2.0, 3.0;
  WrenchMatrix w;
  primitive_wrenches(p, n, mu, F, 5, 0.2, c, w);
  ASSERT_EQ(w.cols(), 10);
  for (int i = 0; i < 2; ++i) {
    const Eigen::Matrix3Xd e = friction_cone_edges(n.col(i), mu[i], 5);
    for (int j = 0; j < 5; ++j) {
      const Eigen::Vector3d f = F[i] * e.col(j);
      EXPECT_TRUE(w.col(i * 5 + j).head<3>().isApprox(f));
      EXPECT_TRUE(w.col(i * 5 + j).tail<3>().isApprox((p.col(i) - c).cross(f) / 0.2));
    }
  }
  Eigen::Matrix3Xd bad = n;
  bad(0, 0) = -0.9;  // not unit
  EXPECT_THROW(primitive_wrenches(p, bad, mu, F, 5, 0.2, c, w), std::invalid_argument);
  EXPECT_THROW(primitive_wrenches(p, n, Eigen::VectorXd::Constant(3, 0.5), F, 5, 0.2, c, w),
               std::invalid_argument);
  EXPECT_THROW(primitive_wrenches(p, n, mu, F, 5, 0.0, c, w), std::invalid_argument);
}

TEST(MinkowskiSum, EachContactAddsNothingOrOneEdgeContactZeroFastest) {
  WrenchMatrix prim(6, 6);  // n = 2 contacts, m = 3 edges: (m + 1)^n = 16 sums
  prim.setRandom();
  WrenchMatrix sum;
  minkowski_sum_wrenches(prim, 2, sum);
  ASSERT_EQ(sum.cols(), 16);
  // k = 0: the contact adds nothing (its zero force); k = j + 1: its edge wrench j.
  auto part = [&](int contact, int k) -> Wrench {
    return k == 0 ? Wrench::Zero() : Wrench(prim.col(3 * contact + k - 1));
  };
  for (int k0 = 0; k0 < 4; ++k0)
    for (int k1 = 0; k1 < 4; ++k1)
      EXPECT_TRUE((sum.col(k0 + 4 * k1) - part(0, k0) - part(1, k1)).isZero(1e-15))
          << k0 << " " << k1;
  EXPECT_TRUE(sum.col(0).isZero(0.0));  // the origin is a point of the L-infinity set
  WrenchMatrix big(6, 8 * 7);  // (8 + 1)^7 > 2^20
  big.setOnes();
  EXPECT_THROW(minkowski_sum_wrenches(big, 7, sum), std::invalid_argument);
}

TEST(GraspProblem, PrecomputesSampleWrenchesAndChecksArguments) {
  Eigen::Matrix3Xd p(3, 2), n(3, 2);
  p << 1, 0, 0, 1, 0, 0;
  n << -1, 0, 0, -1, 0, 0;
  WrenchSpaceOptions o;
  o.torque_scale = 0.5;
  o.f_max = 2.0;
  const GraspProblem problem(p, n, 0.3, o);
  WrenchMatrix w;
  primitive_wrenches(p, n, Eigen::VectorXd::Constant(1, 0.3), Eigen::VectorXd::Constant(2, 2.0), 8,
                     0.5, Eigen::Vector3d::Zero(), w);
  EXPECT_TRUE(problem.sample_wrenches().isApprox(w));
  WrenchSpaceOptions no_rho;
  EXPECT_THROW(GraspProblem(p, n, 0.3, no_rho), std::invalid_argument);
  EXPECT_THROW(GraspProblem(p, n, -0.3, o), std::invalid_argument);
  Eigen::Matrix3Xd zero = n;
  zero.col(1).setZero();
  EXPECT_THROW(GraspProblem(p, zero, 0.3, o), std::invalid_argument);
  try {
    GraspProblem(p, zero, 0.3, o);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("normals"), std::string::npos) << e.what();
  }
}

TEST(GravityWrench, ForceAndTorque) {
  const Wrench w = gravity_wrench(2.0, Eigen::Vector3d(0, 0, -9.81), Eigen::Vector3d(0.1, 0, 0),
                                  Eigen::Vector3d::Zero(), 0.1);
  EXPECT_TRUE(w.head<3>().isApprox(Eigen::Vector3d(0, 0, -19.62)));
  // (0.1, 0, 0) x (0, 0, -19.62) / 0.1 = (0, 19.62, 0)
  EXPECT_TRUE(w.tail<3>().isApprox(Eigen::Vector3d(0, 19.62, 0)));
}
