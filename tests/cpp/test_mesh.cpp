// Mesh validation, loading and mass properties against closed forms (boxes, regular prisms)
// and the YCB test scans.
#include "grasp_tool/mesh.hpp"

#include <gtest/gtest.h>

#include "shapes_for_tests.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <optional>
#include <filesystem>
#include <fstream>
#include <string>

namespace gt = grasp_tool;
using grasp_tool::testing::box;

namespace {

const std::string kYcb = GRASP_TOOL_TEST_DATA_DIR "/ycb";
constexpr double kPi = 3.14159265358979323846;

// Regular n-gon prism of circumradius r, height h, axis z, base at z = 0.
gt::Mesh prism(int n, double r, double h) {
  gt::Mesh m;
  m.V.resize(3, 2 * n + 2);
  for (int i = 0; i < n; ++i) {
    const double t = 2 * kPi * i / n;
    m.V.col(i) << r * std::cos(t), r * std::sin(t), 0;
    m.V.col(n + i) << r * std::cos(t), r * std::sin(t), h;
  }
  m.V.col(2 * n) << 0, 0, 0;
  m.V.col(2 * n + 1) << 0, 0, h;
  m.F.resize(3, 4 * n);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.F.col(4 * i) << 2 * n, j, i;
    m.F.col(4 * i + 1) << 2 * n + 1, n + i, n + j;
    m.F.col(4 * i + 2) << i, j, n + j;
    m.F.col(4 * i + 3) << i, n + j, n + i;
  }
  return m;
}

void expect_rel(double got, double want, double tol, const char* what) {
  EXPECT_NEAR(got, want, tol * std::abs(want)) << what;
}

}  // namespace

TEST(MassProperties, BoxClosedForm) {
  const double a = 0.3, b = 0.05, c = 0.02, rho = 2700;
  gt::Mesh m = box(a, b, c);
  m.V.colwise() += Eigen::Vector3d(1.5, -2.0, 0.7);  // far from the origin on purpose
  gt::MeshReport rep = gt::validate_mesh(m, "box");
  ASSERT_TRUE(rep.closed);
  EXPECT_TRUE(rep.warnings.empty());
  gt::MassOptions o;
  o.density = rho;
  const gt::MassProperties mp = gt::mass_properties(m, true, o);
  const double V = a * b * c, M = rho * V;
  expect_rel(mp.volume, V, 1e-12, "volume");
  expect_rel(mp.mass, M, 1e-12, "mass");
  expect_rel(mp.area, 2 * (a * b + b * c + a * c), 1e-12, "area");
  EXPECT_LT((mp.center_of_mass - Eigen::Vector3d(1.5 + a / 2, -2.0 + b / 2, 0.7 + c / 2)).norm(),
            1e-12);
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
  I.diagonal() << M * (b * b + c * c) / 12, M * (a * a + c * c) / 12, M * (a * a + b * b) / 12;
  EXPECT_LT((mp.inertia - I).norm(), 1e-10 * I.norm()) << mp.inertia;
}

TEST(MassProperties, RotatedBoxInertiaRotates) {
  const double a = 0.2, b = 0.1, c = 0.04;
  gt::Mesh m = box(a, b, c);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  m.V = R * m.V;
  gt::validate_mesh(m, "box");
  const gt::MassProperties mp = gt::mass_properties(m, true, {});
  const double M = gt::MassOptions::default_density * a * b * c;
  Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
  I.diagonal() << M * (b * b + c * c) / 12, M * (a * a + c * c) / 12, M * (a * a + b * b) / 12;
  EXPECT_LT((mp.inertia - R * I * R.transpose()).norm(), 1e-10 * I.norm());
  EXPECT_LT((mp.center_of_mass - R * Eigen::Vector3d(a / 2, b / 2, c / 2)).norm(), 1e-12);
}

TEST(MassProperties, RegularPrismClosedForm) {
  // Regular n-gon, circumradius R: area n/2 R^2 sin(2 pi/n); polar moment per unit mass
  // R^2 (1 + 2 cos^2(pi/n)) / 6, half of it about each in-plane axis.
  const int n = 40;
  const double R = 0.015, h = 0.1, mass = 0.25;
  gt::Mesh m = prism(n, R, h);
  ASSERT_TRUE(gt::validate_mesh(m, "prism").closed);
  gt::MassOptions o;
  o.mass = mass;
  const gt::MassProperties mp = gt::mass_properties(m, true, o);
  const double V = 0.5 * n * R * R * std::sin(2 * kPi / n) * h;
  const double j = R * R * (1 + 2 * std::pow(std::cos(kPi / n), 2)) / 6;
  expect_rel(mp.volume, V, 1e-12, "volume");
  expect_rel(mp.density, mass / V, 1e-12, "density");
  expect_rel(mp.mass, mass, 1e-15, "mass");
  expect_rel(mp.inertia(2, 2), mass * j, 1e-10, "Izz");
  expect_rel(mp.inertia(0, 0), mass * (j / 2 + h * h / 12), 1e-10, "Ixx");
  expect_rel(mp.inertia(1, 1), mass * (j / 2 + h * h / 12), 1e-10, "Iyy");
  EXPECT_NEAR(mp.inertia(0, 1), 0, 1e-12 * mass * j);
  EXPECT_NEAR(mp.center_of_mass.z(), h / 2, 1e-14);
}

TEST(MassProperties, DensityAndMassTogetherRejected) {
  gt::Mesh m = box(1, 1, 1);
  gt::MassOptions o;
  o.density = 1;
  o.mass = 1;
  EXPECT_THROW(gt::mass_properties(m, true, o), std::invalid_argument);
  o.mass = 0;
  o.density = -3;
  EXPECT_THROW(gt::mass_properties(m, true, o), std::invalid_argument);
}

TEST(Validate, OpenBoxFallsBackToAreaCentroid) {
  gt::Mesh m = box(0.1, 0.1, 0.1);
  m.F.conservativeResize(3, 10);  // drop the two faces of x = a
  gt::MeshReport rep = gt::validate_mesh(m, "open");
  EXPECT_FALSE(rep.closed);
  EXPECT_EQ(rep.boundary_edges, 4);
  ASSERT_FALSE(rep.warnings.empty());
  EXPECT_NE(rep.warnings.back().find("open boundary"), std::string::npos);
  gt::GraspObject o = gt::make_object(m, rep, "open", {});
  // Five unit squares: four have centroid x = a/2, the one at x = 0 has x = 0.
  EXPECT_NEAR(o.frame_origin.x(), 0.1 * (4 * 0.5) / 5, 1e-15);
  EXPECT_NEAR(o.frame_origin.y(), 0.05, 1e-15);
  EXPECT_FALSE(o.mass.closed);
  bool warned = false;
  for (const auto& w : o.report.warnings) warned |= w.find("area centroid") != std::string::npos;
  EXPECT_TRUE(warned);
}

TEST(Validate, FixesWindingAndOrientation) {
  gt::Mesh m = box(0.1, 0.2, 0.3);
  std::swap(m.F(1, 3), m.F(2, 3));
  std::swap(m.F(1, 7), m.F(2, 7));
  gt::MeshReport rep = gt::validate_mesh(m, "box");
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.flipped_faces, 2);
  EXPECT_NEAR(gt::mass_properties(m, true, {}).volume, 0.006, 1e-15);

  gt::Mesh inv = box(0.1, 0.2, 0.3);
  inv.F.row(1).swap(inv.F.row(2));  // every face inward
  rep = gt::validate_mesh(inv, "inside-out");
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.flipped_faces, 0);
  ASSERT_EQ(rep.warnings.size(), 1u);
  EXPECT_NE(rep.warnings[0].find("reversed"), std::string::npos);
  EXPECT_NEAR(gt::mass_properties(inv, true, {}).volume, 0.006, 1e-15);
}

TEST(Validate, WeldsRemovesDuplicatesAndDegenerates) {
  gt::Mesh b = box(0.1, 0.1, 0.1);
  gt::Mesh soup;  // one vertex per corner, like STL
  soup.V.resize(3, 3 * 12 + 3);
  soup.F.resize(3, 12 + 2);
  for (int f = 0; f < 12; ++f)
    for (int k = 0; k < 3; ++k) {
      soup.V.col(3 * f + k) = b.V.col(b.F(k, f));
      soup.F(k, f) = 3 * f + k;
    }
  soup.V.col(36) = b.V.col(0);
  soup.V.col(37) = b.V.col(0);
  soup.V.col(38) = b.V.col(1);
  soup.F.col(12) << 36, 37, 38;  // a repeated vertex after welding
  soup.F.col(13) = soup.F.col(0);  // a duplicate
  gt::MeshReport rep = gt::validate_mesh(soup, "soup");
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(soup.V.cols(), 8);
  EXPECT_EQ(soup.F.cols(), 12);
  EXPECT_EQ(rep.degenerate_faces, 1);
  EXPECT_EQ(rep.duplicate_faces, 1);
  EXPECT_EQ(rep.warnings.size(), 2u);
}

TEST(Validate, ZeroAreaSliverKeptAndClosed) {
  // A tetrahedron whose edge 0-1 is split by a collinear vertex 4: a zero-area face keeps
  // the surface closed.
  gt::Mesh m;
  m.V.resize(3, 5);
  m.V << 0, 1, 0, 0, 0.5,  //
      0, 0, 1, 0, 0,       //
      0, 0, 0, 1, 0;
  m.F.resize(3, 6);
  m.F.col(0) << 0, 2, 4;
  m.F.col(1) << 4, 2, 1;
  m.F.col(2) << 0, 4, 3;
  m.F.col(3) << 4, 1, 3;
  m.F.col(4) << 1, 2, 3;
  m.F.col(5) << 0, 3, 2;
  gt::MeshReport rep = gt::validate_mesh(m, "tet");
  EXPECT_TRUE(rep.closed);
  EXPECT_NEAR(gt::mass_properties(m, true, {}).volume, 1.0 / 6, 1e-15);
}

TEST(Validate, Errors) {
  gt::Mesh m = box(1, 1, 1);
  m.V(1, 3) = std::nan("");
  try {
    gt::validate_mesh(m, "nan.obj");
    FAIL();
  } catch (const gt::MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("nan.obj"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos);
  }
  gt::Mesh empty;
  EXPECT_THROW(gt::validate_mesh(empty, "e"), gt::MeshError);
  gt::Mesh line;
  line.V.resize(3, 3);
  line.V << 0, 1, 2, 0, 0, 0, 0, 0, 0;
  line.F.resize(3, 1);
  line.F << 0, 1, 2;
  EXPECT_THROW(gt::validate_mesh(line, "line"), gt::MeshError);
  gt::Mesh bad = box(1, 1, 1);
  bad.F(0, 0) = 8;
  EXPECT_THROW(gt::validate_mesh(bad, "bad"), gt::MeshError);
  static_assert(std::is_base_of_v<std::invalid_argument, gt::MeshError>);
}

TEST(Units, ScaleAndSizeWarnings) {
  EXPECT_DOUBLE_EQ(gt::unit_scale("mm"), 0.001);
  EXPECT_DOUBLE_EQ(gt::unit_scale("in"), 0.0254);
  EXPECT_THROW(gt::unit_scale("furlong"), std::invalid_argument);
  std::vector<std::string> w;
  gt::check_size(box(0.2, 0.03, 0.03), 1.0, w);
  EXPECT_TRUE(w.empty());
  gt::check_size(box(200, 30, 30), 1.0, w);  // a 200 mm tool written in mm, read as m
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("units='mm'"), std::string::npos) << w[0];
  w.clear();
  gt::check_size(box(0.0002, 0.00003, 0.00003), 0.001, w);  // metres read as mm
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("units='m'"), std::string::npos) << w[0];
}

TEST(Load, FileErrorsNameTheFile) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "gt_test_mesh";
  std::filesystem::create_directories(dir);
  const std::string empty = (dir / "empty.stl").string();
  std::ofstream(empty).close();
  const std::string unknown = (dir / "thing.xyzzy").string();
  std::ofstream(unknown) << "hello";
  for (const std::string& p : {empty, unknown, dir.string(), (dir / "missing.obj").string()}) {
    try {
      gt::load_mesh(p);
      ADD_FAILURE() << p;
    } catch (const gt::MeshError& e) {
      EXPECT_EQ(std::string(e.what()).rfind(p, 0), 0u) << e.what();
    }
  }
  EXPECT_THROW(gt::load_mesh(empty, {0.001, "mm"}), std::invalid_argument);
  std::filesystem::remove_all(dir);
}

TEST(Load, YcbStlAndObjAgree) {
  // The one textured OBJ kept in tests/data/ycb (with UV seams to weld).
  for (const char* stem : {"044_flat_screwdriver"}) {
    const std::string base = kYcb + "/" + stem;
    gt::LoadedMesh stl = gt::load_mesh(base + ".stl");
    gt::LoadedMesh obj = gt::load_mesh(base + ".obj");  // its textured.mtl is missing
    EXPECT_TRUE(stl.report.closed) << stem;
    EXPECT_TRUE(obj.report.closed) << stem;
    EXPECT_TRUE(stl.report.warnings.empty()) << stl.report.warnings.front();
    EXPECT_EQ(stl.mesh.F.cols(), 16384);
    EXPECT_EQ(obj.mesh.F.cols(), 16384);
    EXPECT_EQ(stl.mesh.V.cols(), obj.mesh.V.cols());
    const gt::MassProperties a = gt::mass_properties(stl.mesh, true, {});
    const gt::MassProperties b = gt::mass_properties(obj.mesh, true, {});
    expect_rel(b.volume, a.volume, 1e-6, stem);
    EXPECT_LT((a.center_of_mass - b.center_of_mass).norm(), 1e-6 * 0.1);
    EXPECT_LT((a.inertia - b.inertia).norm(), 1e-6 * a.inertia.norm());
  }
}

TEST(Load, IsolatedAndInProcessReadersAgree) {
  const std::string p = kYcb + "/044_flat_screwdriver.obj";
  gt::LoadOptions in_process;
  in_process.isolate = false;
  const gt::LoadedMesh a = gt::load_mesh(p);
  const gt::LoadedMesh b = gt::load_mesh(p, in_process);
  EXPECT_EQ(a.mesh.V, b.mesh.V);
  EXPECT_EQ(a.mesh.F, b.mesh.F);
  gt::LoadOptions hurried;
  hurried.timeout = 1e-9;  // the deadline passes before the child can answer
  try {
    gt::load_mesh(p, hurried);
    FAIL();
  } catch (const gt::MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("did not finish"), std::string::npos) << e.what();
  }
}

TEST(Load, UnitsScaleTheMesh) {
  const std::string p = kYcb + "/048_hammer.stl";
  gt::LoadedMesh m = gt::load_mesh(p);
  gt::LoadedMesh mm = gt::load_mesh(p, {0.0, "mm"});
  EXPECT_DOUBLE_EQ(mm.scale, 0.001);
  EXPECT_LT((mm.mesh.V - 0.001 * m.mesh.V).norm(), 1e-15);
  ASSERT_EQ(mm.report.warnings.size(), 1u);  // 0.3 mm across: implausible
  EXPECT_NE(mm.report.warnings[0].find("units='m'"), std::string::npos);
}

TEST(Object, FrameAtCentreOfMass) {
  gt::Mesh m = box(0.2, 0.04, 0.02);
  m.V.colwise() += Eigen::Vector3d(1, 2, 3);
  gt::MeshReport rep = gt::validate_mesh(m, "box");
  gt::ObjectOptions o;
  o.samples = 100;
  gt::GraspObject obj = gt::make_object(m, rep, "box", o);
  EXPECT_LT((obj.frame_origin - Eigen::Vector3d(1.1, 2.02, 3.01)).norm(), 1e-12);
  EXPECT_EQ(obj.mass.center_of_mass, Eigen::Vector3d::Zero());
  EXPECT_NEAR(obj.radius, 0.5 * std::sqrt(0.2 * 0.2 + 0.04 * 0.04 + 0.02 * 0.02), 1e-12);
  EXPECT_LT(obj.samples.points.cwiseAbs().rowwise().maxCoeff().maxCoeff(), 0.1 + 1e-12);
  EXPECT_EQ(obj.samples.points.cols(), 100);
}

TEST(Units, ResolvedInOnePlace) {
  const gt::UnitScale m = gt::resolve_units(std::nullopt, "", "f");
  EXPECT_EQ(m.scale, 1.0);
  EXPECT_EQ(m.units, "m");
  const gt::UnitScale mm = gt::resolve_units(std::nullopt, "mm", "f");
  EXPECT_EQ(mm.scale, 0.001);
  EXPECT_EQ(mm.units, "mm");
  const gt::UnitScale s = gt::resolve_units(2.5, "", "f");
  EXPECT_EQ(s.scale, 2.5);
  EXPECT_EQ(s.units, "");
  for (double bad : {0.0, -1.0, std::nan(""), HUGE_VAL}) {
    try {
      gt::resolve_units(bad, "", "part.stl");
      FAIL() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()).rfind("part.stl: scale must be finite and > 0", 0), 0u) << e.what();
    }
  }
  EXPECT_THROW(gt::resolve_units(0.001, "mm", "f"), std::invalid_argument);
  EXPECT_THROW(gt::resolve_units(std::nullopt, "furlong", "f"), std::invalid_argument);
}

TEST(Mass, MessagesPrintSmallNumbers) {
  // std::to_string would print 1e-9 as 0.000000.
  gt::MassOptions o;
  o.density = -1e-9;
  try {
    gt::mass_properties(box(0.1, 0.1, 0.1), true, o);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("-1e-09"), std::string::npos) << e.what();
  }
}
