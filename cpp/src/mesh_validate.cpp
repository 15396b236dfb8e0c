// Validation and repair of triangle meshes: weld by position, drop index-degenerate and
// duplicate faces, make the winding consistent and outward, find boundary and non-manifold
// edges. Each step is linear or n log n; nothing here depends on the file format.
#include "grasp_tool/mesh.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <string>
#include <vector>

namespace grasp_tool {
namespace {

[[noreturn]] void fail(const std::string& name, const std::string& what) {
  throw MeshError(name + ": " + what);
}

std::uint64_t bits(double x) {
  if (x == 0.0) x = 0.0;  // -0.0 and 0.0 are the same position
  std::uint64_t u;
  std::memcpy(&u, &x, sizeof u);
  return u;
}

std::uint64_t mix(std::uint64_t h) {  // splitmix64 finaliser
  h ^= h >> 30;
  h *= 0xbf58476d1ce4e5b9ULL;
  h ^= h >> 27;
  h *= 0x94d049bb133111ebULL;
  h ^= h >> 31;
  return h;
}

// Open-addressing table from exact positions to the first vertex holding them.
// remap[v] is the representative of v (the lowest index with the same position).
int weld_by_position(const Eigen::Matrix3Xd& V, std::vector<int>& remap) {
  const int n = static_cast<int>(V.cols());
  std::size_t cap = 16;
  while (cap < 2 * static_cast<std::size_t>(n)) cap <<= 1;
  std::vector<int> table(cap, -1);
  remap.resize(n);
  int merged = 0;
  for (int v = 0; v < n; ++v) {
    const std::uint64_t bx = bits(V(0, v)), by = bits(V(1, v)), bz = bits(V(2, v));
    std::size_t h = mix(bx ^ mix(by ^ mix(bz))) & (cap - 1);
    for (;;) {
      const int w = table[h];
      if (w < 0) {
        table[h] = v;
        remap[v] = v;
        break;
      }
      if (bits(V(0, w)) == bx && bits(V(1, w)) == by && bits(V(2, w)) == bz) {
        remap[v] = w;
        ++merged;
        break;
      }
      h = (h + 1) & (cap - 1);
    }
  }
  return merged;
}

// Stable counting sort of items 0..n-1 by key(i) in [0, range), then insertion sort of each
// bucket by `less` (stable too): linear for meshes, whose buckets (the faces around one
// vertex) hold a handful of items.
template <class Key, class Less>
std::vector<int> bucket_order(int n, int range, Key key, Less less) {
  std::vector<int> start(static_cast<std::size_t>(range) + 1, 0);
  for (int i = 0; i < n; ++i) ++start[key(i) + 1];
  for (int b = 0; b < range; ++b) start[b + 1] += start[b];
  std::vector<int> order(n), fill(start.begin(), start.end() - 1);
  for (int i = 0; i < n; ++i) order[fill[key(i)]++] = i;
  for (int b = 0; b < range; ++b)
    for (int i = start[b] + 1; i < start[b + 1]; ++i) {
      const int x = order[i];
      int j = i;
      for (; j > start[b] && less(x, order[j - 1]); --j) order[j] = order[j - 1];
      order[j] = x;
    }
  return order;
}

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

// Six times the signed volume of the cone from `ref` over the faces `fs`.
double signed_volume6(const Mesh& m, const std::vector<int>& fs, const Eigen::Vector3d& ref) {
  double s = 0.0;
  for (int f : fs) {
    const Eigen::Vector3d a = m.V.col(m.F(0, f)) - ref, b = m.V.col(m.F(1, f)) - ref,
                          c = m.V.col(m.F(2, f)) - ref;
    s += a.dot(b.cross(c));
  }
  return s;
}

std::string plural(long n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

}  // namespace

MeshReport validate_mesh(Mesh& mesh, const std::string& name) {
  MeshReport rep;
  const long nv0 = mesh.V.cols(), nf0 = mesh.F.cols();
  if (nf0 == 0) fail(name, "holds no triangles");
  if (!mesh.V.allFinite()) {
    long bad = 0;
    while (mesh.V.col(bad).allFinite()) ++bad;
    fail(name, "vertex " + std::to_string(bad) + " has a non-finite coordinate (NaN or Inf)");
  }
  for (long f = 0; f < nf0; ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.F(k, f) < 0 || mesh.F(k, f) >= nv0)
        fail(name, "face " + std::to_string(f) + " refers to vertex " +
                       std::to_string(mesh.F(k, f)) + " but there are " +
                       std::to_string(nv0) + " vertices");

  // 1. Weld by exact position (STL and UV-seamed OBJ store one vertex per corner).
  std::vector<int> remap;
  weld_by_position(mesh.V, remap);

  // 2. Faces on welded vertices; drop repeated-vertex faces and duplicates (same vertex set).
  Eigen::Matrix3Xi F(3, nf0);
  long nf = 0;
  {
    for (long f = 0; f < nf0; ++f) {
      int a = remap[mesh.F(0, f)], b = remap[mesh.F(1, f)], c = remap[mesh.F(2, f)];
      if (a == b || b == c || a == c) {
        ++rep.degenerate_faces;
        continue;
      }
      F.col(nf++) << a, b, c;
    }
    // Duplicates: order faces by their sorted vertex triple, keep the first of each run.
    std::vector<std::array<int, 3>> tri(nf);
    for (long f = 0; f < nf; ++f) {
      tri[f] = {F(0, f), F(1, f), F(2, f)};
      std::sort(tri[f].begin(), tri[f].end());
    }
    const std::vector<int> order = bucket_order(
        static_cast<int>(nf), static_cast<int>(nv0), [&](int f) { return tri[f][0]; },
        [&](int a, int b) { return tri[a] < tri[b]; });
    std::vector<char> keep(nf, 1);
    for (long i = 1; i < nf; ++i)
      if (tri[order[i]] == tri[order[i - 1]]) {
        keep[order[i]] = 0;
        ++rep.duplicate_faces;
      }
    long w = 0;
    for (long f = 0; f < nf; ++f)
      if (keep[f]) F.col(w++) = F.col(f);
    nf = w;
    F.conservativeResize(3, nf);
  }
  if (nf == 0) fail(name, "has no triangle with three distinct vertices (zero area)");

  // 3. Compact the vertices: referenced representatives only, in their original order.
  {
    std::vector<int> newid(nv0, -1);
    for (long f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) newid[F(k, f)] = 0;
    int nv = 0;
    for (long v = 0; v < nv0; ++v)
      if (newid[v] == 0) newid[v] = nv++;
    Eigen::Matrix3Xd V(3, nv);
    for (long v = 0; v < nv0; ++v)
      if (newid[v] >= 0) V.col(newid[v]) = mesh.V.col(v);
    for (long f = 0; f < nf; ++f)
      for (int k = 0; k < 3; ++k) F(k, f) = newid[F(k, f)];
    rep.welded_vertices = static_cast<int>(nv0 - nv);
    mesh.V = std::move(V);
    mesh.F = std::move(F);
  }

  // 4. Edges: group the 3 nf half-edges by undirected key; runs of equal keys are one edge.
  const int nv_compact = static_cast<int>(mesh.V.cols());
  struct HalfEdge {
    std::uint64_t key;
    int face;
    bool forward;  // stored as (lo, hi) in the face's winding
  };
  std::vector<HalfEdge> he(3 * nf);
  for (long f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = mesh.F(k, f), b = mesh.F((k + 1) % 3, f);
      const std::uint32_t lo = std::min(a, b), hi = std::max(a, b);
      he[3 * f + k] = {(std::uint64_t(lo) << 32) | hi, static_cast<int>(f), a < b};
    }
  {
    // Runs of equal keys: bucket by the lower vertex, then by the upper one (face order kept).
    const std::vector<int> order = bucket_order(
        static_cast<int>(he.size()), nv_compact,
        [&](int i) { return static_cast<int>(he[i].key >> 32); },
        [&](int i, int j) { return (he[i].key & 0xffffffffu) < (he[j].key & 0xffffffffu); });
    std::vector<HalfEdge> sorted(he.size());
    for (std::size_t i = 0; i < he.size(); ++i) sorted[i] = he[order[i]];
    he.swap(sorted);
  }
  // Adjacency across manifold edges: (neighbour, same_direction) per face, up to 3.
  std::vector<std::array<int, 3>> nbr(nf, {-1, -1, -1});
  std::vector<std::array<char, 3>> same(nf, {0, 0, 0});
  std::vector<int> nn(nf, 0);
  UnionFind uf(static_cast<int>(nf));
  for (std::size_t i = 0; i < he.size();) {
    std::size_t j = i;
    while (j < he.size() && he[j].key == he[i].key) ++j;
    const std::size_t run = j - i;
    if (run == 1) {
      ++rep.boundary_edges;
    } else if (run == 2) {
      const HalfEdge &x = he[i], &y = he[i + 1];
      const bool sd = x.forward == y.forward;
      if (nn[x.face] < 3 && nn[y.face] < 3) {
        nbr[x.face][nn[x.face]] = y.face;
        same[x.face][nn[x.face]++] = sd;
        nbr[y.face][nn[y.face]] = x.face;
        same[y.face][nn[y.face]++] = sd;
      }
      uf.unite(x.face, y.face);
    } else {
      ++rep.nonmanifold_edges;
      // Over pointers: indexing he[k] here makes GCC 14 warn of an impossible 2^60-th
      // iteration (-Waggressive-loop-optimizations).
      for (const HalfEdge* e = he.data() + i + 1; e != he.data() + j; ++e) uf.unite(he[i].face, e->face);
    }
    i = j;
  }

  // 5. Consistent winding by breadth-first search over manifold edges: a neighbour must run
  //    the shared edge the other way. Per patch, flip the minority.
  std::vector<signed char> flip(nf, -1);
  std::vector<int> queue;
  queue.reserve(nf);
  int conflicts = 0;
  for (long s = 0; s < nf; ++s) {
    if (flip[s] >= 0) continue;
    queue.clear();
    queue.push_back(static_cast<int>(s));
    flip[s] = 0;
    long flipped = 0;
    for (std::size_t q = 0; q < queue.size(); ++q) {
      const int f = queue[q];
      for (int k = 0; k < nn[f]; ++k) {
        const int g = nbr[f][k];
        const signed char want = static_cast<signed char>(flip[f] ^ same[f][k]);
        if (flip[g] < 0) {
          flip[g] = want;
          flipped += want;
          queue.push_back(g);
        } else if (flip[g] != want) {
          ++conflicts;  // counted from both sides
        }
      }
    }
    if (2 * flipped > static_cast<long>(queue.size()))
      for (int f : queue) flip[f] ^= 1;
  }
  conflicts /= 2;
  for (long f = 0; f < nf; ++f)
    if (flip[f]) {
      std::swap(mesh.F(1, f), mesh.F(2, f));
      ++rep.flipped_faces;
    }

  // 6. Outward: per component, positive signed volume, unless the component lies inside
  //    another one's bounding box (a cavity keeps the orientation the file gave it).
  std::vector<int> comp_of(nf);
  std::vector<int> roots;
  for (long f = 0; f < nf; ++f) {
    comp_of[f] = uf.find(static_cast<int>(f));
    if (comp_of[f] == f) roots.push_back(static_cast<int>(f));
  }
  rep.components = static_cast<int>(roots.size());
  std::vector<int> index_of(nf, -1);
  for (std::size_t c = 0; c < roots.size(); ++c) index_of[roots[c]] = static_cast<int>(c);
  std::vector<std::vector<int>> faces_of(roots.size());
  for (long f = 0; f < nf; ++f) faces_of[index_of[comp_of[f]]].push_back(static_cast<int>(f));
  std::vector<Eigen::AlignedBox3d> box(roots.size());
  for (std::size_t c = 0; c < roots.size(); ++c)
    for (int f : faces_of[c])
      for (int k = 0; k < 3; ++k) box[c].extend(mesh.V.col(mesh.F(k, f)));
  long reversed = 0;
  for (std::size_t c = 0; c < roots.size(); ++c) {
    bool inside_other = false;
    for (std::size_t d = 0; d < roots.size() && !inside_other; ++d)
      inside_other = d != c && box[d].contains(box[c]) && !box[c].contains(box[d]);
    if (inside_other) continue;
    if (signed_volume6(mesh, faces_of[c], box[c].center()) < 0) {
      for (int f : faces_of[c]) std::swap(mesh.F(1, f), mesh.F(2, f));
      reversed += static_cast<long>(faces_of[c].size());
    }
  }

  // 7. Area; zero-area faces with distinct vertices stay (they keep the surface closed) but
  //    carry no weight anywhere.
  long slivers = 0;
  for (long f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = mesh.V.col(mesh.F(0, f)), b = mesh.V.col(mesh.F(1, f)),
                          c = mesh.V.col(mesh.F(2, f));
    const double a2 = (b - a).cross(c - a).norm();
    const double l2 = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(),
                                (a - c).squaredNorm()});
    if (a2 <= 1e-12 * l2) ++slivers;
    rep.area += 0.5 * a2;
  }
  if (!(rep.area > 0.0) || slivers == nf)
    fail(name, "every triangle has zero area (collinear vertices)");

  rep.closed = rep.boundary_edges == 0 && rep.nonmanifold_edges == 0 && conflicts == 0;
  auto& w = rep.warnings;
  if (rep.degenerate_faces)
    w.push_back(plural(rep.degenerate_faces, "degenerate face", "degenerate faces") +
                " (a repeated vertex) removed");
  if (rep.duplicate_faces)
    w.push_back(plural(rep.duplicate_faces, "duplicate face", "duplicate faces") + " removed");
  if (slivers)
    w.push_back(plural(slivers, "zero-area face", "zero-area faces") +
                " (collinear vertices) kept so the surface stays closed; they are never sampled");
  if (rep.flipped_faces)
    w.push_back("inconsistent winding: " + plural(rep.flipped_faces, "face", "faces") +
                " re-wound to agree with their neighbours");
  if (conflicts)
    w.push_back("non-orientable surface: " + plural(conflicts, "edge", "edges") +
                " join faces whose winding cannot agree");
  if (reversed)
    w.push_back("faces were wound inward (negative volume): " +
                plural(reversed, "face", "faces") + " reversed to face outward");
  if (rep.boundary_edges)
    w.push_back("open boundary: " + plural(rep.boundary_edges, "edge", "edges") +
                " belong to one face only, so the surface is not closed");
  if (rep.nonmanifold_edges)
    w.push_back("non-manifold: " + plural(rep.nonmanifold_edges, "edge is", "edges are") +
                " shared by more than two faces");
  return rep;
}

}  // namespace grasp_tool
