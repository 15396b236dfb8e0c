// Surface sampling: determinism across thread counts, points on their faces, inward unit
// normals, density by area, and the blue-noise variant.
#include "grasp_tool/sampling.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include "shapes_for_tests.hpp"

#include <Eigen/Geometry>

#include <cmath>

namespace gt = grasp_tool;
using grasp_tool::testing::box;

namespace {

double min_pair_distance(const Eigen::Matrix3Xd& P) {
  double best = 1e300;
  for (Eigen::Index i = 0; i < P.cols(); ++i)
    for (Eigen::Index j = i + 1; j < P.cols(); ++j) best = std::min(best, (P.col(i) - P.col(j)).norm());
  return best;
}

}  // namespace

TEST(Sampling, IndependentOfThreadCount) {
  const gt::Mesh m = box(0.3, 0.1, 0.05);
  gt::SampleOptions o;
  o.count = 60000;  // above the parallel threshold (50000)
  o.seed = 7;
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const gt::SurfaceSample one = gt::sample_surface(m, o);
  omp_set_num_threads(3);
  const gt::SurfaceSample three = gt::sample_surface(m, o);
  o.method = gt::SampleMethod::even;
  o.count = 3000;
  const gt::SurfaceSample even3 = gt::sample_surface(m, o);
  omp_set_num_threads(1);
  const gt::SurfaceSample even1 = gt::sample_surface(m, o);
  omp_set_num_threads(saved);
  EXPECT_EQ(one.points, three.points);
  EXPECT_EQ(one.normals, three.normals);
  EXPECT_EQ(one.faces, three.faces);
  EXPECT_EQ(even1.points, even3.points);
}

TEST(Sampling, SeedsDifferAndRepeat) {
  const gt::Mesh m = box(0.3, 0.1, 0.05);
  gt::SampleOptions o;
  o.count = 50;
  const auto a = gt::sample_surface(m, o);
  const auto b = gt::sample_surface(m, o);
  o.seed = 1;
  const auto c = gt::sample_surface(m, o);
  EXPECT_EQ(a.points, b.points);
  EXPECT_GT((a.points - c.points).norm(), 0.01);
}

TEST(Sampling, PointsOnFacesWithInwardNormals) {
  const gt::Mesh m = box(0.3, 0.1, 0.05);
  gt::SampleOptions o;
  o.count = 2000;
  const auto s = gt::sample_surface(m, o);
  const Eigen::Vector3d centre(0.15, 0.05, 0.025);
  for (Eigen::Index k = 0; k < s.points.cols(); ++k) {
    const Eigen::Vector3d p = s.points.col(k), n = s.normals.col(k);
    EXPECT_NEAR(n.norm(), 1.0, 1e-14);
    const int f = s.faces[k];
    const Eigen::Vector3d a = m.V.col(m.F(0, f)), b = m.V.col(m.F(1, f)), c = m.V.col(m.F(2, f));
    EXPECT_NEAR(n.dot(p - a), 0.0, 1e-15);  // on the face's plane
    // Inside the triangle: barycentric coordinates in [0, 1].
    const Eigen::Vector3d nn = (b - a).cross(c - a);
    const double wa = (c - b).cross(p - b).dot(nn) / nn.squaredNorm();
    const double wb = (a - c).cross(p - c).dot(nn) / nn.squaredNorm();
    EXPECT_GE(wa, -1e-12);
    EXPECT_GE(wb, -1e-12);
    EXPECT_LE(wa + wb, 1 + 1e-12);
    // A box is convex: the inward normal points at the centre's side.
    EXPECT_GT(n.dot(centre - p), 0.0);
    // Inward: a small step along n stays inside the box.
    const Eigen::Vector3d q = p + 1e-6 * n;
    EXPECT_TRUE(q.x() > 0 && q.x() < 0.3 && q.y() > 0 && q.y() < 0.1 && q.z() > 0 && q.z() < 0.05);
  }
}

TEST(Sampling, DensityFollowsArea) {
  // Face pair areas of the box are a*b, b*c, a*c: the share of samples on each must match
  // within 5 standard deviations of a binomial.
  const double a = 0.3, b = 0.1, c = 0.05;
  const gt::Mesh m = box(a, b, c);
  gt::SampleOptions o;
  o.count = 100000;
  const auto s = gt::sample_surface(m, o);
  const double total = 2 * (a * b + b * c + a * c);
  int counts[3] = {0, 0, 0};  // z faces (0-3), y faces (4-7), x faces (8-11)
  for (Eigen::Index k = 0; k < s.faces.size(); ++k) ++counts[s.faces[k] / 4];
  const double p[3] = {2 * a * b / total, 2 * a * c / total, 2 * b * c / total};
  for (int i = 0; i < 3; ++i) {
    const double sd = std::sqrt(o.count * p[i] * (1 - p[i]));
    EXPECT_NEAR(counts[i], o.count * p[i], 5 * sd) << i;
  }
}

TEST(Sampling, EvenIsEvenlySpaced) {
  const gt::Mesh m = box(0.2, 0.2, 0.2);
  gt::SampleOptions o;
  o.count = 600;
  const auto rnd = gt::sample_surface(m, o);
  o.method = gt::SampleMethod::even;
  const auto even = gt::sample_surface(m, o);
  ASSERT_EQ(even.points.cols(), 600);
  // Poisson-disk radius for 600 points on 0.24 m^2 (hexagonal packing): about 0.0215 m;
  // sample elimination reaches well over half of it, i.i.d. points come far closer.
  const double r = std::sqrt(0.24 / (2 * std::sqrt(3.0) * 600));
  EXPECT_GT(min_pair_distance(even.points), 0.5 * r);
  EXPECT_LT(min_pair_distance(rnd.points), 0.2 * r);
  for (Eigen::Index k = 0; k < even.normals.cols(); ++k)
    EXPECT_NEAR(even.normals.col(k).norm(), 1.0, 1e-14);
}

TEST(Sampling, BadArguments) {
  const gt::Mesh m = box(1, 1, 1);
  gt::SampleOptions o;
  o.count = -1;
  EXPECT_THROW(gt::sample_surface(m, o), std::invalid_argument);
  o.count = 0;
  EXPECT_EQ(gt::sample_surface(m, o).points.cols(), 0);
}
