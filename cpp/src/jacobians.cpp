// Grasp matrix, hand Jacobians and the wrench/velocity ellipsoids (docs/conventions.md).
#include "grasp_tool/jacobians.hpp"

#include "check.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <cmath>
#include <limits>

namespace grasp_tool {

namespace {
Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}
}  // namespace

Eigen::MatrixXd grasp_matrix(const Eigen::Ref<const Eigen::Matrix3Xd>& positions,
                             const Eigen::Vector3d& center, double torque_scale) {
  const Eigen::Index n = positions.cols();
  if (n == 0) detail::fail("positions", "at least one contact (3 x n, n >= 1)", "3 x 0");
  if (!positions.allFinite()) detail::fail("positions", "finite coordinates", "a NaN or Inf");
  if (!center.allFinite()) detail::fail("center", "finite coordinates", "a NaN or Inf");
  if (!(std::isfinite(torque_scale) && torque_scale > 0))
    detail::fail("torque_scale", "a finite value > 0", torque_scale);
  Eigen::MatrixXd G(6, 3 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    G.block<3, 3>(0, 3 * i).setIdentity();
    G.block<3, 3>(3, 3 * i) = cross_matrix((positions.col(i) - center) / torque_scale);
  }
  return G;
}

Eigen::MatrixXd point_finger_jacobian(int num_contacts) {
  if (num_contacts < 1) detail::fail("num_contacts", "an integer >= 1", num_contacts);
  return Eigen::MatrixXd::Identity(3 * num_contacts, 3 * num_contacts);
}

Eigen::Matrix3Xd revolute_finger_jacobian(const Eigen::Ref<const Eigen::Matrix3Xd>& joint_axes,
                                          const Eigen::Ref<const Eigen::Matrix3Xd>& joint_positions,
                                          const Eigen::Vector3d& contact) {
  const Eigen::Index q = joint_axes.cols();
  if (q == 0) detail::fail("joint_axes", "at least one joint (3 x q, q >= 1)", "3 x 0");
  if (joint_positions.cols() != q)
    detail::fail("joint_positions", "3 x " + std::to_string(q), "3 x " + std::to_string(joint_positions.cols()));
  if (!joint_axes.allFinite()) detail::fail("joint_axes", "finite values", "a NaN or Inf");
  if (!joint_positions.allFinite()) detail::fail("joint_positions", "finite values", "a NaN or Inf");
  if (!contact.allFinite()) detail::fail("contact", "finite values", "a NaN or Inf");
  Eigen::Matrix3Xd J(3, q);
  for (Eigen::Index k = 0; k < q; ++k) {
    const double len = joint_axes.col(k).norm();
    if (std::abs(len - 1.0) > 1e-6)
      detail::fail("joint_axes", "unit vectors", "length " + std::to_string(len) + " at column " + std::to_string(k));
    J.col(k) = joint_axes.col(k).cross(contact - joint_positions.col(k));
  }
  return J;
}

Eigen::MatrixXd hand_jacobian(const std::vector<Eigen::Matrix3Xd>& finger_jacobians) {
  if (finger_jacobians.empty()) detail::fail("finger_jacobians", "at least one finger", "none");
  Eigen::Index cols = 0;
  for (const auto& J : finger_jacobians) cols += J.cols();
  Eigen::MatrixXd Jh = Eigen::MatrixXd::Zero(3 * static_cast<Eigen::Index>(finger_jacobians.size()), cols);
  Eigen::Index c = 0;
  for (std::size_t i = 0; i < finger_jacobians.size(); ++i) {
    const auto& J = finger_jacobians[i];
    if (!J.allFinite()) detail::fail("finger_jacobians", "finite values", "a NaN or Inf in finger " + std::to_string(i));
    Jh.block(3 * static_cast<Eigen::Index>(i), c, 3, J.cols()) = J;
    c += J.cols();
  }
  return Jh;
}

Eigen::MatrixXd hand_object_jacobian(const Eigen::Ref<const Eigen::MatrixXd>& G,
                                     const Eigen::Ref<const Eigen::MatrixXd>& J_h) {
  if (G.rows() != 6) detail::fail("G", "6 rows", G.rows());
  if (J_h.rows() != G.cols())
    detail::fail("J_h", std::to_string(G.cols()) + " rows (the columns of G)", J_h.rows());
  if (J_h.cols() == 0) detail::fail("J_h", "at least one column", 0);
  if (!G.allFinite()) detail::fail("G", "finite values", "a NaN or Inf");
  if (!J_h.allFinite()) detail::fail("J_h", "finite values", "a NaN or Inf");
  // pinv(J_h^T) = pinv(J_h)^T; the SVD-based pseudo-inverse also covers square singular J_h.
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J_h.transpose(), Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& s = svd.singularValues();
  const double cutoff = s.size() ? s[0] * 1e-12 * std::max(J_h.rows(), J_h.cols()) : 0.0;
  Eigen::VectorXd inv = Eigen::VectorXd::Zero(s.size());
  for (Eigen::Index k = 0; k < s.size(); ++k)
    if (s[k] > cutoff) inv[k] = 1.0 / s[k];
  const Eigen::MatrixXd pinv = svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
  return G * pinv;
}

Ellipsoids ellipsoids(const Eigen::Ref<const Eigen::MatrixXd>& H, double power) {
  if (H.rows() != 6) detail::fail("H", "6 rows", H.rows());
  if (H.cols() == 0) detail::fail("H", "at least one column", 0);
  if (!H.allFinite()) detail::fail("H", "finite values", "a NaN or Inf");
  if (!(std::isfinite(power) && power > 0)) detail::fail("power", "a finite value > 0", power);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(H, Eigen::ComputeThinU);
  Ellipsoids e;
  e.singular_values = svd.singularValues();
  e.axes = svd.matrixU();
  const double root = std::sqrt(power);
  const Eigen::Index r = e.singular_values.size();
  e.wrench_semi_axes = root * e.singular_values;
  e.velocity_semi_axes.resize(r);
  const double smax = r ? e.singular_values[0] : 0.0;
  for (Eigen::Index k = 0; k < r; ++k) {
    const double s = e.singular_values[k];
    e.velocity_semi_axes[k] = s > 0 ? root / s : std::numeric_limits<double>::infinity();
    if (s > 1e-12 * smax) ++e.rank;
  }
  if (r >= 6) e.min_singular_value = e.singular_values[5];
  if (e.rank == 6) {
    e.isotropy = e.singular_values[5] / smax;
    const double pi = 3.14159265358979323846;
    e.wrench_volume = pi * pi * pi / 6.0 * e.wrench_semi_axes.head<6>().prod();
  }
  return e;
}

}  // namespace grasp_tool
