// load_mesh: file checks, then assimp (mesh_scene.cpp) either in this process or, isolated, in
// the reader executable grasp_tool_mesh_reader (mesh_reader_main.cpp) started with
// posix_spawn. assimp can crash or hang on corrupt files (found here: a segfault on a
// truncated binary PLY, an assertion abort in its triangulation on a truncated OFF, an endless
// loop on a PLY header without end_header); in the reader that becomes a MeshError. The
// reader is a separate executable because after a fork in a process with other threads
// (OpenMP's pool, the host's) POSIX allows the child only async-signal-safe calls until it
// execs: running assimp there could deadlock on a lock another thread held.
#include "grasp_tool/mesh_io.hpp"

#include "mesh_reply.hpp"
#include "mesh_scene.hpp"
#include "mesh_size_check.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>
#include <vector>

extern char** environ;

namespace grasp_tool {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw MeshError(path + ": " + what);
}

// A binary STL is an 80-byte header, a triangle count n and 50 bytes per triangle. assimp
// says only "failed to determine STL storage representation" for a short one. Returns true
// when the file is a binary STL whose size matches its count exactly: assimp then reads it
// as binary with fixed-size records and bounded reads, which is safe to do in-process.
bool check_binary_stl_size(const std::string& path, std::uintmax_t size) {
  std::ifstream in(path, std::ios::binary);
  char head[84] = {};
  in.read(head, sizeof head);
  std::uint32_t n = 0;
  std::memcpy(&n, head + 80, 4);  // little-endian, as the format says (and x86/ARM are)
  const std::uintmax_t need = 84 + 50 * static_cast<std::uintmax_t>(n);
  if (size >= 84 && size == need) return true;
  if (std::string(head, std::min<std::streamsize>(in.gcount(), 5)) == "solid") return false;
  // Text that is not an ASCII STL: its "count" is four letters (e.g. 1919904800), not a size.
  const bool text = in.gcount() == static_cast<std::streamsize>(sizeof head) &&
                    std::all_of(head, head + sizeof head, [](char c) {
                      return (c >= 0x20 && c < 0x7f) || c == '\n' || c == '\r' || c == '\t';
                    });
  if (text && size != need)
    fail(path, "not an STL file: it holds text that does not start with 'solid' (an ASCII STL "
               "does), and it is not a binary STL either");
  if (size < 84) fail(path, "truncated binary STL: " + std::to_string(size) +
                                " bytes, shorter than the 84-byte header");
  if (size < need)
    fail(path, "truncated binary STL: the header declares " + std::to_string(n) +
                   " triangles (" + std::to_string(need) + " bytes) but the file has " +
                   std::to_string(size) + " bytes");
  return false;
}

// assimp 5.2's PLY reader loops forever on a header without "end_header" (found by feeding
// it random bytes), so the header is checked here first.
void check_ply_header(const std::string& path, std::uintmax_t size) {
  constexpr std::uintmax_t kMaxHeader = 1 << 20;
  std::ifstream in(path, std::ios::binary);
  std::string head(static_cast<std::size_t>(std::min(size, kMaxHeader)), '\0');
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(in.gcount()));
  if (head.compare(0, 3, "ply") != 0) fail(path, "not a PLY file (it does not start with 'ply')");
  const std::size_t end = head.find("end_header");
  if (end == std::string::npos)
    fail(path, "PLY header has no 'end_header' line in its first " +
                   std::to_string(head.size()) + " bytes (truncated or not a PLY file)");
}

// Where the reader may be, in order (mesh_reader_path()). The folder of the binary holding
// this code comes first, so an installed or relocated copy finds its own reader; the baked
// paths (configured install prefix, build tree) come from CMakeLists.txt.
std::vector<std::string> reader_candidates() {
  const std::string name = GRASP_TOOL_MESH_READER_NAME;
  std::vector<std::string> out;
  Dl_info info{};
  std::string self;
  if (::dladdr(reinterpret_cast<void*>(&reader_candidates), &info) && info.dli_fname &&
      info.dli_fname[0] == '/')
    self = info.dli_fname;  // a shared library or the Python module
  else {
    std::error_code ec;
    self = fs::read_symlink("/proc/self/exe", ec).string();  // linked into the program
  }
  if (!self.empty()) {
    const fs::path dir = fs::path(self).parent_path();
    out.push_back((dir / name).string());
    out.push_back((dir / GRASP_TOOL_MESH_READER_FROM_LIBDIR / name).lexically_normal().string());
  }
  out.push_back(GRASP_TOOL_MESH_READER_INSTALLED);
  out.push_back(GRASP_TOOL_MESH_READER_BUILD);
  return out;
}

bool is_executable_file(const std::string& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(p.c_str(), X_OK) == 0;
}

[[noreturn]] void cannot_start(const std::string& path, const std::string& why) {
  throw std::runtime_error(path + ": cannot read the file in isolation: " + why +
                           " (set LoadOptions::reader or the environment variable "
                           "GRASP_TOOL_MESH_READER to grasp_tool_mesh_reader, or read "
                           "in-process with isolate = false)");
}

// Starts `reader PATH EXT` with its stdout on a pipe, collects the reply until EOF or the
// deadline, and turns a crash, a hang or a garbled reply into a MeshError.
Mesh read_isolated(const std::string& path, const std::string& ext, double timeout,
                   const std::string& reader) {
  int fds[2];
  // Close-on-exec: a reader started by another thread at the same time must not inherit
  // our write end, or our EOF would wait for it.
  if (::pipe2(fds, O_CLOEXEC) != 0) cannot_start(path, std::string("pipe: ") + strerror(errno));
#ifdef F_SETPIPE_SZ
  ::fcntl(fds[0], F_SETPIPE_SZ, 1 << 20);  // fewer wake-ups for a large reply
#endif
  posix_spawn_file_actions_t actions;
  posix_spawnattr_t attr;
  ::posix_spawn_file_actions_init(&actions);
  ::posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  ::posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  ::posix_spawnattr_init(&attr);
  // The host may block or catch signals in this thread; the reader starts with defaults.
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  sigdelset(&all, SIGKILL);
  sigdelset(&all, SIGSTOP);
  ::posix_spawnattr_setsigmask(&attr, &none);
  ::posix_spawnattr_setsigdefault(&attr, &all);
  ::posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  std::string arg0 = reader, arg1 = path, arg2 = ext;
  char* argv[] = {arg0.data(), arg1.data(), arg2.data(), nullptr};
  pid_t pid = -1;
  const int rc = ::posix_spawn(&pid, reader.c_str(), &actions, &attr, argv, environ);
  ::posix_spawn_file_actions_destroy(&actions);
  ::posix_spawnattr_destroy(&attr);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    cannot_start(path, "cannot start the reader '" + reader + "' (" + strerror(rc) + ")");
  }

  std::vector<char> buf;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout);
  bool timed_out = false;
  char chunk[1 << 16];
  for (;;) {
    const double left =
        std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count();
    if (left <= 0) {
      timed_out = true;
      break;
    }
    pollfd pfd{fds[0], POLLIN, 0};
    const int r = ::poll(&pfd, 1, static_cast<int>(std::min(left * 1000.0, 1e9)) + 1);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) break;
    if (r == 0) continue;
    const ssize_t n = ::read(fds[0], chunk, sizeof chunk);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the reader is done (or dead)
    buf.insert(buf.end(), chunk, chunk + n);
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int wstatus = 0;
  pid_t w;
  do {
    w = ::waitpid(pid, &wstatus, 0);
  } while (w < 0 && errno == EINTR);
  if (timed_out)
    fail(path, "reading did not finish within " + std::to_string(static_cast<int>(timeout)) +
                   " s (the reader was stopped; the file is probably corrupt)");
  if (w == pid && WIFSIGNALED(wstatus))
    fail(path, std::string("the mesh reader (assimp) crashed on this file (signal ") +
                   std::to_string(WTERMSIG(wstatus)) + ", " + strsignal(WTERMSIG(wstatus)) +
                   "): it is probably truncated or corrupt");
  return detail::parse_mesh_reply(buf, path);
}

}  // namespace

std::string mesh_reader_path() {
  if (const char* env = std::getenv("GRASP_TOOL_MESH_READER"); env && *env) return env;
  static const std::string found = [] {
    for (const std::string& c : reader_candidates())
      if (is_executable_file(c)) return c;
    return std::string();
  }();
  return found;
}

LoadedMesh load_mesh(const std::string& path, const LoadOptions& options) {
  LoadedMesh result;
  const UnitScale unit = resolve_units(options.scale != 0.0 ? std::optional<double>(options.scale) : std::nullopt, options.units,
                    "load_mesh");
  result.scale = unit.scale;
  result.units = unit.units;

  // File checks first: assimp's own messages for these are vague.
  std::error_code ec;
  const fs::path p(path);
  if (path.empty()) fail("<empty path>", "no file name given");
  const fs::file_status st = fs::status(p, ec);
  if (ec || !fs::exists(st)) fail(path, "no such file");
  if (fs::is_directory(st)) fail(path, "is a directory, not a mesh file");
  if (!fs::is_regular_file(st)) fail(path, "is not a regular file");
  const auto size = fs::file_size(p, ec);
  if (ec) fail(path, "cannot read the file size (" + ec.message() + ")");
  if (size == 0) fail(path, "the file is empty");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) fail(path, "cannot be opened for reading (permissions?)");
  }

  std::string ext = p.extension().string();
  for (char& ch : ext) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  const bool trusted = ext == ".stl" && check_binary_stl_size(path, size);
  if (ext == ".ply") check_ply_header(path, size);
  detail::check_declared_sizes(path, ext, size);

  if (ext.empty()) fail(path, "has no file extension, so its format is unknown");
  if (!detail::scene_extension_supported(ext))
    fail(path, "unknown mesh format '" + ext +
                   "' (assimp reads e.g. .obj .stl .ply .off .glb .gltf .dae .3mf .fbx)");
  if (!(options.timeout > 0.0))
    throw std::invalid_argument("load_mesh: timeout must be > 0 s, got " +
                                std::to_string(options.timeout));
  if (options.isolate && !trusted) {
    std::string reader = options.reader.empty() ? mesh_reader_path() : options.reader;
    if (reader.empty()) {
      std::string looked;
      for (const std::string& c : reader_candidates()) looked += (looked.empty() ? "" : ", ") + c;
      cannot_start(path, "the reader executable was not found (looked for " + looked + ")");
    }
    result.mesh = read_isolated(path, ext, options.timeout, reader);
  } else {
    result.mesh = detail::read_scene(path, ext);
  }

  if (!result.mesh.V.allFinite()) {
    long bad = 0;
    for (; bad < result.mesh.V.cols(); ++bad)
      if (!result.mesh.V.col(bad).allFinite()) break;
    fail(path, "vertex " + std::to_string(bad) + " has a non-finite coordinate (NaN or Inf)");
  }
  result.mesh.V *= result.scale;
  result.report = validate_mesh(result.mesh, path);  // welds by position, in metres
  check_size(result.mesh, result.scale, result.report.warnings);
  return result;
}

}  // namespace grasp_tool
