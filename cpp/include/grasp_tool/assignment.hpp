#pragma once
/// @file assignment.hpp
/// Minimum-cost assignment (the Hungarian method, O(n^2 m)) for matching a gripper's
/// fingers to the target contacts. Fixed-size internal buffers: nothing is allocated.

#include <Eigen/Core>

namespace grasp_tool {

/// Largest number of rows or columns min_cost_assignment() accepts.
constexpr int kMaxAssignment = 16;

/// Assigns rows to distinct columns (or, with more rows than columns, columns to distinct
/// rows) so that the sum of the chosen costs is minimal; every row is assigned when
/// rows <= cols, every column otherwise.
/// @param cost        rows x cols finite costs, 1 <= rows, cols <= kMaxAssignment.
/// @param assignment  output, size rows: the column of each row, -1 for an unassigned row.
/// @return the total cost of the assignment.
/// @throws std::invalid_argument for sizes out of range, a wrong output size or a
///         non-finite cost.
double min_cost_assignment(const Eigen::Ref<const Eigen::MatrixXd>& cost,
                           Eigen::Ref<Eigen::VectorXi> assignment);

}  // namespace grasp_tool
