// Reading mesh files through assimp: every mesh of the scene with its node transform, welded
// and validated afterwards (mesh_validate.cpp). Works with assimp 5.2 (Debian 12) and 5.4
// (Debian 13): only API present in both is used. assimp runs in a forked child (POSIX) so
// that a crash or hang on a corrupt file becomes a MeshError.
#include "grasp_tool/mesh.hpp"

#include "mesh_weld.hpp"

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Core>
#include <Eigen/LU>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <system_error>
#include <vector>

namespace grasp_tool {
namespace {

namespace fs = std::filesystem;

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw MeshError(path + ": " + what);
}

Eigen::Matrix4d to_eigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d r;
  r << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2,
      m.d3, m.d4;
  return r;
}

// Counts what the scene holds below `node` so the arrays are allocated once.
void count(const aiScene& scene, const aiNode& node, long& nv, long& nf) {
  for (unsigned i = 0; i < node.mNumMeshes; ++i) {
    if (node.mMeshes[i] >= scene.mNumMeshes) continue;
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[i]];
    nv += mesh.mNumVertices;
    nf += mesh.mNumFaces;
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c)
    if (node.mChildren[c]) count(scene, *node.mChildren[c], nv, nf);
}

// Appends the triangles of every mesh below `node`, transformed by the accumulated node
// transform. Points and lines are skipped; indices are checked (a malformed file must not
// make us read out of bounds).
void collect(const aiScene& scene, const aiNode& node, const Eigen::Matrix4d& parent,
             const std::string& path, Mesh& out, long& nv, long& nf, int depth) {
  if (depth > 1000) fail(path, "scene graph deeper than 1000 nodes (a cycle?)");
  const Eigen::Matrix4d T = parent * to_eigen(node.mTransformation);
  const Eigen::Matrix3d A = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d b = T.topRightCorner<3, 1>();
  const bool mirrored = A.determinant() < 0;  // a reflection flips the winding
  for (unsigned i = 0; i < node.mNumMeshes; ++i) {
    if (node.mMeshes[i] >= scene.mNumMeshes) fail(path, "a node refers to a missing mesh");
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[i]];
    const long base = nv;
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D& p = mesh.mVertices[v];
      out.V.col(nv++) = A * Eigen::Vector3d(p.x, p.y, p.z) + b;
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;
      int idx[3];
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= mesh.mNumVertices) fail(path, "a face index is out of range");
        idx[k] = static_cast<int>(base + face.mIndices[k]);
      }
      if (mirrored) std::swap(idx[1], idx[2]);
      out.F.col(nf++) << idx[0], idx[1], idx[2];
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c)
    if (node.mChildren[c]) collect(scene, *node.mChildren[c], T, path, out, nv, nf, depth + 1);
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

// Everything assimp does: the scene's triangles with node transforms, one vertex per
// assimp vertex (welding comes later).
Mesh read_scene(const std::string& path, const std::string& ext) {
  Assimp::Importer importer;
  // Keep the axes of the file (docs/conventions.md: "axes as in the mesh file").
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  // Only positions are needed: dropping the rest keeps assimp from doing work on them.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS,
                              aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                  aiComponent_COLORS | aiComponent_TEXCOORDS |
                                  aiComponent_BONEWEIGHTS | aiComponent_ANIMATIONS |
                                  aiComponent_TEXTURES | aiComponent_LIGHTS |
                                  aiComponent_CAMERAS | aiComponent_MATERIALS);
  // Welding by position is ours (validate_mesh), across meshes too; assimp only triangulates.
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_RemoveComponent);
  if (!scene) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "unknown reason";
    fail(path, "cannot be read as '" + ext + "' (assimp: " + why + ")");
  }
  if (!scene->mRootNode) fail(path, "the file holds no scene");

  long nv = 0, nf = 0;
  count(*scene, *scene->mRootNode, nv, nf);
  if (nv > std::numeric_limits<int>::max() / 2 || nf > std::numeric_limits<int>::max() / 2)
    fail(path, "too many vertices or faces for 32-bit indices");
  Mesh mesh;
  mesh.V.resize(3, nv);
  mesh.F.resize(3, nf);
  long v = 0, f = 0;
  collect(*scene, *scene->mRootNode, Eigen::Matrix4d::Identity(), path, mesh, v, f, 0);
  mesh.V.conservativeResize(3, v);
  mesh.F.conservativeResize(3, f);
  if (f == 0)
    fail(path, "holds no triangles (" + std::to_string(scene->mNumMeshes) +
                   " meshes, none with faces of three or more vertices)");
  return mesh;
}

// assimp can crash or hang on corrupt files (found here: a segfault on a truncated binary
// PLY, an assertion abort in its triangulation on a truncated OFF, an endless loop on a PLY
// header without end_header). So it runs in a forked child that only reads the file and
// sends the arrays back through a pipe; the parent turns a crash, a hang or a garbled reply
// into a MeshError. The child touches no Python state and leaves with _exit.
bool write_all(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

[[noreturn]] void child_main(int fd, const std::string& path, const std::string& ext) {
  std::uint8_t status = 1;
  std::string message;
  Mesh mesh;
  std::int64_t welded = 0;
  try {
    mesh = read_scene(path, ext);
    welded = detail::weld_vertices(mesh);  // a third of the data to send for STL
    status = 0;
  } catch (const std::exception& e) {
    message = e.what();
  } catch (...) {
    message = path + ": the mesh reader failed with an unknown exception";
  }
  bool ok = write_all(fd, &status, 1);
  if (status == 0) {
    const std::int64_t nv = mesh.V.cols(), nf = mesh.F.cols();
    ok = ok && write_all(fd, &welded, sizeof welded) && write_all(fd, &nv, sizeof nv) &&
         write_all(fd, &nf, sizeof nf) &&
         write_all(fd, mesh.V.data(), sizeof(double) * 3 * nv) &&
         write_all(fd, mesh.F.data(), sizeof(int) * 3 * nf);
  } else {
    const std::uint64_t n = message.size();
    ok = ok && write_all(fd, &n, sizeof n) && write_all(fd, message.data(), n);
  }
  ::_exit(ok ? 0 : 3);
}

// The scene read in this process, welded; `welded` gets the number of merged vertices.
Mesh read_welded(const std::string& path, const std::string& ext, int& welded) {
  Mesh mesh = read_scene(path, ext);
  welded = detail::weld_vertices(mesh);
  return mesh;
}

Mesh read_isolated(const std::string& path, const std::string& ext, double timeout,
                   int& welded) {
  int fds[2];
  if (::pipe(fds) != 0) return read_welded(path, ext, welded);  // no isolation possible
#ifdef F_SETPIPE_SZ
  ::fcntl(fds[0], F_SETPIPE_SZ, 1 << 20);  // fewer wake-ups for a large reply
#endif
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return read_welded(path, ext, welded);
  }
  if (pid == 0) {
    ::close(fds[0]);
    child_main(fds[1], path, ext);
  }
  ::close(fds[1]);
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
    if (n <= 0) break;  // EOF: the child is done (or dead)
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

  // Parse the reply.
  std::size_t at = 0;
  auto take = [&](void* out, std::size_t n) {
    if (buf.size() - at < n) fail(path, "the mesh reader stopped before sending the mesh");
    std::memcpy(out, buf.data() + at, n);
    at += n;
  };
  std::uint8_t status = 0;
  take(&status, 1);
  if (status != 0) {
    std::uint64_t n = 0;
    take(&n, sizeof n);
    if (n > buf.size()) fail(path, "the mesh reader sent a garbled error");
    std::string message(n, '\0');
    take(message.data(), n);
    throw MeshError(message);
  }
  std::int64_t nv = 0, nf = 0, merged = 0;
  take(&merged, sizeof merged);
  welded = static_cast<int>(merged);
  take(&nv, sizeof nv);
  take(&nf, sizeof nf);
  if (nv < 0 || nf < 0 || static_cast<std::uint64_t>(nv) > buf.size() ||
      static_cast<std::uint64_t>(nf) > buf.size())
    fail(path, "the mesh reader sent garbled sizes");
  Mesh mesh;
  mesh.V.resize(3, nv);
  mesh.F.resize(3, nf);
  take(mesh.V.data(), sizeof(double) * 3 * static_cast<std::size_t>(nv));
  take(mesh.F.data(), sizeof(int) * 3 * static_cast<std::size_t>(nf));
  return mesh;
}

}  // namespace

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

  if (ext.empty()) fail(path, "has no file extension, so its format is unknown");
  {
    Assimp::Importer importer;
    if (!importer.IsExtensionSupported(ext))
      fail(path, "unknown mesh format '" + ext +
                     "' (assimp reads e.g. .obj .stl .ply .off .glb .gltf .dae .3mf .fbx)");
  }
  if (!(options.timeout > 0.0))
    throw std::invalid_argument("load_mesh: timeout must be > 0 s, got " +
                                std::to_string(options.timeout));
  int welded = 0;
  result.mesh = options.isolate && !trusted ? read_isolated(path, ext, options.timeout, welded)
                                            : read_welded(path, ext, welded);

  if (!result.mesh.V.allFinite()) {
    long bad = 0;
    for (; bad < result.mesh.V.cols(); ++bad)
      if (!result.mesh.V.col(bad).allFinite()) break;
    fail(path, "vertex " + std::to_string(bad) + " has a non-finite coordinate (NaN or Inf)");
  }
  result.mesh.V *= result.scale;
  result.report = validate_mesh(result.mesh, path);
  result.report.welded_vertices += welded;
  check_size(result.mesh, result.scale, result.report.warnings);
  return result;
}

}  // namespace grasp_tool
