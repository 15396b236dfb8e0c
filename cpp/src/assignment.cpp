// The Hungarian method with potentials (Kuhn 1955, Munkres 1957; the O(n^2 m) shortest
// augmenting path form): rows are added one at a time, each by a Dijkstra-like search over
// the reduced costs, so every intermediate matching is optimal for the rows added so far.
#include "grasp_tool/assignment.hpp"

#include "check.hpp"

#include <array>
#include <cmath>
#include <limits>

namespace grasp_tool {

double min_cost_assignment(const Eigen::Ref<const Eigen::MatrixXd>& cost,
                           Eigen::Ref<Eigen::VectorXi> assignment) {
  const int rows = static_cast<int>(cost.rows()), cols = static_cast<int>(cost.cols());
  if (rows < 1 || rows > kMaxAssignment || cols < 1 || cols > kMaxAssignment)
    detail::fail("cost", "1 .. " + std::to_string(kMaxAssignment) + " rows and columns",
                 std::to_string(rows) + " x " + std::to_string(cols));
  if (assignment.size() != rows) detail::fail("assignment", "size " + std::to_string(rows), assignment.size());
  if (!cost.allFinite()) detail::fail("cost", "finite values", "NaN or Inf");
  // Work on the orientation with n <= m: a(i, j) for i < n rows, j < m columns.
  const bool transposed = rows > cols;
  const int n = transposed ? cols : rows, m = transposed ? rows : cols;
  auto a = [&](int i, int j) { return transposed ? cost(j, i) : cost(i, j); };
  constexpr double inf = std::numeric_limits<double>::infinity();
  constexpr int N = kMaxAssignment + 1;
  // 1-based: u, v potentials; p[j] row matched to column j (0: none); way[j] previous column.
  std::array<double, N> u{}, v{}, minv{};
  std::array<int, N> p{}, way{};
  std::array<bool, N> used{};
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    minv.fill(inf);
    used.fill(false);
    do {
      used[j0] = true;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  assignment.setConstant(-1);
  double total = 0.0;
  for (int j = 1; j <= m; ++j) {
    if (p[j] == 0) continue;
    const int i = p[j] - 1, col = j - 1;
    if (transposed) {
      assignment[col] = i;
      total += cost(col, i);
    } else {
      assignment[i] = col;
      total += cost(i, col);
    }
  }
  return total;
}

}  // namespace grasp_tool
