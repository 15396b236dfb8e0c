// Tests of knn_grid.hpp: the grid's table equals a brute force (ascending squared distance,
// ties by index) on random clouds, surface samples, flat and degenerate sets, with every point
// or a subset as candidates.
#include "knn_grid.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace gd = grasp_tool::detail;

namespace {

std::vector<int> brute(const Eigen::Matrix3Xd& P, const std::vector<int>& cand, int k) {
  const int K = static_cast<int>(P.cols());
  std::vector<int> out(static_cast<std::size_t>(K) * k, -1);
  for (int i = 0; i < K; ++i) {
    std::vector<std::pair<double, int>> d;
    for (int j : cand)
      if (j != i) d.emplace_back((P.col(j) - P.col(i)).squaredNorm(), j);
    const int n = std::min(k, static_cast<int>(d.size()));
    std::partial_sort(d.begin(), d.begin() + n, d.end());
    for (int a = 0; a < n; ++a) out[static_cast<std::size_t>(i) * k + a] = d[static_cast<std::size_t>(a)].second;
  }
  return out;
}

void check(const Eigen::Matrix3Xd& P, const std::vector<int>& cand, int k) {
  std::vector<int> got;
  gd::knn_table(P, cand, k, got);
  const std::vector<int> want = brute(P, cand, k);
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t x = 0; x < got.size(); ++x)
    ASSERT_EQ(got[x], want[x]) << "point " << x / static_cast<std::size_t>(k) << " rank " << x % static_cast<std::size_t>(k);
}

std::vector<int> all(int K) {
  std::vector<int> c(static_cast<std::size_t>(K));
  for (int i = 0; i < K; ++i) c[static_cast<std::size_t>(i)] = i;
  return c;
}

}  // namespace

TEST(KnnGrid, EqualsABruteForce) {
  std::mt19937 gen(4);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Matrix3Xd cloud(3, 3000);
  for (int i = 0; i < cloud.cols(); ++i) cloud.col(i) << u(gen), 0.2 * u(gen), 5 * u(gen);
  check(cloud, all(3000), 12);
  const grasp_tool::GraspObject o = search_test_object("048_hammer", 4000);
  check(o.samples.points, all(4000), 12);
  // A subset of candidates (an excluded region), and queries outside their bounding box.
  std::vector<int> some;
  for (int i = 0; i < 4000; ++i)
    if (o.samples.points(2, i) > 0) some.push_back(i);
  check(o.samples.points, some, 7);
  // Flat (z = 0), a line, duplicates (ties broken by index), fewer points than k.
  Eigen::Matrix3Xd flat(3, 500), thin(3, 500), line(3, 300), dup(3, 400), few(3, 5);
  for (int i = 0; i < 500; ++i) flat.col(i) << u(gen), u(gen), 0;
  for (int i = 0; i < 500; ++i) thin.col(i) << u(gen), u(gen), 1e-9 * u(gen);
  for (int i = 0; i < 300; ++i) line.col(i) << 0.01 * (i % 37), 0, 0;
  for (int i = 0; i < 400; ++i) dup.col(i) << (i % 10) * 0.1, 0.5, (i % 3) * 0.2;
  for (int i = 0; i < 5; ++i) few.col(i) << i, 0, 0;
  check(flat, all(500), 12);
  check(thin, all(500), 12);
  check(line, all(300), 12);
  check(dup, all(400), 12);
  check(few, all(5), 12);
  check(few, {}, 3);
}
