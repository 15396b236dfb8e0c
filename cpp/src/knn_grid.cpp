// Exact kNN through a uniform grid (knn_grid.hpp). Cells about twice as many as the points
// (capped per axis); a query visits shells of cells around its own cell until the k-th
// nearest found is strictly closer than any cell outside the shells can be (r cell sizes).
#include "knn_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

namespace grasp_tool::detail {

void knn_table(const Eigen::Matrix3Xd& P, const std::vector<int>& candidates, int k, std::vector<int>& out,
               int threads) {
  const int K = static_cast<int>(P.cols());
  const int L = static_cast<int>(candidates.size());
  out.assign(static_cast<std::size_t>(K) * static_cast<std::size_t>(std::max(k, 0)), -1);
  if (k <= 0 || L == 0 || K == 0) return;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (int j : candidates) {
    lo = lo.cwiseMin(P.col(j));
    hi = hi.cwiseMax(P.col(j));
  }
  const Eigen::Vector3d ext = hi - lo;
  // About L / 2 cells (a few points per cell on a surface), at most 256 a side; flat or thin
  // sets (an extent near 0) get one cell across it, so the cell count stays O(L).
  const double longest = std::max(ext.maxCoeff(), 1e-300);
  double cell = std::max(std::cbrt(ext.prod() / std::max(1.0, 0.5 * L)), longest / 256);
  int dims[3];
  auto set_dims = [&]() {
    for (int a = 0; a < 3; ++a) dims[a] = std::clamp(static_cast<int>(std::ceil(ext[a] / cell)), 1, 256);
  };
  set_dims();
  while (static_cast<double>(dims[0]) * dims[1] * dims[2] > 2.0 * L + 8) {
    cell *= 1.25;
    set_dims();
  }
  Eigen::Vector3d size;
  for (int a = 0; a < 3; ++a) size[a] = ext[a] > 0 ? ext[a] / dims[a] : longest;
  // A point outside the shells of radius r is r cells away along an axis with more than one
  // cell, so at least r times the smallest such cell size.
  double min_size = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a)
    if (dims[a] > 1) min_size = std::min(min_size, size[a]);
  auto coord = [&](const Eigen::Vector3d& p, int a) {
    return std::clamp(static_cast<int>(std::floor((p[a] - lo[a]) / size[a])), 0, dims[a] - 1);
  };
  const std::int64_t cells = static_cast<std::int64_t>(dims[0]) * dims[1] * dims[2];
  auto id = [&](int x, int y, int z) { return (static_cast<std::int64_t>(x) * dims[1] + y) * dims[2] + z; };
  std::vector<int> start(static_cast<std::size_t>(cells) + 1, 0), items(static_cast<std::size_t>(L));
  std::vector<std::int64_t> of(static_cast<std::size_t>(L));
  for (int a = 0; a < L; ++a) {
    const Eigen::Vector3d p = P.col(candidates[static_cast<std::size_t>(a)]);
    of[static_cast<std::size_t>(a)] = id(coord(p, 0), coord(p, 1), coord(p, 2));
    ++start[static_cast<std::size_t>(of[static_cast<std::size_t>(a)]) + 1];
  }
  for (std::int64_t c = 0; c < cells; ++c) start[static_cast<std::size_t>(c) + 1] += start[static_cast<std::size_t>(c)];
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int a = 0; a < L; ++a)  // candidates ascending, so each cell lists its points ascending
      items[static_cast<std::size_t>(fill[static_cast<std::size_t>(of[static_cast<std::size_t>(a)])]++)] =
          candidates[static_cast<std::size_t>(a)];
  }
  const int max_r = std::max(dims[0], std::max(dims[1], dims[2]));
#pragma omp parallel num_threads(threads)
  {
    std::vector<std::pair<double, int>> d;
#pragma omp for schedule(dynamic, 64)
    for (int i = 0; i < K; ++i) {
      const Eigen::Vector3d p = P.col(i);
      const int c[3] = {coord(p, 0), coord(p, 1), coord(p, 2)};
      d.clear();
      for (int r = 0; r <= max_r; ++r) {
        // The shell of cells at Chebyshev distance r from c.
        for (int x = std::max(0, c[0] - r); x <= std::min(dims[0] - 1, c[0] + r); ++x)
          for (int y = std::max(0, c[1] - r); y <= std::min(dims[1] - 1, c[1] + r); ++y) {
            const bool face = std::abs(x - c[0]) == r || std::abs(y - c[1]) == r;
            const int zs = face ? 1 : 2 * r;  // inside the shell's x-y frame only z = c +- r
            for (int z = c[2] - r; z <= c[2] + r; z += (face || r == 0) ? 1 : zs) {
              if (z < 0 || z >= dims[2]) continue;
              const std::int64_t cid = id(x, y, z);
              for (int s = start[static_cast<std::size_t>(cid)]; s < start[static_cast<std::size_t>(cid) + 1]; ++s) {
                const int j = items[static_cast<std::size_t>(s)];
                if (j == i) continue;
                d.emplace_back((P.col(j) - P.col(i)).squaredNorm(), j);
              }
            }
          }
        if (static_cast<int>(d.size()) >= k) {
          std::nth_element(d.begin(), d.begin() + (k - 1), d.end());
          const double reach = r * min_size;
          if (d[static_cast<std::size_t>(k - 1)].first < reach * reach) break;
        }
      }
      const int n = std::min(k, static_cast<int>(d.size()));
      std::partial_sort(d.begin(), d.begin() + n, d.end());
      for (int a = 0; a < n; ++a)
        out[static_cast<std::size_t>(i) * static_cast<std::size_t>(k) + static_cast<std::size_t>(a)] =
            d[static_cast<std::size_t>(a)].second;
    }
  }
}

}  // namespace grasp_tool::detail
