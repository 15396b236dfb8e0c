// Hull inputs that once gave a wrong result (tests/data/hull/*.txt, found by the near-degenerate
// sweep and by fuzz/run.sh; docs/reliability.md, "Hull fuzzing"), and the near-degenerate sweep
// over seeds 3 to 6 (432 sets), which had 3 inverted facets of 849k before.
#include "hull_sweep.hpp"
#include "hull_test_sets.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using grasp_tool::convex_hull;
using grasp_tool::HullResult;
using hull_test::MatrixXd;

/// A point file: '#' comment lines, then "d N", then N lines of d coordinates.
MatrixXd read_points(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string line, body;
  while (std::getline(in, line))
    if (line.empty() || line[0] != '#') body += line + "\n";
  std::istringstream s(body);
  int d = 0, n = 0;
  s >> d >> n;
  MatrixXd P(d, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < d; ++i) s >> P(i, j);
  EXPECT_FALSE(s.fail()) << path;
  return P;
}

std::filesystem::path data_dir() { return std::filesystem::path(GRASP_TOOL_TEST_DATA_DIR) / "hull"; }

// Each file: a valid hull (every point inside within the tolerance, vertices on their facets,
// neighbours mutual, every facet oriented, the two facets on each ridge inducing opposite
// orientations) or, for rank < d, every point within 2 tol of the reported flat (its origin,
// the first point, is within tol of the flat through the points that gave the rank).
TEST(HullRegressions, EveryCaseGivesAValidHull) {
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(data_dir())) {
    if (e.path().extension() != ".txt") continue;
    ++files;
    SCOPED_TRACE(e.path().filename().string());
    const MatrixXd P = read_points(e.path());
    const HullResult h = convex_hull(P);
    if (h.rank == P.rows()) {
      hull_test::expect_valid_hull(P, h);
      const auto [inverted, ridges] = hull_test::orientation_errors(P, h);
      EXPECT_EQ(inverted, 0);
      EXPECT_EQ(ridges, 0);
    } else {
      double off = 0.0;
      for (Eigen::Index q = 0; q < P.cols(); ++q) {
        const Eigen::VectorXd x = P.col(q) - h.affine_origin;
        off = std::max(off, (x - h.affine_basis * (h.affine_basis.transpose() * x)).norm());
      }
      EXPECT_LE(off, 2.0 * h.tolerance) << "rank " << h.rank << ": a point is off the affine hull";
    }
  }
  EXPECT_GE(files, 4);
}

// The 7-D point cloud of 1e-10 jitter: no point has every other within tol of it, so a point
// is further than tol from the first one chosen and the rank is at least 1 (it was 0: the
// first step compared the extent along one axis with tol, which allows sqrt(d) tol).
TEST(HullRegressions, RankCountsEuclideanDistance) {
  const MatrixXd P = read_points(data_dir() / "point_jitter_7d_rank.txt");
  const HullResult h = convex_hull(P);
  double closest_centre = 1e300;  // min over points c of the largest distance from c
  for (Eigen::Index c = 0; c < P.cols(); ++c)
    closest_centre = std::min(closest_centre, (P.colwise() - P.col(c)).colwise().norm().maxCoeff());
  ASSERT_GT(closest_centre, h.tolerance);  // the case is what it says (2.43e-10 vs 2.25e-10)
  EXPECT_EQ(h.rank, 1);
  EXPECT_EQ(h.vertices.size(), 2u);
}

/// The near-degenerate sweep for the given seeds: every hull returned contains every point
/// within its tolerance, no facet inverted, no inconsistent ridge; returns {hulls, facets}.
std::pair<int, long> sweep_without_errors(unsigned first, unsigned last) {
  int hulls = 0, errors = 0;
  long facets = 0;
  for (unsigned seed = first; seed <= last; ++seed)
    hull_test::near_degenerate_sweep(
        [&](const MatrixXd& P, const HullResult& h, const std::string& where) {
          ++hulls;
          facets += h.num_facets();
          ASSERT_EQ(h.rank, P.rows()) << where;
          double worst = 0.0;
          for (int f = 0; f < h.num_facets(); ++f)
            worst = std::max(worst, (h.normal(f).transpose() * P).maxCoeff() - h.offsets[f]);
          EXPECT_LE(worst, h.tolerance) << where << ": a point lies outside the hull";
          const auto [inverted, ridges] = hull_test::orientation_errors(P, h);
          EXPECT_EQ(inverted, 0) << where << ": inverted facets";
          EXPECT_EQ(ridges, 0) << where << ": inconsistent ridges";
        },
        [&](const std::string& what) {
          ++errors;
          EXPECT_NE(what.find("convex_hull:"), std::string::npos);
        },
        seed);
  EXPECT_LE(errors, int(last - first + 1) * 3) << "a clear error is the exception";
  return {hulls, facets};
}

// Seeds 3 to 6 (432 sets, about 850k facets): 3 inverted facets in 2 hulls before (cone facets
// that inherited their vertex order from a flat sliver); now none, and every point inside.
TEST(HullRegressions, NearDegenerateSweepSeeds3To6) {
  const auto [hulls, facets] = sweep_without_errors(3, 6);
  EXPECT_GE(hulls, 420);
  EXPECT_GT(facets, 800000);  // not vacuous
}

// The longer sweep, seeds 7 to 30 (2592 sets, 5.5M facets; about a minute): not in CI, run with
//   build/cpp/tests/cpp/test_hull_regressions --gtest_also_run_disabled_tests
// Before the fix of dips beyond rounding, seed 22 left a point 1.13 tolerances outside.
TEST(HullRegressions, DISABLED_NearDegenerateSweepSeeds7To30) {
  const auto [hulls, facets] = sweep_without_errors(7, 30);
  EXPECT_GE(hulls, 2500);
  EXPECT_GT(facets, 5000000);
}

}  // namespace
