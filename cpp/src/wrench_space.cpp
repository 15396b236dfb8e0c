// Contacts, friction cones, primitive wrenches and the const GraspProblem (docs/conventions.md).
#include "grasp_tool/wrench_space.hpp"

#include "check.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace grasp_tool {

void validate(const WrenchSpaceOptions& o) {
  detail::check_cone_edges(o.cone_edges);
  if (!(std::isfinite(o.f_max) && o.f_max > 0)) detail::fail("f_max", "a finite value > 0", o.f_max);
  if (!(std::isfinite(o.torque_scale) && o.torque_scale > 0))
    detail::fail("torque_scale", "a finite value > 0 (the object radius by default)", o.torque_scale);
  if (!o.center.allFinite()) detail::fail("center", "finite coordinates", "a NaN or Inf");
  if (o.has_external_wrench && !o.external_wrench.allFinite())
    detail::fail("external_wrench", "finite values", "a NaN or Inf");
  if (!(std::isfinite(o.relative_tolerance) && o.relative_tolerance >= 0 &&
        o.relative_tolerance < 1e-2))
    detail::fail("relative_tolerance", "a value in [0, 1e-2)", o.relative_tolerance);
}

void tangent_basis(const Eigen::Vector3d& n, Eigen::Vector3d& t1, Eigen::Vector3d& t2) {
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (std::abs(n[k]) < std::abs(n[axis])) axis = k;  // strict: ties keep the lowest index
  Eigen::Vector3d e = Eigen::Vector3d::Unit(axis);
  t1 = (e - e.dot(n) * n).normalized();
  t2 = n.cross(t1);
}

Eigen::Matrix3Xd friction_cone_edges(const Eigen::Vector3d& normal, double mu, int m) {
  detail::check_cone_edges(m);
  if (!(std::isfinite(mu) && mu >= 0)) detail::fail("mu", "a finite value >= 0", mu);
  Eigen::Vector3d t1, t2;
  tangent_basis(normal, t1, t2);
  Eigen::Matrix3Xd edges(3, m);
  const double two_pi = 2.0 * 3.14159265358979323846;
  for (int j = 0; j < m; ++j) {
    const double theta = two_pi * j / m;
    edges.col(j) = normal + mu * (std::cos(theta) * t1 + std::sin(theta) * t2);
  }
  return edges;
}

namespace detail {

namespace {

constexpr int kTabulatedEdges = 64;  // cone edge counts up to this use the table below

/// cos and sin of 2 pi j / m for every m <= kTabulatedEdges, j < m (the values the loop in
/// append_contact_wrenches would compute: the same expression), so the per-grasp cost has no
/// libm calls: they were 4% of an assist frame. Built once, thread-safely, without allocating.
struct EdgeAngles {
  static constexpr int kEntries = kTabulatedEdges * (kTabulatedEdges + 1) / 2;
  double cs[kEntries][2];
  EdgeAngles() {
    const double two_pi = 2.0 * 3.14159265358979323846;
    for (int m = 1; m <= kTabulatedEdges; ++m)
      for (int j = 0; j < m; ++j) {
        const double theta = two_pi * j / m;
        cs[offset(m) + j][0] = std::cos(theta);
        cs[offset(m) + j][1] = std::sin(theta);
      }
  }
  static constexpr int offset(int m) { return m * (m - 1) / 2; }
};

const EdgeAngles& edge_angles() {
  static const EdgeAngles table;
  return table;
}

}  // namespace

void append_contact_wrenches(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double mu,
                             double force, int m, double rho, const Eigen::Vector3d& c,
                             double* out) {
  Eigen::Vector3d t1, t2;
  tangent_basis(n, t1, t2);
  const Eigen::Vector3d r = (p - c) / rho;
  const double two_pi = 2.0 * 3.14159265358979323846;
  const double(*table)[2] = m <= kTabulatedEdges ? edge_angles().cs + EdgeAngles::offset(m) : nullptr;
  for (int j = 0; j < m; ++j) {
    const double theta = two_pi * j / m;
    const double cj = table ? table[j][0] : std::cos(theta);
    const double sj = table ? table[j][1] : std::sin(theta);
    const Eigen::Vector3d f = force * (n + mu * (cj * t1 + sj * t2));
    Eigen::Map<Wrench> w(out + 6 * j);
    w.head<3>() = f;
    w.tail<3>() = r.cross(f);
  }
}

void check_points_normals(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                          const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                          const char* points_name, const char* normals_name) {
  if (normals.cols() != points.cols()) {
    std::ostringstream got;
    got << "3 x " << normals.cols();
    std::ostringstream want;
    want << "3 x " << points.cols() << " (one per " << points_name << " column)";
    fail(normals_name, want.str(), got.str());
  }
  for (Eigen::Index k = 0; k < points.cols(); ++k) {
    if (!points.col(k).allFinite()) fail(points_name, "finite coordinates", nan_at(k));
    if (!normals.col(k).allFinite()) fail(normals_name, "finite coordinates", nan_at(k));
    const double len = normals.col(k).norm();
    if (std::abs(len - 1.0) > 1e-6) {
      std::ostringstream got;
      got << "length " << len << " at column " << k;
      fail(normals_name, "unit vectors (length within 1e-6 of 1)", got.str());
    }
  }
}

}  // namespace detail

void primitive_wrenches(const Eigen::Ref<const Eigen::Matrix3Xd>& positions,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                        const Eigen::Ref<const Eigen::VectorXd>& mu,
                        const Eigen::Ref<const Eigen::VectorXd>& normal_forces, int cone_edges,
                        double torque_scale, const Eigen::Vector3d& center, WrenchMatrix& out) {
  const Eigen::Index n = positions.cols();
  if (n == 0) detail::fail("positions", "at least one contact (3 x n, n >= 1)", "3 x 0");
  detail::check_points_normals(positions, normals, "positions", "normals");
  if (mu.size() != 1 && mu.size() != n)
    detail::fail("mu", "size 1 or " + std::to_string(n), mu.size());
  for (Eigen::Index i = 0; i < mu.size(); ++i)
    if (!(std::isfinite(mu[i]) && mu[i] >= 0)) detail::fail("mu", "finite values >= 0", mu[i]);
  if (normal_forces.size() != n)
    detail::fail("normal_forces", "size " + std::to_string(n), normal_forces.size());
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(std::isfinite(normal_forces[i]) && normal_forces[i] >= 0))
      detail::fail("normal_forces", "finite values >= 0", normal_forces[i]);
  detail::check_cone_edges(cone_edges);
  if (!(std::isfinite(torque_scale) && torque_scale > 0))
    detail::fail("torque_scale", "a finite value > 0", torque_scale);
  if (!center.allFinite()) detail::fail("center", "finite coordinates", "a NaN or Inf");
  out.resize(6, n * cone_edges);
  for (Eigen::Index i = 0; i < n; ++i)
    detail::append_contact_wrenches(positions.col(i), normals.col(i), mu[mu.size() == 1 ? 0 : i],
                                    normal_forces[i], cone_edges, torque_scale, center,
                                    out.data() + 6 * i * cone_edges);
}

void minkowski_sum_wrenches(const Eigen::Ref<const WrenchMatrix>& primitive, int n,
                            WrenchMatrix& out) {
  if (n < 1 || primitive.cols() % n != 0)
    detail::fail("n", "a contact count dividing the column count " +
                          std::to_string(primitive.cols()), n);
  const int m = static_cast<int>(primitive.cols() / n);
  double total = 1;
  for (int i = 0; i < n; ++i) total *= m + 1;
  if (m < 1 || total > double(1 << 20))
    detail::fail("primitive", "(m + 1)^n <= 2^20 Minkowski sum points", total);
  const Eigen::Index count = static_cast<Eigen::Index>(total);
  out.resize(6, count);
  // Column index = sum_i k_i (m + 1)^i: contact by contact, the block with k_i = 0 is the
  // sums so far (contact i adds nothing); block k_i = j + 1 adds w_ij to each of them.
  out.col(0).setZero();
  Eigen::Index filled = 1;
  for (int i = 0; i < n; ++i) {
    for (int j = m - 1; j >= 0; --j)
      for (Eigen::Index q = 0; q < filled; ++q)
        out.col((j + 1) * filled + q) = out.col(q) + primitive.col(i * m + j);
    filled *= m + 1;
  }
}

double object_radius(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                     const Eigen::Vector3d& center) {
  if (vertices.cols() == 0) detail::fail("vertices", "at least one vertex (3 x V, V >= 1)", "3 x 0");
  if (!vertices.allFinite()) detail::fail("vertices", "finite coordinates", "a NaN or Inf");
  return (vertices.colwise() - center).colwise().norm().maxCoeff();
}

Wrench gravity_wrench(double mass, const Eigen::Vector3d& gravity, const Eigen::Vector3d& point,
                      const Eigen::Vector3d& center, double torque_scale) {
  if (!(std::isfinite(mass) && mass >= 0)) detail::fail("mass", "a finite value >= 0", mass);
  if (!gravity.allFinite()) detail::fail("gravity", "finite values", "a NaN or Inf");
  if (!(std::isfinite(torque_scale) && torque_scale > 0))
    detail::fail("torque_scale", "a finite value > 0", torque_scale);
  Wrench w;
  const Eigen::Vector3d f = mass * gravity;
  w.head<3>() = f;
  w.tail<3>() = ((point - center) / torque_scale).cross(f);
  return w;
}

GraspProblem::GraspProblem(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                           const Eigen::Ref<const Eigen::Matrix3Xd>& normals, double mu,
                           const WrenchSpaceOptions& options)
    : points_(points), normals_(normals), mu_(mu), options_(options) {
  if (points.cols() == 0) detail::fail("points", "at least one sample point (3 x K, K >= 1)", "3 x 0");
  detail::check_points_normals(points, normals, "points", "normals");
  if (!(std::isfinite(mu) && mu >= 0)) detail::fail("mu", "a finite value >= 0", mu);
  validate(options);
  const int m = options.cone_edges;
  sample_wrenches_.resize(6, points.cols() * m);
  for (Eigen::Index k = 0; k < points.cols(); ++k)
    detail::append_contact_wrenches(points.col(k), normals.col(k), mu, options.f_max, m,
                                    options.torque_scale, options.center,
                                    sample_wrenches_.data() + 6 * k * m);
}

}  // namespace grasp_tool
