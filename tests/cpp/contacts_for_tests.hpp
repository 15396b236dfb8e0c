#pragma once
// Contacts for the quality tests, built from positions and normals by hand.
#include "grasp_tool/wrench_space.hpp"

namespace grasp_tool::testing {

/// Contacts at the columns of p (3 x n, m) with inward unit normals n (3 x n) and one
/// friction coefficient; every normal force f_max.
inline Contacts make_contacts(const Eigen::Matrix3Xd& p, const Eigen::Matrix3Xd& n, double mu) {
  Contacts c;
  c.positions = p;
  c.normals = n;
  c.mu = Eigen::VectorXd::Constant(1, mu);
  return c;
}

}  // namespace grasp_tool::testing
