// Built-in objects: closed and watertight (checked here edge by edge, independently of
// validate_mesh), outward, with the documented dimensions and closed-form volumes.
#include "grasp_tool/builtin_objects.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <cmath>
#include <map>
#include <utility>

namespace gt = grasp_tool;

namespace {

constexpr double kPi = 3.14159265358979323846;

// Every directed edge exactly once and its reverse exactly once: closed, manifold and
// consistently wound.
void expect_watertight(const gt::Mesh& m, const std::string& name) {
  std::map<std::pair<int, int>, int> directed;
  for (Eigen::Index f = 0; f < m.F.cols(); ++f)
    for (int k = 0; k < 3; ++k) ++directed[{m.F(k, f), m.F((k + 1) % 3, f)}];
  for (const auto& [e, n] : directed) {
    EXPECT_EQ(n, 1) << name << " edge " << e.first << "-" << e.second;
    EXPECT_EQ(directed.count({e.second, e.first}), 1u) << name;
  }
}

double signed_volume(const gt::Mesh& m) {
  double v = 0;
  for (Eigen::Index f = 0; f < m.F.cols(); ++f)
    v += m.V.col(m.F(0, f)).dot(m.V.col(m.F(1, f)).cross(m.V.col(m.F(2, f)))) / 6;
  return v;
}

}  // namespace

TEST(Builtins, ClosedWatertightOutward) {
  ASSERT_EQ(gt::builtin_objects().size(), 3u);
  for (const auto& b : gt::builtin_objects()) {
    gt::Mesh m = gt::builtin_mesh(b.name);
    expect_watertight(m, b.name);
    EXPECT_GT(signed_volume(m), 0) << b.name;
    gt::MeshReport rep = gt::validate_mesh(m, b.name);
    EXPECT_TRUE(rep.closed) << b.name;
    EXPECT_TRUE(rep.warnings.empty()) << b.name << ": " << rep.warnings.front();
    EXPECT_EQ(rep.components, 1);
    const gt::GraspObject o = gt::builtin_object(b.name, {});
    EXPECT_NEAR(o.mass.mass, b.mass, 1e-15);
    EXPECT_GT(o.mass.volume, 0);
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(o.mass.inertia);
    const Eigen::Vector3d l = es.eigenvalues();
    EXPECT_GT(l.minCoeff(), 0) << b.name;
    EXPECT_LE(l.maxCoeff(), l.sum() - l.maxCoeff() + 1e-15) << b.name;  // triangle inequality
    EXPECT_EQ(o.samples.points.cols(), 2000);
  }
}

TEST(Builtins, DocumentedDimensionsAndVolumes) {
  auto sizes = [](const gt::Mesh& m) {
    Eigen::AlignedBox3d box;
    for (Eigen::Index v = 0; v < m.V.cols(); ++v) box.extend(m.V.col(v));
    return Eigen::Vector3d(box.sizes());
  };
  const double mm = 1e-3;
  const Eigen::Vector3d s = sizes(gt::builtin_mesh("screwdriver"));
  EXPECT_NEAR(s.z(), 200 * mm, 1e-12);
  EXPECT_NEAR(s.x(), 30 * mm, 1e-12);  // 48 segments: a vertex at angle 0 and pi
  const Eigen::Vector3d h = sizes(gt::builtin_mesh("hammer"));
  EXPECT_NEAR(h.x(), 110 * mm, 1e-12);
  EXPECT_NEAR(h.y(), 322 * mm, 1e-12);
  EXPECT_NEAR(h.z(), 25 * mm, 1e-12);
  const Eigen::Vector3d t = sizes(gt::builtin_mesh("tweezers"));
  EXPECT_NEAR(t.x(), 16 * mm, 1e-12);
  EXPECT_NEAR(t.y(), 120 * mm, 1e-12);
  EXPECT_NEAR(t.z(), 1.2 * mm, 1e-12);

  // Hammer: (30 x 290 + 110 x 32) x 25 mm^3. Tweezers: two trapezoids (2 and 4.5 wide, 98
  // tall) and a 10 x 22 block, 1.2 thick. Screwdriver: frustums of a regular 48-gon.
  EXPECT_NEAR(signed_volume(gt::builtin_mesh("hammer")), (30 * 290 + 110 * 32) * 25 * 1e-9, 1e-15);
  EXPECT_NEAR(signed_volume(gt::builtin_mesh("tweezers")),
              (2 * (2 + 4.5) / 2 * 98 + 10 * 22) * 1.2 * 1e-9, 1e-15);
  const double k = 0.5 * 48 * std::sin(2 * kPi / 48);  // n-gon area / R^2
  auto frustum = [&](double r1, double r2, double len) {
    return k * len / 3 * (r1 * r1 + r1 * r2 + r2 * r2);
  };
  const double v = frustum(13, 15, 2) + frustum(15, 15, 96) + frustum(15, 13, 2) +
                   frustum(3, 3, 92) + frustum(3, 0.5, 8);
  EXPECT_NEAR(signed_volume(gt::builtin_mesh("screwdriver")), v * 1e-9, 1e-15);
}

TEST(Builtins, UnknownNameNamesTheKnownOnes) {
  EXPECT_FALSE(gt::is_builtin_object("spanner"));
  try {
    gt::builtin_mesh("spanner");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("screwdriver"), std::string::npos);
  }
}
