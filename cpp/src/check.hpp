#pragma once
// Private helpers of the grasp-analysis sources: argument errors that name the argument,
// the expected and the received value (std::invalid_argument -> ValueError in Python), and
// the contact-wrench kernel shared by GraspProblem and explicit contacts.
#include <Eigen/Core>

#include <sstream>
#include <stdexcept>
#include <string>

namespace grasp_tool::detail {

template <class Got>
[[noreturn]] void fail(const std::string& argument, const std::string& expected, const Got& got) {
  std::ostringstream s;
  s << argument << ": expected " << expected << ", got " << got;
  throw std::invalid_argument(s.str());
}

/// A number for a message, in %g style (std::to_string prints 1e-9 as "0.000000").
inline std::string format_g(double x) {
  std::ostringstream s;
  s << x;
  return s.str();
}

/// Edges of a linearised friction cone: at least 3 (a cone), at most 1024 (each edge is a
/// wrench of every contact: 10^9 edges asked for 144 GB).
inline void check_cone_edges(int m) {
  if (m < 3 || m > 1024) fail("cone_edges", "an integer in [3, 1024]", m);
}

inline std::string nan_at(Eigen::Index column) {
  return "a NaN or Inf at column " + std::to_string(column);
}

/// Writes the m primitive wrenches of one contact (normal force `force`) to out[0 .. 6m).
void append_contact_wrenches(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double mu,
                             double force, int m, double rho, const Eigen::Vector3d& c,
                             double* out);

/// Checks matching column counts, finite values and unit normals (within 1e-6).
void check_points_normals(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                          const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                          const char* points_name, const char* normals_name);

}  // namespace grasp_tool::detail
