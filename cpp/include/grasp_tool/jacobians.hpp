#pragma once
/// @file jacobians.hpp
/// Grasp matrix, hand Jacobians, the hand-object Jacobian H = G J_h^{-T} and the wrench and
/// velocity ellipsoids of docs/conventions.md.
///
/// Units: positions in metres; G maps contact forces (N) to wrenches [N; N m / rho], so its
/// torque rows are divided by the torque scale rho (m) and every entry is dimensionless.

#include "grasp_tool/export.hpp"

#include <Eigen/Core>

#include <vector>

namespace grasp_tool {

/// Grasp matrix G (6 x 3n): block i is `[ I_3 ; [p_i - c]_x / rho ]`, so that the object
/// wrench of contact forces f (3n, stacked per contact) is `G f`.
/// @param positions     3 x n contact positions (m, object frame), n >= 1.
/// @param center        torque reference c (m).
/// @param torque_scale  rho > 0 (m).
/// @throws std::invalid_argument for n == 0, rho <= 0 or NaN.
GRASP_TOOL_API Eigen::MatrixXd grasp_matrix(const Eigen::Ref<const Eigen::Matrix3Xd>& positions,
                                            const Eigen::Vector3d& center, double torque_scale);

/// Hand Jacobian of point fingers: J_h = I (3n x 3n).
GRASP_TOOL_API Eigen::MatrixXd point_finger_jacobian(int num_contacts);

/// Jacobian (3 x q) of the fingertip position of a serial chain of q revolute joints:
/// column k = axis_k x (contact - joint_k), the velocity of the contact point per unit
/// joint rate (m/rad). All quantities in the object frame.
/// @param joint_axes       3 x q unit joint axes.
/// @param joint_positions  3 x q points on the joint axes (m).
/// @param contact          fingertip contact point (m).
/// @throws std::invalid_argument for q == 0, mismatched sizes, non-unit axes or NaN.
GRASP_TOOL_API Eigen::Matrix3Xd revolute_finger_jacobian(
    const Eigen::Ref<const Eigen::Matrix3Xd>& joint_axes,
    const Eigen::Ref<const Eigen::Matrix3Xd>& joint_positions, const Eigen::Vector3d& contact);

/// Hand Jacobian J_h (3n x sum q_i): block-diagonal of the per-finger Jacobians (3 x q_i),
/// finger i holding contact i.
GRASP_TOOL_API Eigen::MatrixXd hand_jacobian(const std::vector<Eigen::Matrix3Xd>& finger_jacobians);

/// Hand-object Jacobian H = G J_h^{-T} (6 x q), with the Moore-Penrose pseudo-inverse of
/// J_h^T when J_h is not square (or singular): joint torques tau map to the object wrench
/// H tau.
/// @param G    6 x 3n grasp matrix.
/// @param J_h  3n x q hand Jacobian.
/// @throws std::invalid_argument when the row count of J_h is not the column count of G.
GRASP_TOOL_API Eigen::MatrixXd hand_object_jacobian(const Eigen::Ref<const Eigen::MatrixXd>& G,
                                                    const Eigen::Ref<const Eigen::MatrixXd>& J_h);

/// Wrench and velocity ellipsoids of H (6 x q) for joint effort `|tau|^2 <= P`.
struct Ellipsoids {
  /// The r = min(6, q) singular values of H, descending.
  Eigen::VectorXd singular_values;
  /// 6 x r left singular vectors: the common axis directions of both ellipsoids.
  Eigen::MatrixXd axes;
  /// Wrench ellipsoid semi-axes sqrt(P) sigma_i.
  Eigen::VectorXd wrench_semi_axes;
  /// Velocity ellipsoid semi-axes sqrt(P) / sigma_i (+inf where sigma_i == 0).
  Eigen::VectorXd velocity_semi_axes;
  /// Numerical rank of H (singular values above 1e-12 * the largest).
  int rank = 0;
  /// Smallest singular value sigma_min over all 6 wrench directions (0 when q < 6).
  double min_singular_value = 0.0;
  /// Volume of the 6-D wrench ellipsoid: (pi^3 / 6) prod_i sqrt(P) sigma_i (0 when rank < 6).
  double wrench_volume = 0.0;
  /// Isotropy index sigma_min / sigma_max in [0, 1] (0 when rank < 6).
  double isotropy = 0.0;
};

/// Ellipsoids of H by its SVD.
/// @param H      6 x q hand-object Jacobian (or G for point fingers).
/// @param power  P > 0, the joint effort bound |tau|^2 <= P.
/// @throws std::invalid_argument when H does not have 6 rows, is empty, has NaN, or P <= 0.
GRASP_TOOL_API Ellipsoids ellipsoids(const Eigen::Ref<const Eigen::MatrixXd>& H,
                                     double power = 1.0);

}  // namespace grasp_tool
