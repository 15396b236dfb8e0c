// The built-in screwdriver, hammer and tweezers: a surface of revolution and two extruded
// polygons, generated closed and outward-wound (counter-clockwise seen from outside).
#include "grasp_tool/builtin_objects.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <utility>
#include <vector>

namespace grasp_tool {
namespace {

constexpr double kMm = 1e-3;
constexpr double kPi = 3.14159265358979323846;

// Surface of revolution about z of the profile (r, z) (millimetres), from a pole (r = 0) to a
// pole, bottom to top, with `n` segments around.
Mesh lathe(const std::vector<std::pair<double, double>>& profile, int n) {
  const int rings = static_cast<int>(profile.size()) - 2;
  Mesh m;
  m.V.resize(3, 2 + rings * n);
  m.V.col(0) << 0, 0, profile.front().second * kMm;
  for (int i = 0; i < rings; ++i)
    for (int j = 0; j < n; ++j) {
      const double t = 2.0 * kPi * j / n, r = profile[i + 1].first * kMm;
      m.V.col(1 + i * n + j) << r * std::cos(t), r * std::sin(t), profile[i + 1].second * kMm;
    }
  const int top = 1 + rings * n;
  m.V.col(top) << 0, 0, profile.back().second * kMm;
  std::vector<Eigen::Vector3i> F;
  auto ring = [&](int i, int j) { return 1 + i * n + (j % n); };
  for (int j = 0; j < n; ++j) F.emplace_back(0, ring(0, j + 1), ring(0, j));
  for (int i = 0; i + 1 < rings; ++i)
    for (int j = 0; j < n; ++j) {
      F.emplace_back(ring(i, j), ring(i, j + 1), ring(i + 1, j + 1));
      F.emplace_back(ring(i, j), ring(i + 1, j + 1), ring(i + 1, j));
    }
  for (int j = 0; j < n; ++j) F.emplace_back(top, ring(rings - 1, j), ring(rings - 1, j + 1));
  m.F.resize(3, static_cast<Eigen::Index>(F.size()));
  for (std::size_t f = 0; f < F.size(); ++f) m.F.col(static_cast<Eigen::Index>(f)) = F[f];
  return m;
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c) {
  return (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
}

// Ear clipping of a simple counter-clockwise polygon: n - 2 triangles on its own vertices.
std::vector<Eigen::Vector3i> ear_clip(const std::vector<Eigen::Vector2d>& P) {
  std::vector<int> idx(P.size());
  for (std::size_t i = 0; i < P.size(); ++i) idx[i] = static_cast<int>(i);
  std::vector<Eigen::Vector3i> tris;
  while (idx.size() > 3) {
    bool clipped = false;
    for (std::size_t k = 0; k < idx.size() && !clipped; ++k) {
      const int a = idx[(k + idx.size() - 1) % idx.size()], b = idx[k],
                c = idx[(k + 1) % idx.size()];
      if (cross2(P[a], P[b], P[c]) <= 0) continue;  // reflex corner
      bool empty = true;
      for (int q : idx) {
        if (q == a || q == b || q == c) continue;
        if (cross2(P[a], P[b], P[q]) >= 0 && cross2(P[b], P[c], P[q]) >= 0 &&
            cross2(P[c], P[a], P[q]) >= 0) {
          empty = false;
          break;
        }
      }
      if (!empty) continue;
      tris.emplace_back(a, b, c);
      idx.erase(idx.begin() + static_cast<std::ptrdiff_t>(k));
      clipped = true;
    }
    if (!clipped) throw std::logic_error("ear_clip: polygon is not simple and counter-clockwise");
  }
  tris.emplace_back(idx[0], idx[1], idx[2]);
  return tris;
}

// Prism of the counter-clockwise polygon P (x, y in millimetres) from z = -t/2 to t/2.
Mesh extrude(const std::vector<Eigen::Vector2d>& P, double thickness) {
  const int n = static_cast<int>(P.size());
  Mesh m;
  m.V.resize(3, 2 * n);
  for (int i = 0; i < n; ++i) {
    m.V.col(i) << P[i].x() * kMm, P[i].y() * kMm, -0.5 * thickness * kMm;
    m.V.col(n + i) << P[i].x() * kMm, P[i].y() * kMm, 0.5 * thickness * kMm;
  }
  const std::vector<Eigen::Vector3i> cap = ear_clip(P);
  std::vector<Eigen::Vector3i> F;
  for (const auto& t : cap) {
    F.emplace_back(t[0], t[2], t[1]);              // bottom, facing -z
    F.emplace_back(n + t[0], n + t[1], n + t[2]);  // top, facing +z
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    F.emplace_back(i, j, n + j);
    F.emplace_back(i, n + j, n + i);
  }
  m.F.resize(3, static_cast<Eigen::Index>(F.size()));
  for (std::size_t f = 0; f < F.size(); ++f) m.F.col(static_cast<Eigen::Index>(f)) = F[f];
  return m;
}

Mesh screwdriver() {
  // Handle 30 mm diameter x 100 mm with 2 mm chamfers, a 6 mm x 92 mm shaft, and a tip
  // tapering to 1 mm over 8 mm: 200 mm long, axis z, handle end at z = 0.
  return lathe({{0, 0},
                {13, 0},
                {15, 2},
                {15, 98},
                {13, 100},
                {3, 100},
                {3, 192},
                {0.5, 200},
                {0, 200}},
               48);
}

Mesh hammer() {
  // Handle 30 mm (x) x 25 mm (z) x 290 mm (y) into a head 110 mm (x) x 32 mm (y) x 25 mm
  // (z): striking face 45 mm from the handle axis at +x, claw end 65 mm at -x; 322 mm long.
  return extrude({{-15, 0},
                  {15, 0},
                  {15, 290},
                  {45, 290},
                  {45, 322},
                  {-65, 322},
                  {-65, 290},
                  {-15, 290}},
                 25.0);
}

Mesh tweezers() {
  // Two prongs 98 mm long, 4.5 mm wide at the joint tapering to 2 mm at the tips (inner
  // gap 12 mm at the tips), joined by a 22 mm block at y = 98..120; 16 mm wide overall,
  // 1.2 mm thick (z).
  return extrude({{6, 0},
                  {8, 0},
                  {5, 98},
                  {5, 120},
                  {-5, 120},
                  {-5, 98},
                  {-8, 0},
                  {-6, 0},
                  {-0.5, 98},
                  {0.5, 98}},
                 1.2);
}

}  // namespace

const std::vector<BuiltinInfo>& builtin_objects() {
  static const std::vector<BuiltinInfo> list = {
      {"screwdriver",
       "handle 30 mm diameter x 100 mm (2 mm chamfers), shaft 6 mm x 92 mm, tip tapering to "
       "1 mm over 8 mm; 200 mm long along z",
       0.07},
      {"hammer",
       "handle 30 x 25 mm x 290 mm along y, head 110 x 32 x 25 mm (face 45 mm, claw 65 mm from "
       "the axis); 322 mm long",
       0.6},
      {"tweezers",
       "two prongs 98 mm long tapering from 4.5 mm to 2 mm wide, tips 12 mm apart, joined by a "
       "10 x 22 mm block; 120 mm long, 1.2 mm thick",
       0.009},
  };
  return list;
}

bool is_builtin_object(const std::string& name) {
  for (const BuiltinInfo& b : builtin_objects())
    if (b.name == name) return true;
  return false;
}

Mesh builtin_mesh(const std::string& name) {
  if (name == "screwdriver") return screwdriver();
  if (name == "hammer") return hammer();
  if (name == "tweezers") return tweezers();
  throw std::invalid_argument("unknown built-in object '" + name +
                              "': expected 'screwdriver', 'hammer' or 'tweezers'");
}

GraspObject builtin_object(const std::string& name, const ObjectOptions& options) {
  Mesh mesh = builtin_mesh(name);
  MeshReport report = validate_mesh(mesh, name);
  ObjectOptions o = options;
  if (o.mass.density == 0.0 && o.mass.mass == 0.0)
    for (const BuiltinInfo& b : builtin_objects())
      if (b.name == name) o.mass.mass = b.mass;
  GraspObject obj = make_object(std::move(mesh), std::move(report), name, o);
  return obj;
}

}  // namespace grasp_tool
