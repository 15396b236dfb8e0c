// Units, size plausibility, radius, and the assembly of a GraspObject (object frame).
#include "grasp_tool/mesh.hpp"

#include "grasp_tool/sampling.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <utility>

namespace grasp_tool {
namespace {

struct Unit {
  const char* name;
  double metres;
};
constexpr Unit kUnits[] = {{"m", 1.0},     {"cm", 0.01},  {"mm", 0.001},
                           {"in", 0.0254}, {"um", 1e-6},  {"ft", 0.3048}};

// Plausible size of a hand-held object, metres (the bounds).
constexpr double kMinExtent = 0.005, kMaxExtent = 3.0;

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

}  // namespace

double unit_scale(const std::string& unit) {
  for (const Unit& u : kUnits)
    if (unit == u.name) return u.metres;
  throw std::invalid_argument("unknown unit '" + unit +
                              "': expected one of 'm', 'cm', 'mm', 'in', 'um', 'ft'");
}

UnitScale resolve_units(std::optional<double> scale, const std::string& units,
                        const std::string& what) {
  UnitScale r;
  if (scale && !units.empty())
    throw std::invalid_argument(what + ": give scale or units, not both (got scale " +
                                fmt(*scale) + " and units '" + units + "')");
  if (!units.empty()) {
    r.scale = unit_scale(units);
    r.units = units;
  } else if (scale) {
    if (!(*scale > 0.0) || !std::isfinite(*scale))
      throw std::invalid_argument(what + ": scale must be finite and > 0, got " + fmt(*scale));
    r.scale = *scale;
    r.units = "";
  }
  return r;
}

void check_size(const Mesh& mesh, double scale, std::vector<std::string>& warnings) {
  Eigen::AlignedBox3d box;
  for (Eigen::Index v = 0; v < mesh.V.cols(); ++v) box.extend(mesh.V.col(v));
  const double extent = box.sizes().maxCoeff();
  if (extent >= kMinExtent && extent <= kMaxExtent) return;
  const double raw = extent / scale;  // in the file's own numbers
  const char* best = nullptr;
  double best_score = 1e300;
  for (const Unit& u : {kUnits[0], kUnits[1], kUnits[2], kUnits[3]}) {
    const double e = raw * u.metres;
    if (e < kMinExtent || e > kMaxExtent || std::abs(u.metres - scale) <= 1e-12 * scale) continue;
    const double score = std::abs(std::log(e / 0.2));  // closest to a 20 cm tool
    if (score < best_score) {
      best_score = score;
      best = u.name;
    }
  }
  std::string msg = "the object is " + fmt(extent) + " m across (" +
                    (extent > kMaxExtent ? "over 3 m" : "under 5 mm") +
                    "), implausible for a grasped object";
  if (best)
    msg += ": it looks like the file is in " + std::string(best) + " (" +
           fmt(raw * unit_scale(best)) + " m across); pass units='" + best + "'";
  else
    msg += ": give its unit (units=) or a scale factor (scale=)";
  warnings.push_back(msg);
}

double object_radius(const Eigen::Matrix3Xd& V, const Eigen::Vector3d& c) {
  if (V.cols() == 0) return 0.0;
  return (V.colwise() - c).colwise().norm().maxCoeff();
}

GraspObject make_object(Mesh mesh, MeshReport report, const std::string& name,
                        const ObjectOptions& options) {
  if (options.samples < 0)
    throw std::invalid_argument("samples must be >= 0, got " + std::to_string(options.samples));
  GraspObject o;
  o.name = name;
  bool closed = report.closed;
  if (closed) {
    // A closed surface enclosing (almost) nothing, e.g. a flat double-sided sheet, has no
    // meaningful solid: treat it as open.
    Eigen::AlignedBox3d box;
    for (Eigen::Index v = 0; v < mesh.V.cols(); ++v) box.extend(mesh.V.col(v));
    const double diag = box.sizes().norm();
    const MassProperties probe = mass_properties(mesh, false, {});
    if (!(probe.volume > 1e-12 * diag * diag * diag)) {
      closed = false;
      report.warnings.push_back("the closed surface encloses no volume; treated as open");
    }
  }
  try {
    o.mass = mass_properties(mesh, closed, options.mass);
  } catch (const std::invalid_argument& e) {
    if (dynamic_cast<const MeshError*>(&e)) throw;
    throw std::invalid_argument(name + ": " + e.what());
  }
  if (!closed)
    report.warnings.push_back(
        "the surface is not closed: the centre of mass is the area centroid of the surface, "
        "the volume (" + fmt(o.mass.volume) + " m^3) is an estimate and the inertia is that "
        "of a thin shell of the same mass");
  o.frame_origin = o.mass.center_of_mass;
  mesh.V.colwise() -= o.frame_origin;
  o.mass.center_of_mass.setZero();
  o.radius = object_radius(mesh.V, Eigen::Vector3d::Zero());
  SampleOptions so;
  so.count = options.samples;
  so.seed = options.seed;
  so.method = options.even ? SampleMethod::even : SampleMethod::random;
  so.threads = options.threads;
  o.samples = sample_surface(mesh, so);
  o.mesh = std::move(mesh);
  o.report = std::move(report);
  return o;
}

}  // namespace grasp_tool
