// Surface sampling. Sample k is a pure function of (seed, k) (a counter-based generator), so
// the result does not depend on how the loop is split across threads.
#include "grasp_tool/sampling.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <queue>
#include <string>
#include <vector>

namespace grasp_tool {
namespace {

inline std::uint64_t splitmix(std::uint64_t& s) {
  std::uint64_t z = (s += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

inline double uniform(std::uint64_t& s) {  // [0, 1), 53 bits
  return static_cast<double>(splitmix(s) >> 11) * 0x1.0p-53;
}

// Per-face inward unit normals and cumulative areas; zero-area faces get no weight.
struct FaceTable {
  Eigen::Matrix3Xd inward;
  std::vector<double> cdf;
  double total = 0.0;
};

FaceTable face_table(const Mesh& m) {
  FaceTable t;
  const Eigen::Index nf = m.F.cols();
  t.inward.resize(3, nf);
  t.cdf.resize(nf);
  double acc = 0.0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = m.V.col(m.F(0, f)), b = m.V.col(m.F(1, f)), c = m.V.col(m.F(2, f));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double n2 = n.norm();
    const double l2 = std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    const bool sliver = !(n2 > 1e-12 * l2);  // same test as validate_mesh
    t.inward.col(f) = sliver ? Eigen::Vector3d::Zero() : Eigen::Vector3d(-n / n2);
    acc += sliver ? 0.0 : 0.5 * n2;
    t.cdf[f] = acc;
  }
  t.total = acc;
  return t;
}

// Draws samples [begin, end) of the i.i.d. by-area stream for `seed` into the columns.
void draw(const Mesh& m, const FaceTable& t, std::uint64_t seed, Eigen::Index count,
          SurfaceSample& out) {
  out.points.resize(3, count);
  out.normals.resize(3, count);
  out.faces.resize(count);
#pragma omp parallel for schedule(static) if (count >= 4096)
  for (Eigen::Index k = 0; k < count; ++k) {
    std::uint64_t s = seed * 0xd1342543de82ef95ULL + static_cast<std::uint64_t>(k);
    s = splitmix(s);  // decorrelate neighbouring k
    const double target = uniform(s) * t.total;
    Eigen::Index f = std::upper_bound(t.cdf.begin(), t.cdf.end(), target) - t.cdf.begin();
    f = std::min<Eigen::Index>(f, static_cast<Eigen::Index>(t.cdf.size()) - 1);
    const double r1 = std::sqrt(uniform(s)), u2 = uniform(s);
    const Eigen::Vector3d a = m.V.col(m.F(0, f)), b = m.V.col(m.F(1, f)), c = m.V.col(m.F(2, f));
    out.points.col(k) = (1.0 - r1) * a + r1 * (1.0 - u2) * b + r1 * u2 * c;
    out.normals.col(k) = t.inward.col(f);
    out.faces[k] = static_cast<int>(f);
  }
}

// Weighted sample elimination (Yuksel 2015) of `cand` down to `count` points.
std::vector<int> eliminate(const Eigen::Matrix3Xd& P, double area, int count) {
  const int n = static_cast<int>(P.cols());
  const double rmax = std::sqrt(area / (2.0 * std::sqrt(3.0) * count));
  const double rmin = rmax * (1.0 - std::pow(static_cast<double>(count) / n, 1.5)) * 0.65;
  const double r2 = 2.0 * rmax;

  // Grid of cell size >= 2 rmax: neighbours within 2 rmax are in the 27 surrounding cells.
  Eigen::AlignedBox3d box;
  for (int i = 0; i < n; ++i) box.extend(P.col(i));
  const double cell = std::max(r2, box.sizes().maxCoeff() / 1e6);
  auto cell_of = [&](int i, int axis) {
    return static_cast<std::int64_t>(std::floor((P(axis, i) - box.min()(axis)) / cell));
  };
  auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return (x << 42) | (y << 21) | z;
  };
  std::vector<std::pair<std::int64_t, int>> cells(n);
  for (int i = 0; i < n; ++i) cells[i] = {key(cell_of(i, 0), cell_of(i, 1), cell_of(i, 2)), i};
  std::sort(cells.begin(), cells.end());

  // Neighbour lists (CSR) with the weight each neighbour contributes.
  auto weight = [&](double d) {
    const double dd = std::max(d, rmin);
    return std::pow(1.0 - dd / r2, 8);
  };
  std::vector<int> start(n + 1, 0), nbr;
  std::vector<double> contrib;
  nbr.reserve(static_cast<std::size_t>(n) * 24);
  contrib.reserve(static_cast<std::size_t>(n) * 24);
  for (int i = 0; i < n; ++i) {
    const std::int64_t cx = cell_of(i, 0), cy = cell_of(i, 1), cz = cell_of(i, 2);
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          if (cx + dx < 0 || cy + dy < 0 || cz + dz < 0) continue;
          const std::int64_t k = key(cx + dx, cy + dy, cz + dz);
          auto it = std::lower_bound(cells.begin(), cells.end(), std::make_pair(k, -1));
          for (; it != cells.end() && it->first == k; ++it) {
            const int j = it->second;
            if (j == i) continue;
            const double d = (P.col(i) - P.col(j)).norm();
            if (d < r2) {
              nbr.push_back(j);
              contrib.push_back(weight(d));
            }
          }
        }
    start[i + 1] = static_cast<int>(nbr.size());
  }

  std::vector<double> w(n, 0.0);
  for (int i = 0; i < n; ++i)
    for (int e = start[i]; e < start[i + 1]; ++e) w[i] += contrib[e];
  // Max-heap of (weight, -index): ties go to the lowest index, deterministically. Entries go
  // stale when a weight drops; a stale entry is skipped when popped.
  std::priority_queue<std::pair<double, int>> heap;
  for (int i = 0; i < n; ++i) heap.push({w[i], -i});
  std::vector<char> alive(n, 1);
  int left = n;
  while (left > count && !heap.empty()) {
    const auto [wi, mi] = heap.top();
    heap.pop();
    const int i = -mi;
    if (!alive[i] || wi != w[i]) continue;
    alive[i] = 0;
    --left;
    for (int e = start[i]; e < start[i + 1]; ++e) {
      const int j = nbr[e];
      if (!alive[j]) continue;
      w[j] -= contrib[e];
      heap.push({w[j], -j});
    }
  }
  std::vector<int> keep;
  keep.reserve(count);
  for (int i = 0; i < n; ++i)
    if (alive[i]) keep.push_back(i);
  return keep;
}

}  // namespace

SurfaceSample sample_surface(const Mesh& mesh, const SampleOptions& options) {
  if (options.count < 0)
    throw std::invalid_argument("sample_surface: count must be >= 0, got " +
                                std::to_string(options.count));
  if (options.method == SampleMethod::even && options.oversampling < 2)
    throw std::invalid_argument("sample_surface: oversampling must be >= 2, got " +
                                std::to_string(options.oversampling));
  SurfaceSample out;
  const FaceTable t = face_table(mesh);
  if (options.count == 0) {
    out.points.resize(3, 0);
    out.normals.resize(3, 0);
    out.faces.resize(0);
    return out;
  }
  if (!(t.total > 0.0))
    throw std::invalid_argument("sample_surface: the mesh has no area to sample");
  if (options.method == SampleMethod::random) {
    draw(mesh, t, options.seed, options.count, out);
    return out;
  }
  SurfaceSample cand;
  draw(mesh, t, options.seed, static_cast<Eigen::Index>(options.count) * options.oversampling,
       cand);
  const std::vector<int> keep = eliminate(cand.points, t.total, options.count);
  const Eigen::Index k = static_cast<Eigen::Index>(keep.size());
  out.points.resize(3, k);
  out.normals.resize(3, k);
  out.faces.resize(k);
  for (Eigen::Index i = 0; i < k; ++i) {
    out.points.col(i) = cand.points.col(keep[i]);
    out.normals.col(i) = cand.normals.col(keep[i]);
    out.faces[i] = cand.faces[keep[i]];
  }
  return out;
}

}  // namespace grasp_tool
