#pragma once
// Exact k-nearest neighbours of points in 3-D through a uniform grid (the search's kNN graph;
// a brute force was O(K^2): 4e8 distances at 20000 samples). The same table as the brute
// force: ascending squared distance, ties by index.
#include <Eigen/Core>

#include <vector>

namespace grasp_tool::detail {

/// For every column i of P (3 x K, m), the k nearest of the points whose indices are listed in
/// `candidates` (ascending, distinct), excluding i itself: out[i * k + a], a = 0..k-1, ascending
/// (squared distance, index), -1 when fewer exist. Parallel over i (OpenMP); the table does not
/// depend on the thread count.
void knn_table(const Eigen::Matrix3Xd& P, const std::vector<int>& candidates, int k, std::vector<int>& out,
               int threads = 1);

}  // namespace grasp_tool::detail
