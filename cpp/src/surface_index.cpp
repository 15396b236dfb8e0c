// Nearest point of a mesh: a bounding-volume tree of axis-aligned boxes over the triangles
// (median split of the centroids along the longest axis, up to kLeafSize triangles a leaf),
// searched depth first, nearer child first, pruning boxes farther than the best distance.
#include "grasp_tool/surface_index.hpp"

#include "check.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

namespace grasp_tool {

namespace {

constexpr int kLeafSize = 4;
constexpr int kMaxDepth = 60;  // median splits: depth ~ log2(F / kLeafSize); far below this

/// Squared distance from p to the box [lo, hi].
double box_distance2(const Eigen::Vector3d& p, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double below = static_cast<double>(lo[k]) - p[k];
    const double above = p[k] - static_cast<double>(hi[k]);
    // At most one of the two is positive (lo <= hi): the same value as max(below, above, 0).
    const double d = below > 0 ? below : (above > 0 ? above : 0.0);
    d2 += d * d;
  }
  return d2;
}

}  // namespace

Eigen::Vector3d closest_point_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                          const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

SurfaceIndex::SurfaceIndex(const Mesh& mesh) {
  const Eigen::Index nf = mesh.F.cols(), nv = mesh.V.cols();
  if (nf < 1) detail::fail("mesh.F", "at least one triangle", "3 x 0");
  if (!mesh.V.allFinite()) detail::fail("mesh.V", "finite coordinates", "NaN or Inf");
  if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= nv)
    detail::fail("mesh.F", "vertex indices in [0, " + std::to_string(nv) + ")",
                 std::to_string(mesh.F.minCoeff()) + ".." + std::to_string(mesh.F.maxCoeff()));
  face_.resize(static_cast<std::size_t>(nf));
  std::iota(face_.begin(), face_.end(), 0);
  centroids_.resize(static_cast<std::size_t>(nf));
  for (Eigen::Index f = 0; f < nf; ++f)
    centroids_[static_cast<std::size_t>(f)] =
        (mesh.V.col(mesh.F(0, f)) + mesh.V.col(mesh.F(1, f)) + mesh.V.col(mesh.F(2, f))) / 3.0;
  a_ = mesh.V(Eigen::all, mesh.F.row(0));
  b_ = mesh.V(Eigen::all, mesh.F.row(1));
  c_ = mesh.V(Eigen::all, mesh.F.row(2));
  nodes_.reserve(static_cast<std::size_t>(2 * (nf / kLeafSize + 1)));
  nodes_.emplace_back();
  build(0, 0, static_cast<int>(nf), 0);
  // Store the triangles in leaf order, so a leaf's triangles are contiguous.
  Eigen::Matrix3Xd a(3, nf), b(3, nf), c(3, nf);
  inward_.resize(3, nf);
  for (Eigen::Index k = 0; k < nf; ++k) {
    const int f = face_[static_cast<std::size_t>(k)];
    a.col(k) = a_.col(f);
    b.col(k) = b_.col(f);
    c.col(k) = c_.col(f);
    // Counter-clockwise seen from outside: (b - a) x (c - a) points out.
    const Eigen::Vector3d out = (b.col(k) - a.col(k)).cross(c.col(k) - a.col(k));
    const double len = out.norm();
    inward_.col(k) = len > 0 ? Eigen::Vector3d(-out / len) : Eigen::Vector3d::Zero();
  }
  a_.swap(a);
  b_.swap(b);
  c_.swap(c);
  pseudo_normals(mesh);
  centroids_.clear();
  centroids_.shrink_to_fit();
}

void SurfaceIndex::build(int self, int begin, int end, int depth) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo, clo = lo, chi = hi;
  for (int k = begin; k < end; ++k) {
    const int f = face_[static_cast<std::size_t>(k)];
    lo = lo.cwiseMin(a_.col(f)).cwiseMin(b_.col(f)).cwiseMin(c_.col(f));
    hi = hi.cwiseMax(a_.col(f)).cwiseMax(b_.col(f)).cwiseMax(c_.col(f));
    clo = clo.cwiseMin(centroids_[static_cast<std::size_t>(f)]);
    chi = chi.cwiseMax(centroids_[static_cast<std::size_t>(f)]);
  }
  {
    // Float boxes, rounded outwards so they contain every double corner.
    Node& node = nodes_[static_cast<std::size_t>(self)];
    for (int k = 0; k < 3; ++k) {
      node.lo[k] = std::nextafter(static_cast<float>(lo[k]), -std::numeric_limits<float>::infinity());
      node.hi[k] = std::nextafter(static_cast<float>(hi[k]), std::numeric_limits<float>::infinity());
    }
    if (end - begin <= kLeafSize || depth >= kMaxDepth) {
      node.first = begin;
      node.count = end - begin;
      return;
    }
  }
  int axis = 0;
  (chi - clo).maxCoeff(&axis);
  const int mid = begin + (end - begin) / 2;
  std::nth_element(face_.begin() + begin, face_.begin() + mid, face_.begin() + end, [&](int x, int y) {
    return centroids_[static_cast<std::size_t>(x)][axis] < centroids_[static_cast<std::size_t>(y)][axis];
  });
  const int left = static_cast<int>(nodes_.size());  // the children are consecutive
  nodes_.emplace_back();
  nodes_.emplace_back();
  nodes_[static_cast<std::size_t>(self)].first = left;
  nodes_[static_cast<std::size_t>(self)].count = 0;
  build(left, begin, mid, depth + 1);
  build(left + 1, mid, end, depth + 1);
}

void SurfaceIndex::pseudo_normals(const Mesh& mesh) {
  // Angle-weighted vertex normals and edge normals (the mean of the two faces), so that a
  // point on an edge or a vertex gets one normal whichever of its faces the search met first
  // (Baerentzen and Aanaes, "Signed distance computation using the angle weighted
  // pseudonormal", IEEE TVCG 11(3), 2005).
  const Eigen::Index nf = mesh.F.cols();
  Eigen::Matrix3Xd vertex = Eigen::Matrix3Xd::Zero(3, mesh.V.cols());
  std::vector<std::array<long long, 3>> edges;  // (lo, hi, stored triangle * 3 + corner)
  edges.reserve(static_cast<std::size_t>(3 * nf));
  const long long nv = mesh.V.cols();
  for (Eigen::Index k = 0; k < nf; ++k) {
    const int f = face_[static_cast<std::size_t>(k)];
    for (int e = 0; e < 3; ++e) {
      const int v0 = mesh.F(e, f), v1 = mesh.F((e + 1) % 3, f), v2 = mesh.F((e + 2) % 3, f);
      const Eigen::Vector3d d1 = (mesh.V.col(v1) - mesh.V.col(v0)).normalized();
      const Eigen::Vector3d d2 = (mesh.V.col(v2) - mesh.V.col(v0)).normalized();
      const double angle = std::acos(std::clamp(d1.dot(d2), -1.0, 1.0));
      if (std::isfinite(angle)) vertex.col(v0) += angle * inward_.col(k);
      edges.push_back({std::min(v0, v1) * nv + std::max(v0, v1), k, e});
    }
  }
  std::sort(edges.begin(), edges.end());
  edge_normal_.resize(3, 3 * nf);
  vertex_normal_.resize(3, 3 * nf);
  for (std::size_t a = 0; a < edges.size();) {
    std::size_t b = a;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    while (b < edges.size() && edges[b][0] == edges[a][0]) sum += inward_.col(edges[b++][1]);
    for (std::size_t c = a; c < b; ++c) {
      const Eigen::Index k = edges[c][1];
      const double len = sum.norm();
      edge_normal_.col(3 * k + edges[c][2]) = len > 0 ? Eigen::Vector3d(sum / len) : Eigen::Vector3d(inward_.col(k));
    }
    a = b;
  }
  for (Eigen::Index k = 0; k < nf; ++k) {
    const int f = face_[static_cast<std::size_t>(k)];
    for (int e = 0; e < 3; ++e) {
      const Eigen::Vector3d v = vertex.col(mesh.F(e, f));
      const double len = v.norm();
      vertex_normal_.col(3 * k + e) = len > 0 ? Eigen::Vector3d(v / len) : Eigen::Vector3d(inward_.col(k));
    }
  }
}

Eigen::Vector3d SurfaceIndex::normal_at(int k, const Eigen::Vector3d& p) const {
  // Barycentric coordinates of p in stored triangle k; a coordinate within 1e-9 of 0 puts
  // p on the opposite edge (two: on a vertex).
  const Eigen::Vector3d a = a_.col(k), e1 = b_.col(k) - a, e2 = c_.col(k) - a, d = p - a;
  const double d11 = e1.dot(e1), d12 = e1.dot(e2), d22 = e2.dot(e2);
  const double det = d11 * d22 - d12 * d12;
  if (!(det > 0)) return inward_.col(k);
  const double v = (d22 * e1.dot(d) - d12 * e2.dot(d)) / det;
  const double w = (d11 * e2.dot(d) - d12 * e1.dot(d)) / det;
  const double bary[3] = {1 - v - w, v, w};  // weights of corners a, b, c
  constexpr double tol = 1e-9;
  int zeros = 0, zero = -1, nonzero = -1;
  for (int c = 0; c < 3; ++c) {
    if (bary[c] < tol) {
      ++zeros;
      zero = c;
    } else {
      nonzero = c;
    }
  }
  if (zeros == 0) return inward_.col(k);
  if (zeros == 1) return edge_normal_.col(3 * k + (zero + 1) % 3);  // edge (zero+1, zero+2)
  return vertex_normal_.col(3 * k + nonzero);
}

SurfacePoint SurfaceIndex::nearest(const Eigen::Vector3d& q) const {
  SurfacePoint best;
  double best2 = std::numeric_limits<double>::infinity();
  // Each entry keeps its box distance from when it was pushed, so a node's box is measured
  // once (the same value as measuring it again when popped: the same pruning and order).
  struct Entry {
    int node;
    double d2;
  };
  Entry stack[kMaxDepth + 4];
  int top = 0;
  stack[top++] = {0, box_distance2(q, nodes_[0].lo, nodes_[0].hi)};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 >= best2) continue;
    const Node& node = nodes_[static_cast<std::size_t>(e.node)];
    if (node.count > 0) {
      for (int k = node.first; k < node.first + node.count; ++k) {
        const Eigen::Vector3d p = closest_point_on_triangle(q, a_.col(k), b_.col(k), c_.col(k));
        const double d2 = (p - q).squaredNorm();
        if (d2 < best2) {
          best2 = d2;
          best.point = p;
          best.face = k;
        }
      }
      continue;
    }
    const int l = node.first, r = node.first + 1;
    const double dl = box_distance2(q, nodes_[static_cast<std::size_t>(l)].lo, nodes_[static_cast<std::size_t>(l)].hi);
    const double dr = box_distance2(q, nodes_[static_cast<std::size_t>(r)].lo, nodes_[static_cast<std::size_t>(r)].hi);
    // Push the farther child first so the nearer one is searched first.
    if (dl <= dr) {
      if (dr < best2) stack[top++] = {r, dr};
      if (dl < best2) stack[top++] = {l, dl};
    } else {
      if (dl < best2) stack[top++] = {l, dl};
      if (dr < best2) stack[top++] = {r, dr};
    }
  }
  best.normal = normal_at(best.face, best.point);
  best.distance = std::sqrt(best2);
  best.face = face_[static_cast<std::size_t>(best.face)];
  return best;
}

}  // namespace grasp_tool
