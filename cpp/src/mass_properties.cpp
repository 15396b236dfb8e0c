// Mass properties of a uniform solid bounded by a triangle mesh: the exact volume integrals
// of 1, x, x^2 and xy over the solid from signed tetrahedra, in the polynomial form of
// D. Eberly, "Polyhedral Mass Properties (Revisited)", 2002. For an open surface: area
// centroid and thin-shell inertia (docs/conventions.md).
#include "grasp_tool/mesh.hpp"

#include "check.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <string>

namespace grasp_tool {
namespace {

// The sums f1 = w0+w1+w2, f2 = sum of degree-2 monomials, f3 = degree 3, g_i = f2 + w_i (f1 + w_i).
struct Sub {
  double f1, f2, f3, g0, g1, g2;
};

inline Sub subexpressions(double w0, double w1, double w2) {
  Sub s;
  const double t0 = w0 + w1;
  s.f1 = t0 + w2;
  const double t1 = w0 * w0;
  const double t2 = t1 + w1 * t0;
  s.f2 = t2 + w2 * s.f1;
  s.f3 = w0 * t1 + w1 * t2 + w2 * s.f2;
  s.g0 = s.f2 + w0 * (s.f1 + w0);
  s.g1 = s.f2 + w1 * (s.f1 + w1);
  s.g2 = s.f2 + w2 * (s.f1 + w2);
  return s;
}

double resolve_density(const MassOptions& o, double volume) {
  auto bad = [](double x) { return !(x > 0.0) || !std::isfinite(x); };
  if (o.density != 0.0 && o.mass != 0.0)
    throw std::invalid_argument("mass_properties: give density or mass, not both");
  if (o.density != 0.0) {
    if (bad(o.density))
      throw std::invalid_argument("mass_properties: density must be finite and > 0 kg/m^3, got " +
                                  detail::format_g(o.density));
    return o.density;
  }
  if (o.mass != 0.0) {
    if (bad(o.mass))
      throw std::invalid_argument("mass_properties: mass must be finite and > 0 kg, got " +
                                  detail::format_g(o.mass));
    return volume > 0.0 ? o.mass / volume : 0.0;
  }
  return MassOptions::default_density;
}

}  // namespace

MassProperties mass_properties(const Mesh& mesh, bool closed, const MassOptions& options) {
  MassProperties mp;
  mp.closed = closed;
  Eigen::AlignedBox3d box;
  for (Eigen::Index v = 0; v < mesh.V.cols(); ++v) box.extend(mesh.V.col(v));
  // Integrate about the box centre: the integrands are cubic, so far-off origins would cost
  // digits to cancellation.
  const Eigen::Vector3d ref = mesh.V.cols() ? Eigen::Vector3d(box.center()) : Eigen::Vector3d::Zero();

  double in[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  Eigen::Vector3d area_moment = Eigen::Vector3d::Zero();
  Eigen::Matrix3d area_second = Eigen::Matrix3d::Zero();
  double area = 0.0;
  for (Eigen::Index f = 0; f < mesh.F.cols(); ++f) {
    const Eigen::Vector3d p0 = mesh.V.col(mesh.F(0, f)) - ref;
    const Eigen::Vector3d p1 = mesh.V.col(mesh.F(1, f)) - ref;
    const Eigen::Vector3d p2 = mesh.V.col(mesh.F(2, f)) - ref;
    const Eigen::Vector3d d = (p1 - p0).cross(p2 - p0);
    const Sub x = subexpressions(p0.x(), p1.x(), p2.x());
    const Sub y = subexpressions(p0.y(), p1.y(), p2.y());
    const Sub z = subexpressions(p0.z(), p1.z(), p2.z());
    in[0] += d.x() * x.f1;
    in[1] += d.x() * x.f2;
    in[2] += d.y() * y.f2;
    in[3] += d.z() * z.f2;
    in[4] += d.x() * x.f3;
    in[5] += d.y() * y.f3;
    in[6] += d.z() * z.f3;
    in[7] += d.x() * (p0.y() * x.g0 + p1.y() * x.g1 + p2.y() * x.g2);
    in[8] += d.y() * (p0.z() * y.g0 + p1.z() * y.g1 + p2.z() * y.g2);
    in[9] += d.z() * (p0.x() * z.g0 + p1.x() * z.g1 + p2.x() * z.g2);
    if (!closed) {
      // Uniform triangle: E[x] = s/3, E[x x^T] = (sum p_i p_i^T + s s^T) / 12, s = p0+p1+p2.
      const double a = 0.5 * d.norm();
      const Eigen::Vector3d s = p0 + p1 + p2;
      area += a;
      area_moment += a / 3.0 * s;
      area_second += a / 12.0 *
                     (p0 * p0.transpose() + p1 * p1.transpose() + p2 * p2.transpose() +
                      s * s.transpose());
    }
  }
  in[0] /= 6.0;
  for (int i = 1; i <= 3; ++i) in[i] /= 24.0;
  for (int i = 4; i <= 6; ++i) in[i] /= 60.0;
  for (int i = 7; i <= 9; ++i) in[i] /= 120.0;

  const double volume = closed ? in[0] : std::abs(in[0]);
  if (closed && !(volume > 0.0))
    throw std::invalid_argument("mass_properties: the closed surface encloses no volume (" +
                                detail::format_g(volume) + " m^3)");
  mp.volume = volume;
  mp.density = resolve_density(options, volume);
  mp.mass = options.mass != 0.0 ? options.mass : mp.density * volume;

  if (closed) {
    for (Eigen::Index f = 0; f < mesh.F.cols(); ++f) {
      const Eigen::Vector3d a = mesh.V.col(mesh.F(0, f)), b = mesh.V.col(mesh.F(1, f)),
                            c = mesh.V.col(mesh.F(2, f));
      mp.area += 0.5 * (b - a).cross(c - a).norm();
    }
    const Eigen::Vector3d c(in[1] / volume, in[2] / volume, in[3] / volume);
    // Second moments about the centre of mass, per unit density.
    const double xx = in[4] - volume * c.x() * c.x(), yy = in[5] - volume * c.y() * c.y(),
                 zz = in[6] - volume * c.z() * c.z();
    const double xy = in[7] - volume * c.x() * c.y(), yz = in[8] - volume * c.y() * c.z(),
                 zx = in[9] - volume * c.z() * c.x();
    Eigen::Matrix3d I;
    I << yy + zz, -xy, -zx, -xy, xx + zz, -yz, -zx, -yz, xx + yy;
    mp.inertia = mp.density * I;
    mp.center_of_mass = c + ref;
  } else {
    mp.area = area;
    const Eigen::Vector3d c = area > 0.0 ? Eigen::Vector3d(area_moment / area)
                                         : Eigen::Vector3d::Zero();
    const Eigen::Matrix3d S = area_second - area * c * c.transpose();
    const double per_area = area > 0.0 ? mp.mass / area : 0.0;
    mp.inertia = per_area * (S.trace() * Eigen::Matrix3d::Identity() - S);
    mp.center_of_mass = c + ref;
  }
  return mp;
}

}  // namespace grasp_tool
