#pragma once
/// @file builtin_objects.hpp
/// The paper's three objects, generated from parametric shapes (no file needed): closed,
/// consistently outward-wound triangle meshes in metres. Dimensions are in docs/objects.md
/// and in the descriptions returned here.

#include "grasp_tool/export.hpp"
#include "grasp_tool/mesh.hpp"

#include <string>
#include <vector>

namespace grasp_tool {

/// One built-in object.
struct BuiltinInfo {
  std::string name;         ///< "screwdriver", "hammer", "tweezers"
  std::string description;  ///< shape and dimensions
  double mass = 0.0;        ///< default mass of a typical real tool, kg (uniform density)
};

/// The built-ins, in a fixed order.
GRASP_TOOL_API const std::vector<BuiltinInfo>& builtin_objects();

/// True when `name` (exact, lower case) is a built-in.
GRASP_TOOL_API bool is_builtin_object(const std::string& name);

/// The mesh of a built-in, in its own frame (documented per object), metres.
/// Throws std::invalid_argument naming the known built-ins for an unknown name.
GRASP_TOOL_API Mesh builtin_mesh(const std::string& name);

/// The built-in as a GraspObject (validated; mass from options, else the built-in's mass).
GRASP_TOOL_API GraspObject builtin_object(const std::string& name,
                                          const ObjectOptions& options = {});

}  // namespace grasp_tool
