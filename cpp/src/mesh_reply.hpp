#pragma once
// Private: what the reader executable (grasp_tool_mesh_reader) sends back through its pipe,
// written by the reader and parsed by load_mesh. Native byte order: both ends run on the
// same machine. Layout: "GTMR", a version byte, a status byte; status 0: int64 nv, int64 nf,
// 3 nv doubles (V, column-major), 3 nf ints (F); status 1: uint64 length, the message.
#include "grasp_tool/mesh.hpp"

#include <string>
#include <vector>

namespace grasp_tool::detail {

/// Writes a mesh reply to `fd`; false when the pipe broke.
bool write_mesh_reply(int fd, const Mesh& mesh);
/// Writes an error reply (the MeshError message to rethrow) to `fd`.
bool write_error_reply(int fd, const std::string& message);

/// The mesh in `reply`; throws MeshError with the reader's message for an error reply, and
/// MeshError naming `path` for a short or garbled reply.
Mesh parse_mesh_reply(const std::vector<char>& reply, const std::string& path);

}  // namespace grasp_tool::detail
