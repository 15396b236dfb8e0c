#pragma once
// Private: the assimp part of reading a mesh file, shared by load_mesh (in-process reads) and
// the reader executable grasp_tool_mesh_reader (isolated reads).
#include "grasp_tool/mesh.hpp"

#include <string>

namespace grasp_tool::detail {

/// True when assimp has an importer for the extension `ext` (lower case, with the dot).
bool scene_extension_supported(const std::string& ext);

/// The triangles of every mesh of the scene in `path`, with node transforms, one vertex per
/// assimp vertex (welding is validate_mesh's). Throws MeshError naming `path`.
Mesh read_scene(const std::string& path, const std::string& ext);

}  // namespace grasp_tool::detail
