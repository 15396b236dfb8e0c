// Surface sampling. Sample k is a pure function of (seed, k) (a counter-based generator), so
// the result does not depend on how the loop is split across threads.
#include "grasp_tool/sampling.hpp"
#include "thread_count.hpp"

#include <Eigen/Geometry>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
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
void draw(const Mesh& m, const FaceTable& t, std::uint64_t seed, Eigen::Index count, int threads,
          SurfaceSample& out) {
  out.points.resize(3, count);
  out.normals.resize(3, count);
  out.faces.resize(count);
#pragma omp parallel for schedule(static) if (count >= 50000) num_threads(threads)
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

// Max-heap of point weights with decrease-key (weights only drop during elimination).
// Ties go to the lowest index, so the result is deterministic.
class WeightHeap {
 public:
  explicit WeightHeap(const std::vector<double>& w) : w_(w), heap_(w.size()), pos_(w.size()) {
    for (std::size_t i = 0; i < w.size(); ++i) heap_[i] = pos_[i] = static_cast<int>(i);
    for (std::size_t i = w.size() / 2; i-- > 0;) down(i);
  }
  int top() const { return heap_[0]; }
  void pop() {
    const int last = heap_.back();
    heap_.pop_back();
    if (heap_.empty()) return;
    heap_[0] = last;
    pos_[last] = 0;
    down(0);
  }
  void decreased(int i) { down(static_cast<std::size_t>(pos_[i])); }
  std::vector<double>& weights() { return w_; }

 private:
  bool above(int a, int b) const { return w_[a] > w_[b] || (w_[a] == w_[b] && a < b); }
  void down(std::size_t k) {
    const std::size_t n = heap_.size();
    for (;;) {
      std::size_t best = k;
      const std::size_t l = 2 * k + 1, r = l + 1;
      if (l < n && above(heap_[l], heap_[best])) best = l;
      if (r < n && above(heap_[r], heap_[best])) best = r;
      if (best == k) return;
      std::swap(heap_[k], heap_[best]);
      pos_[heap_[k]] = static_cast<int>(k);
      pos_[heap_[best]] = static_cast<int>(best);
      k = best;
    }
  }
  std::vector<double> w_;
  std::vector<int> heap_, pos_;
};

// Weighted sample elimination (Yuksel 2015) of the columns of P down to `count` points:
// repeatedly drop the point with the largest sum of (1 - d/(2 rmax))^8 over its neighbours.
std::vector<int> eliminate(const Eigen::Matrix3Xd& P, double area, int count) {
  const int n = static_cast<int>(P.cols());
  const double rmax = std::sqrt(area / (2.0 * std::sqrt(3.0) * count));
  const double rmin = rmax * (1.0 - std::pow(static_cast<double>(count) / n, 1.5)) * 0.65;
  const double r2 = 2.0 * rmax;

  // Points sorted by grid cell (size >= 2 rmax, so neighbours are in the 27 cells around).
  Eigen::AlignedBox3d box;
  for (int i = 0; i < n; ++i) box.extend(P.col(i));
  const double cell = std::max(r2, box.sizes().maxCoeff() / 1e6);
  auto coord = [&](int i, int axis) {
    return static_cast<std::int64_t>(std::floor((P(axis, i) - box.min()(axis)) / cell));
  };
  auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return (x << 42) | (y << 21) | z;
  };
  std::vector<std::pair<std::int64_t, int>> sorted(n);
  for (int i = 0; i < n; ++i) sorted[i] = {key(coord(i, 0), coord(i, 1), coord(i, 2)), i};
  std::sort(sorted.begin(), sorted.end());
  // Occupied cells: key -> [begin, end) in `sorted`, in an open-addressing table.
  std::vector<std::int64_t> cell_key;
  std::vector<int> cell_begin;
  for (int k = 0; k < n; ++k)
    if (k == 0 || sorted[k].first != sorted[k - 1].first) {
      cell_key.push_back(sorted[k].first);
      cell_begin.push_back(k);
    }
  cell_begin.push_back(n);
  const std::size_t cells = cell_key.size();
  std::size_t cap = 16;
  while (cap < 2 * cells) cap <<= 1;
  std::vector<int> table(cap, -1);
  auto slot = [&](std::int64_t k) {
    std::uint64_t h = static_cast<std::uint64_t>(k) * 0x9e3779b97f4a7c15ULL;
    return static_cast<std::size_t>(h >> 20) & (cap - 1);
  };
  for (std::size_t c = 0; c < cells; ++c) {
    std::size_t h = slot(cell_key[c]);
    while (table[h] >= 0) h = (h + 1) & (cap - 1);
    table[h] = static_cast<int>(c);
  }
  auto find = [&](std::int64_t k) {
    for (std::size_t h = slot(k);; h = (h + 1) & (cap - 1)) {
      if (table[h] < 0) return -1;
      if (cell_key[table[h]] == k) return table[h];
    }
  };

  // Neighbour lists (CSR, in the order of `sorted`) with each neighbour's weight term.
  auto term = [&](double d) {
    const double t = 1.0 - std::max(d, rmin) / r2;
    const double t2 = t * t, t4 = t2 * t2;
    return t4 * t4;
  };
  std::vector<int> start(n + 1, 0), nbr;
  std::vector<double> contrib;
  nbr.reserve(static_cast<std::size_t>(n) * 24);
  contrib.reserve(static_cast<std::size_t>(n) * 24);
  std::vector<int> owner(n);  // sorted position of each point's list
  int around[27];
  for (std::size_t c = 0; c < cells; ++c) {
    const std::int64_t k = cell_key[c];
    const std::int64_t cx = k >> 42, cy = (k >> 21) & 0x1fffff, cz = k & 0x1fffff;
    int na = 0;
    for (std::int64_t dx = -1; dx <= 1; ++dx)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dz = -1; dz <= 1; ++dz) {
          if (cx + dx < 0 || cy + dy < 0 || cz + dz < 0) continue;
          const int d = find(key(cx + dx, cy + dy, cz + dz));
          if (d >= 0) around[na++] = d;
        }
    for (int a = cell_begin[c]; a < cell_begin[c + 1]; ++a) {
      const int i = sorted[a].second;
      owner[i] = a;
      const Eigen::Vector3d p = P.col(i);
      for (int q = 0; q < na; ++q)
        for (int b = cell_begin[around[q]]; b < cell_begin[around[q] + 1]; ++b) {
          const int j = sorted[b].second;
          if (j == i) continue;
          const double d2 = (P.col(j) - p).squaredNorm();
          if (d2 < r2 * r2) {
            nbr.push_back(j);
            contrib.push_back(term(std::sqrt(d2)));
          }
        }
      start[a + 1] = static_cast<int>(nbr.size());
    }
  }

  std::vector<double> w0(n, 0.0);
  for (int i = 0; i < n; ++i)
    for (int e = start[owner[i]]; e < start[owner[i] + 1]; ++e) w0[i] += contrib[e];
  WeightHeap heap(w0);
  std::vector<double>& w = heap.weights();
  std::vector<char> alive(n, 1);
  for (int left = n; left > count; --left) {
    const int i = heap.top();
    heap.pop();
    alive[i] = 0;
    for (int e = start[owner[i]]; e < start[owner[i] + 1]; ++e) {
      const int j = nbr[e];
      if (!alive[j]) continue;
      w[j] -= contrib[e];
      heap.decreased(j);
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
  if (options.count < 0 || options.count > kMaxSamples)
    throw std::invalid_argument("sample_surface: count must be in [0, " +
                                std::to_string(kMaxSamples) + "], got " +
                                std::to_string(options.count));
  if (options.method == SampleMethod::even && options.oversampling < 2)
    throw std::invalid_argument("sample_surface: oversampling must be >= 2, got " +
                                std::to_string(options.oversampling));
  SurfaceSample out;
  const FaceTable t = face_table(mesh);
  const int threads = detail::thread_count(options.threads, "sample_surface: threads");
  if (options.count == 0) {
    out.points.resize(3, 0);
    out.normals.resize(3, 0);
    out.faces.resize(0);
    return out;
  }
  if (!(t.total > 0.0))
    throw std::invalid_argument("sample_surface: the mesh has no area to sample");
  if (options.method == SampleMethod::random) {
    draw(mesh, t, options.seed, options.count, threads, out);
    return out;
  }
  SurfaceSample cand;
  draw(mesh, t, options.seed, static_cast<Eigen::Index>(options.count) * options.oversampling,
       threads, cand);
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
