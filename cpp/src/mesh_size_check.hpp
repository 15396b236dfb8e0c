#pragma once
// Private: checks of the sizes and indices a mesh file declares, made before assimp reads it.
// assimp trusts them: a PLY or OFF count of 2^32 makes it allocate for that many (bad_alloc
// at best), a GLB chunk length beyond the file makes it hang, and an OFF face index past the
// vertex count is silently clamped to the last vertex (a wrong mesh, no error).
#include <cstdint>
#include <string>

namespace grasp_tool::detail {

/// Throws MeshError naming `path` when the file of `size` bytes with extension `ext` (lower
/// case, with the dot) declares more elements than it can hold (PLY element counts, OFF
/// vertex and face counts, GLB total and chunk lengths), or an ASCII OFF face refers to a
/// vertex it does not have. Other formats, and forms these checks do not know (binary OFF),
/// pass unchecked. Reads the file once, line by line (no copy of it in memory).
void check_declared_sizes(const std::string& path, const std::string& ext, std::uintmax_t size);

}  // namespace grasp_tool::detail
