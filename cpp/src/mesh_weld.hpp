#pragma once
// Private: welding shared by the reader (in its child process, so less data crosses the pipe)
// and validate_mesh.
#include "grasp_tool/mesh.hpp"

namespace grasp_tool::detail {

/// Merges vertices with bit-identical positions (-0.0 == 0.0), rewrites F, and drops
/// unreferenced vertices, keeping the original order. F must index V. Returns how many
/// vertices were removed.
int weld_vertices(Mesh& mesh);

}  // namespace grasp_tool::detail
