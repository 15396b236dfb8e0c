// Grasp matrix, hand Jacobians and ellipsoids against hand-derived cases.
#include <gtest/gtest.h>

#include "grasp_tool/jacobians.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <stdexcept>

using namespace grasp_tool;

TEST(GraspMatrix, BlocksAreIdentityAndScaledCross) {
  Eigen::Matrix3Xd p(3, 2);
  p << 1, 0, 2, 0, 3, -1;
  const Eigen::Vector3d c(0.5, 0.5, 0.5);
  const double rho = 2.0;
  const Eigen::MatrixXd G = grasp_matrix(p, c, rho);
  ASSERT_EQ(G.rows(), 6);
  ASSERT_EQ(G.cols(), 6);
  // G f must equal [f; (p - c) x f / rho] for any force f on each contact.
  const Eigen::Vector3d f(0.3, -1.2, 2.0);
  for (int i = 0; i < 2; ++i) {
    Eigen::VectorXd fs = Eigen::VectorXd::Zero(6);
    fs.segment<3>(3 * i) = f;
    const Eigen::VectorXd w = G * fs;
    EXPECT_TRUE(w.head<3>().isApprox(f));
    EXPECT_TRUE(w.tail<3>().isApprox((p.col(i) - c).cross(f) / rho));
  }
}

TEST(GraspMatrix, BadArguments) {
  EXPECT_THROW(grasp_matrix(Eigen::Matrix3Xd(3, 0), Eigen::Vector3d::Zero(), 1.0), std::invalid_argument);
  EXPECT_THROW(grasp_matrix(Eigen::Matrix3Xd::Ones(3, 2), Eigen::Vector3d::Zero(), 0.0), std::invalid_argument);
  Eigen::Matrix3Xd p = Eigen::Matrix3Xd::Ones(3, 2);
  p(1, 1) = std::nan("");
  EXPECT_THROW(grasp_matrix(p, Eigen::Vector3d::Zero(), 1.0), std::invalid_argument);
}

TEST(HandJacobian, RevoluteFingerVelocity) {
  // One joint about z at the origin, contact at (1, 0, 0): the tip moves along +y at 1 m/rad.
  Eigen::Matrix3Xd axes(3, 2), pos(3, 2);
  axes << 0, 0, 0, 0, 1, 1;
  pos << 0, 1, 0, 0, 0, 0;
  const Eigen::Matrix3Xd J = revolute_finger_jacobian(axes, pos, Eigen::Vector3d(2, 0, 0));
  EXPECT_TRUE(J.col(0).isApprox(Eigen::Vector3d(0, 2, 0)));  // lever arm 2
  EXPECT_TRUE(J.col(1).isApprox(Eigen::Vector3d(0, 1, 0)));  // lever arm 1
  const Eigen::MatrixXd Jh = hand_jacobian({J, J});
  EXPECT_EQ(Jh.rows(), 6);
  EXPECT_EQ(Jh.cols(), 4);
  EXPECT_EQ(Jh.block(0, 2, 3, 2).norm(), 0.0);
  EXPECT_TRUE(Jh.block(3, 2, 3, 2).isApprox(J));
}

TEST(HandObjectJacobian, PointFingersGiveG) {
  Eigen::Matrix3Xd p(3, 3);
  p << 1, -1, 0, 0, 0, 1, 0.2, 0.1, -0.3;
  const Eigen::MatrixXd G = grasp_matrix(p, Eigen::Vector3d::Zero(), 1.5);
  const Eigen::MatrixXd H = hand_object_jacobian(G, point_finger_jacobian(3));
  EXPECT_TRUE(H.isApprox(G, 1e-12));
  // A non-square J_h: H = G pinv(J_h^T); check the defining property H J_h^T = G P where
  // P = pinv(J_h^T) J_h^T is the projector onto the row space of J_h^T.
  Eigen::MatrixXd Jh = Eigen::MatrixXd::Random(9, 5);
  const Eigen::MatrixXd H2 = hand_object_jacobian(G, Jh);
  ASSERT_EQ(H2.cols(), 5);
  // tau = J_h^T f for f in the range of J_h gives back w = G f.
  const Eigen::VectorXd f = Jh * Eigen::VectorXd::Random(5);
  EXPECT_TRUE((H2 * (Jh.transpose() * f)).isApprox(G * f, 1e-9));
  EXPECT_THROW(hand_object_jacobian(G, Eigen::MatrixXd::Identity(6, 6)), std::invalid_argument);
}

TEST(Ellipsoids, DiagonalCase) {
  // H = diag(6, 5, 4, 3, 2, 1): singular values are the diagonal, axes the unit vectors.
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(6, 6);
  for (int k = 0; k < 6; ++k) H(k, k) = 6 - k;
  const Ellipsoids e = ellipsoids(H, 4.0);
  ASSERT_EQ(e.rank, 6);
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR(e.singular_values[k], 6 - k, 1e-12);
    EXPECT_NEAR(e.wrench_semi_axes[k], 2.0 * (6 - k), 1e-12);
    EXPECT_NEAR(e.velocity_semi_axes[k], 2.0 / (6 - k), 1e-12);
    EXPECT_NEAR(std::abs(e.axes(k, k)), 1.0, 1e-12);
  }
  EXPECT_NEAR(e.min_singular_value, 1.0, 1e-12);
  EXPECT_NEAR(e.isotropy, 1.0 / 6.0, 1e-12);
  const double pi = 3.14159265358979323846;
  EXPECT_NEAR(e.wrench_volume, pi * pi * pi / 6.0 * 720.0 * 64.0, 1e-6);
}

TEST(Ellipsoids, RankDeficient) {
  // Two point fingers: G is 6 x 6 but the pair cannot resist torque about its axis.
  Eigen::Matrix3Xd p(3, 2);
  p << 1, -1, 0, 0, 0, 0;
  const Ellipsoids e = ellipsoids(grasp_matrix(p, Eigen::Vector3d::Zero(), 1.0));
  EXPECT_EQ(e.rank, 5);
  EXPECT_EQ(e.isotropy, 0.0);
  EXPECT_EQ(e.wrench_volume, 0.0);
  EXPECT_NEAR(e.min_singular_value, 0.0, 1e-12);
  EXPECT_TRUE(std::isinf(e.velocity_semi_axes[5]) || e.velocity_semi_axes[5] > 1e10);
  EXPECT_THROW(ellipsoids(Eigen::MatrixXd::Zero(5, 3)), std::invalid_argument);
  EXPECT_THROW(ellipsoids(Eigen::MatrixXd::Identity(6, 6), -1.0), std::invalid_argument);
}
