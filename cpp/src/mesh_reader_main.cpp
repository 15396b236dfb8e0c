// grasp_tool_mesh_reader PATH EXT: reads one mesh file with assimp and writes the reply of
// mesh_reply.hpp to its standard output, which load_mesh connects to a pipe. Started with
// posix_spawn by an isolated load_mesh, so a crash or hang in assimp on a corrupt file kills
// only this process. Exit status: 0 reply sent (mesh or error), 2 bad usage, 3 pipe broken.
#include "mesh_reply.hpp"
#include "mesh_scene.hpp"

#include <unistd.h>

#include <cstdio>
#include <exception>
#include <string>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: grasp_tool_mesh_reader PATH EXT (started by load_mesh)\n");
    return 2;
  }
  // The reply owns the original stdout; anything a library prints goes to stderr instead.
  const int out = ::dup(1);
  if (out < 0 || ::dup2(2, 1) < 0) return 3;
  const std::string path = argv[1], ext = argv[2];
  bool ok = false;
  try {
    ok = grasp_tool::detail::write_mesh_reply(out, grasp_tool::detail::read_scene(path, ext));
  } catch (const std::exception& e) {
    ok = grasp_tool::detail::write_error_reply(out, e.what());
  } catch (...) {
    ok = grasp_tool::detail::write_error_reply(
        out, path + ": the mesh reader failed with an unknown exception");
  }
  return ok ? 0 : 3;
}
