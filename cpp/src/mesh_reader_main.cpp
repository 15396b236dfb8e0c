// grasp_tool_mesh_reader PATH EXT: reads one mesh file with assimp and writes the reply of
// mesh_reply.hpp to its standard output, which load_mesh connects to a pipe. Started with
// posix_spawn by an isolated load_mesh, so a crash or hang in assimp on a corrupt file kills
// only this process. Exit status: 0 reply sent (mesh or error), 2 bad usage, 3 pipe broken.
#include "mesh_reply.hpp"
#include "mesh_scene.hpp"

#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <exception>
#include <new>
#include <string>

namespace {

// A size field of a corrupt file (a count of 2^32) must not make assimp take the machine's
// memory: the reader's address space is bounded by what a real file of this size needs
// (assimp's scene plus our reply take about 10 times a file's bytes; 32 leaves room) plus
// 2 GiB for the program itself. Sanitizer builds reserve terabytes of shadow memory: no limit.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define GRASP_TOOL_READER_NO_LIMIT 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define GRASP_TOOL_READER_NO_LIMIT 1
#endif
#endif

std::uint64_t limit_memory(const std::string& path) {
#ifdef GRASP_TOOL_READER_NO_LIMIT
  (void)path;
  return 0;
#else
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return 0;
  const std::uint64_t bytes = (std::uint64_t{2} << 30) + 32 * static_cast<std::uint64_t>(st.st_size);
  rlimit lim{};
  if (::getrlimit(RLIMIT_AS, &lim) != 0) return 0;
  if (lim.rlim_max != RLIM_INFINITY && lim.rlim_max < bytes) return 0;  // already lower
  lim.rlim_cur = bytes;
  return ::setrlimit(RLIMIT_AS, &lim) == 0 ? bytes : 0;
#endif
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: grasp_tool_mesh_reader PATH EXT (started by load_mesh)\n");
    return 2;
  }
  // The reply owns the original stdout; anything a library prints goes to stderr instead.
  const int out = ::dup(1);
  if (out < 0 || ::dup2(2, 1) < 0) return 3;
  const std::string path = argv[1], ext = argv[2];
  const std::uint64_t limit = limit_memory(path);
  bool ok = false;
  try {
    ok = grasp_tool::detail::write_mesh_reply(out, grasp_tool::detail::read_scene(path, ext));
  } catch (const std::bad_alloc&) {
    ok = grasp_tool::detail::write_error_reply(
        out, path + ": reading it needs more memory than a file of its size may" +
                 (limit ? " (" + std::to_string(limit >> 20) + " MiB)" : std::string()) +
                 ": it probably declares more data than it holds (corrupt)");
  } catch (const std::exception& e) {
    ok = grasp_tool::detail::write_error_reply(out, e.what());
  } catch (...) {
    ok = grasp_tool::detail::write_error_reply(
        out, path + ": the mesh reader failed with an unknown exception");
  }
  return ok ? 0 : 3;
}
