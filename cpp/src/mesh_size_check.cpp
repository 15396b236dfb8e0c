// check_declared_sizes: the counts and lengths a PLY, OFF or GLB file declares, against the
// bytes it has, and the face indices of an ASCII OFF against its vertex count.
#include "mesh_size_check.hpp"

#include "grasp_tool/mesh.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

namespace grasp_tool::detail {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw MeshError(path + ": " + what);
}

bool parse_count(const std::string& s, unsigned long long& out) {
  if (s.empty() || s[0] == '-' || s[0] == '+') return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtoull(s.c_str(), &end, 10);
  return errno == 0 && end && *end == '\0';
}

// Bytes one value of a PLY scalar type takes in a binary file (0: not a type name).
int ply_type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

// Each element of a PLY takes at least its scalar properties' bytes (binary; a list at
// least its count) or two characters per property (ASCII: a digit and a separator).
void check_ply(const std::string& path, std::uintmax_t size) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  bool binary = false;
  struct Element {
    std::string name;
    unsigned long long count = 0;
    unsigned long long min_bytes = 0;
  };
  std::vector<Element> elements;
  std::uintmax_t header = 0;
  while (std::getline(in, line)) {
    header += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::string key;
    words >> key;
    if (key == "end_header") break;
    if (key == "format") {
      std::string f;
      words >> f;
      binary = f.rfind("binary", 0) == 0;
    } else if (key == "element") {
      Element e;
      std::string count;
      words >> e.name >> count;
      if (!parse_count(count, e.count)) return;  // assimp's own message is clear enough
      elements.push_back(e);
    } else if (key == "property" && !elements.empty()) {
      std::string type;
      words >> type;
      if (type == "list") words >> type;  // the count's type: a list holds at least that
      elements.back().min_bytes += binary ? std::max(ply_type_size(type), 1) : 2;
    }
    if (header > (1u << 20)) return;  // no end_header in 1 MB: check_ply_header says so
  }
  const std::uintmax_t body = size > header ? size - header : 0;
  std::uintmax_t need = 0;  // bytes the elements so far take at least
  for (const Element& e : elements) {
    const unsigned long long per = e.min_bytes;
    if (per == 0) continue;  // an element without properties takes no bytes
    if (e.count > (body - need) / per)
      fail(path, "the PLY header declares " + std::to_string(e.count) + " " + e.name +
                     " elements (at least " + std::to_string(per) + " bytes each) but the file "
                     "has only " + std::to_string(body) + " bytes after its header (truncated "
                     "or corrupt)");
    need += e.count * per;
  }
}

// The next line that is neither blank nor a comment, split into words; false at the end.
bool next_words(std::istream& in, std::vector<std::string>& words) {
  std::string line;
  while (std::getline(in, line)) {
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream s(line);
    words.clear();
    for (std::string w; s >> w;) words.push_back(w);
    if (!words.empty()) return true;
  }
  return false;
}

// ASCII OFF ([ST][C][N]OFF, one vertex or face per line): counts against the file's size
// (a vertex line takes at least 6 bytes, "0 0 0\n", a face line 8), then every face index.
void check_off(const std::string& path, std::uintmax_t size) {
  std::ifstream in(path, std::ios::binary);
  std::vector<std::string> w;
  if (!next_words(in, w)) return;
  std::size_t first = 0;
  const std::string& key = w[0];
  if (key.size() >= 3 && key.compare(key.size() - 3, 3, "OFF") == 0) {
    if (key.find('n') != std::string::npos || key.find('4') != std::string::npos) return;
    if (w.size() > 1 && w[1] == "BINARY") return;
    first = 1;
  }
  if (w.size() <= first) {  // the counts are on their own line
    if (!next_words(in, w)) return;
    first = 0;
  }
  unsigned long long nv = 0, nf = 0;
  if (w.size() < first + 2 || !parse_count(w[first], nv) || !parse_count(w[first + 1], nf))
    return;  // not counts: assimp's parser reports it
  if (nv > size / 6 || nf > size / 8 || 6 * nv + 8 * nf > size)
    fail(path, "the OFF header declares " + std::to_string(nv) + " vertices and " +
                   std::to_string(nf) + " faces, more than a file of " + std::to_string(size) +
                   " bytes can hold (truncated or corrupt)");
  for (unsigned long long i = 0; i < nv; ++i)
    if (!next_words(in, w))
      fail(path, "truncated OFF: the header declares " + std::to_string(nv) +
                     " vertices, the file has " + std::to_string(i));
  for (unsigned long long f = 0; f < nf; ++f) {
    if (!next_words(in, w))
      fail(path, "truncated OFF: the header declares " + std::to_string(nf) +
                     " faces, the file has " + std::to_string(f));
    unsigned long long k = 0;
    if (!parse_count(w[0], k) || w.size() < k + 1) return;  // assimp reports the syntax
    for (unsigned long long j = 1; j <= k; ++j) {
      unsigned long long idx = 0;
      if (!parse_count(w[j], idx) || idx >= nv)
        fail(path, "OFF face " + std::to_string(f + 1) + " refers to vertex index " + w[j] +
                       ", but the file declares " + std::to_string(nv) +
                       " vertices (indices count from 0)");
    }
  }
}

std::uint32_t u32(const unsigned char* p) {
  std::uint32_t v = 0;
  std::memcpy(&v, p, 4);  // little-endian, as the format says (and x86/ARM are)
  return v;
}

// Binary glTF: "glTF", version, total length; version 2 then chunks of (length, type, data).
void check_glb(const std::string& path, std::uintmax_t size) {
  std::ifstream in(path, std::ios::binary);
  unsigned char head[12] = {};
  in.read(reinterpret_cast<char*>(head), sizeof head);
  if (in.gcount() < 12 || std::memcmp(head, "glTF", 4) != 0)
    fail(path, "cannot be read as '.glb': not a binary glTF (GLB) file (it does not start with "
               "'glTF')");
  const std::uint32_t version = u32(head + 4), length = u32(head + 8);
  if (length > size)
    fail(path, "truncated or corrupt GLB: its header declares " + std::to_string(length) +
                   " bytes but the file has " + std::to_string(size));
  if (version != 2) return;
  std::uintmax_t at = 12;
  while (at + 8 <= length) {
    unsigned char chunk[8];
    in.seekg(static_cast<std::streamoff>(at));
    in.read(reinterpret_cast<char*>(chunk), 8);
    if (in.gcount() < 8) break;
    const std::uint32_t n = u32(chunk);
    if (n > length - at - 8)
      fail(path, "truncated or corrupt GLB: chunk at byte " + std::to_string(at) + " declares " +
                     std::to_string(n) + " bytes but only " + std::to_string(length - at - 8) +
                     " follow it");
    at += 8 + n;
  }
}

}  // namespace

void check_declared_sizes(const std::string& path, const std::string& ext, std::uintmax_t size) {
  if (ext == ".ply") check_ply(path, size);
  else if (ext == ".off") check_off(path, size);
  else if (ext == ".glb") check_glb(path, size);
}

}  // namespace grasp_tool::detail
