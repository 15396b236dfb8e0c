// The reader's reply through the pipe (layout in mesh_reply.hpp).
#include "mesh_reply.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>

namespace grasp_tool::detail {
namespace {

constexpr char kMagic[4] = {'G', 'T', 'M', 'R'};
constexpr std::uint8_t kVersion = 1;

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

bool write_header(int fd, std::uint8_t status) {
  return write_all(fd, kMagic, sizeof kMagic) && write_all(fd, &kVersion, 1) &&
         write_all(fd, &status, 1);
}

}  // namespace

bool write_mesh_reply(int fd, const Mesh& mesh) {
  const std::int64_t nv = mesh.V.cols(), nf = mesh.F.cols();
  return write_header(fd, 0) && write_all(fd, &nv, sizeof nv) && write_all(fd, &nf, sizeof nf) &&
         write_all(fd, mesh.V.data(), sizeof(double) * 3 * static_cast<std::size_t>(nv)) &&
         write_all(fd, mesh.F.data(), sizeof(int) * 3 * static_cast<std::size_t>(nf));
}

bool write_error_reply(int fd, const std::string& message) {
  const std::uint64_t n = message.size();
  return write_header(fd, 1) && write_all(fd, &n, sizeof n) &&
         write_all(fd, message.data(), message.size());
}

Mesh parse_mesh_reply(const std::vector<char>& reply, const std::string& path) {
  std::size_t at = 0;
  auto fail = [&](const std::string& what) -> void { throw MeshError(path + ": " + what); };
  auto take = [&](void* out, std::size_t n) {
    if (reply.size() - at < n) fail("the mesh reader stopped before sending the mesh");
    std::memcpy(out, reply.data() + at, n);
    at += n;
  };
  char magic[4];
  std::uint8_t version = 0, status = 0;
  take(magic, sizeof magic);
  take(&version, 1);
  if (std::memcmp(magic, kMagic, sizeof magic) != 0 || version != kVersion)
    fail("the mesh reader sent a garbled reply (not a grasp_tool_mesh_reader of this version?)");
  take(&status, 1);
  if (status != 0) {
    std::uint64_t n = 0;
    take(&n, sizeof n);
    if (n > reply.size()) fail("the mesh reader sent a garbled error");
    std::string message(n, '\0');
    take(message.data(), n);
    throw MeshError(message);
  }
  std::int64_t nv = 0, nf = 0;
  take(&nv, sizeof nv);
  take(&nf, sizeof nf);
  if (nv < 0 || nf < 0 || static_cast<std::uint64_t>(nv) > reply.size() ||
      static_cast<std::uint64_t>(nf) > reply.size())
    fail("the mesh reader sent garbled sizes");
  Mesh mesh;
  mesh.V.resize(3, nv);
  mesh.F.resize(3, nf);
  take(mesh.V.data(), sizeof(double) * 3 * static_cast<std::size_t>(nv));
  take(mesh.F.data(), sizeof(int) * 3 * static_cast<std::size_t>(nf));
  if (at != reply.size()) fail("the mesh reader sent more than the mesh");
  return mesh;
}

}  // namespace grasp_tool::detail
