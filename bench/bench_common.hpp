#pragma once
/// @file bench_common.hpp
/// Helpers shared by the benchmarks in bench/: a binary STL reader, area-weighted surface
/// samples with inward normals, grasp wrench space (GWS) point sets of synthetic and of random
/// grasps (primitive wrenches by the library, docs/conventions.md), random 3-D clouds, medians,
/// a machine description and the writer of marker blocks in docs/benchmarks.md.

#include <grasp_tool/wrench_space.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <time.h>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace bench {

/// Triangle soup of a mesh: V 3 x #V vertex positions (metres), F 3 x #F vertex indices.
/// Binary STL has no shared vertices, so #V = 3 #F.
struct TriangleMesh {
  Eigen::Matrix3Xd vertices;
  Eigen::Matrix3Xi faces;
};

/// Reads a binary STL file: 80-byte header, uint32 triangle count, then 50 bytes per triangle
/// (float32 normal, 3 float32 vertices, uint16 attribute), little-endian. The stored normal is
/// ignored; orientation comes from the vertex order.
/// @throws std::runtime_error naming the file when it cannot be read, is ASCII STL, or its size
///         does not match the triangle count.
inline TriangleMesh read_binary_stl(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot open STL file '" + path + "'");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (bytes.size() < 84)
    throw std::runtime_error("STL file '" + path + "': " + std::to_string(bytes.size()) +
                             " bytes, expected at least 84 (binary STL header)");
  std::uint32_t count = 0;
  std::memcpy(&count, bytes.data() + 80, 4);
  const std::size_t expected = 84 + 50 * static_cast<std::size_t>(count);
  if (bytes.size() != expected)
    throw std::runtime_error("STL file '" + path + "': " + std::to_string(bytes.size()) +
                             " bytes, expected " + std::to_string(expected) + " for " +
                             std::to_string(count) + " triangles (ASCII STL is not supported)");
  if (count == 0) throw std::runtime_error("STL file '" + path + "' has no triangles");
  TriangleMesh mesh;
  mesh.vertices.resize(3, 3 * static_cast<Eigen::Index>(count));
  mesh.faces.resize(3, count);
  for (std::uint32_t t = 0; t < count; ++t) {
    const char* rec = bytes.data() + 84 + 50 * static_cast<std::size_t>(t) + 12;  // skip normal
    for (int k = 0; k < 3; ++k) {
      float xyz[3];
      std::memcpy(xyz, rec + 12 * k, 12);
      const Eigen::Index v = 3 * static_cast<Eigen::Index>(t) + k;
      for (int c = 0; c < 3; ++c) {
        if (!std::isfinite(xyz[c]))
          throw std::runtime_error("STL file '" + path + "': non-finite coordinate in triangle " +
                                   std::to_string(t));
        mesh.vertices(c, v) = xyz[c];
      }
      mesh.faces(k, t) = static_cast<int>(v);
    }
  }
  return mesh;
}

/// An object ready for grasping: centre c (volume centroid of the closed surface; surface
/// centroid if the enclosed volume vanishes), torque scale rho = max_k |v_k - c| (docs/conventions.md),
/// and per-triangle areas and inward unit normals (the outward normal of a consistently
/// oriented surface, negated; the orientation is taken from the sign of the enclosed volume).
struct GraspObject {
  TriangleMesh mesh;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double rho = 1.0;
  std::vector<double> area_cdf;   ///< cumulative triangle areas, for area-weighted sampling
  Eigen::Matrix3Xd inward_normals;
};

inline GraspObject make_grasp_object(TriangleMesh mesh) {
  GraspObject obj;
  const Eigen::Index nf = mesh.faces.cols();
  obj.inward_normals.resize(3, nf);
  obj.area_cdf.resize(static_cast<std::size_t>(nf));
  double volume6 = 0.0, area_sum = 0.0;
  Eigen::Vector3d vol_moment = Eigen::Vector3d::Zero(), area_moment = Eigen::Vector3d::Zero();
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f));
    const Eigen::Vector3d b = mesh.vertices.col(mesh.faces(1, f));
    const Eigen::Vector3d c = mesh.vertices.col(mesh.faces(2, f));
    const Eigen::Vector3d cross = (b - a).cross(c - a);
    const double area = 0.5 * cross.norm();
    const double det = a.dot(b.cross(c));  // 6 x signed volume of the tetrahedron (0, a, b, c)
    volume6 += det;
    vol_moment += det * (a + b + c) / 4.0;
    area_sum += area;
    area_moment += area * (a + b + c) / 3.0;
    obj.area_cdf[static_cast<std::size_t>(f)] = area_sum;
    obj.inward_normals.col(f) = area > 0 ? Eigen::Vector3d(-cross / cross.norm()) : Eigen::Vector3d::Zero();
  }
  if (!(area_sum > 0)) throw std::runtime_error("mesh has zero surface area");
  const double rel_volume = std::abs(volume6) / 6.0 / std::pow(area_sum, 1.5);
  obj.center = rel_volume > 1e-9 ? Eigen::Vector3d(vol_moment / volume6) : Eigen::Vector3d(area_moment / area_sum);
  if (volume6 < 0) obj.inward_normals = -obj.inward_normals;  // faces wound inwards
  obj.rho = (mesh.vertices.colwise() - obj.center).colwise().norm().maxCoeff();
  obj.mesh = std::move(mesh);
  return obj;
}

/// Surface sample S: points s_k (3 x K) with inward unit normals n_k (3 x K).
struct SurfaceSample {
  Eigen::Matrix3Xd points;
  Eigen::Matrix3Xd normals;
};

/// K area-weighted uniform samples of the object's surface (zero-area triangles never drawn).
inline SurfaceSample sample_surface(const GraspObject& obj, int count, std::mt19937_64& rng) {
  SurfaceSample s;
  s.points.resize(3, count);
  s.normals.resize(3, count);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double total = obj.area_cdf.back();
  for (int k = 0; k < count; ++k) {
    const double r = unit(rng) * total;
    auto it = std::upper_bound(obj.area_cdf.begin(), obj.area_cdf.end(), r);
    if (it == obj.area_cdf.end()) --it;
    const Eigen::Index f = it - obj.area_cdf.begin();
    double u = unit(rng), v = unit(rng);
    if (u + v > 1) { u = 1 - u; v = 1 - v; }
    const Eigen::Vector3d a = obj.mesh.vertices.col(obj.mesh.faces(0, f));
    const Eigen::Vector3d b = obj.mesh.vertices.col(obj.mesh.faces(1, f));
    const Eigen::Vector3d c = obj.mesh.vertices.col(obj.mesh.faces(2, f));
    s.points.col(k) = a + u * (b - a) + v * (c - a);
    s.normals.col(k) = obj.inward_normals.col(f);
  }
  return s;
}

/// Primitive wrenches of n contacts with unit normal forces, by the library's
/// grasp_tool::primitive_wrenches (docs/conventions.md): 6 x (n m), column i*m + j = w_ij.
/// positions and normals are 3 x n.
inline Eigen::MatrixXd gws_points(const Eigen::Matrix3Xd& positions, const Eigen::Matrix3Xd& normals,
                                  const Eigen::Vector3d& center, double rho, double mu, int edges) {
  grasp_tool::WrenchMatrix w;
  const Eigen::VectorXd mus = Eigen::VectorXd::Constant(1, mu);
  const Eigen::VectorXd forces = Eigen::VectorXd::Ones(positions.cols());
  grasp_tool::primitive_wrenches(positions, normals, mus, forces, edges, rho, center, w);
  return w;
}

/// Uniform random unit vector.
inline Eigen::Vector3d random_unit_vector(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (;;) {
    const Eigen::Vector3d v(g(rng), g(rng), g(rng));
    const double len = v.norm();
    if (len > 1e-12) return v / len;
  }
}

/// Synthetic GWS: n contacts uniform on the unit sphere with inward normals n_i = -p_i,
/// centre 0, rho = 1. Returns 6 x (n edges).
inline Eigen::MatrixXd synthetic_gws(int contacts, double mu, int edges, std::mt19937_64& rng) {
  Eigen::Matrix3Xd p(3, contacts);
  for (int i = 0; i < contacts; ++i) p.col(i) = random_unit_vector(rng);
  return gws_points(p, -p, Eigen::Vector3d::Zero(), 1.0, mu, edges);
}

/// GWS of a random grasp on an object: n distinct contacts drawn from the surface sample.
inline Eigen::MatrixXd random_grasp_gws(const GraspObject& obj, const SurfaceSample& sample, int contacts,
                                        double mu, int edges, std::mt19937_64& rng) {
  const int k = static_cast<int>(sample.points.cols());
  if (contacts > k) throw std::invalid_argument("more contacts than surface samples");
  std::vector<int> pick;
  std::uniform_int_distribution<int> any(0, k - 1);
  while (static_cast<int>(pick.size()) < contacts) {
    const int s = any(rng);
    if (std::find(pick.begin(), pick.end(), s) == pick.end()) pick.push_back(s);
  }
  Eigen::Matrix3Xd p(3, contacts), nrm(3, contacts);
  for (int i = 0; i < contacts; ++i) {
    p.col(i) = sample.points.col(pick[static_cast<std::size_t>(i)]);
    nrm.col(i) = sample.normals.col(pick[static_cast<std::size_t>(i)]);
  }
  return gws_points(p, nrm, obj.center, obj.rho, mu, edges);
}

/// N points uniform in the unit ball (3 x N).
inline Eigen::Matrix3Xd random_in_ball(int count, std::mt19937_64& rng) {
  Eigen::Matrix3Xd p(3, count);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int k = 0; k < count; ++k) p.col(k) = random_unit_vector(rng) * std::cbrt(unit(rng));
  return p;
}

/// N points uniform on the unit sphere (3 x N).
inline Eigen::Matrix3Xd random_on_sphere(int count, std::mt19937_64& rng) {
  Eigen::Matrix3Xd p(3, count);
  for (int k = 0; k < count; ++k) p.col(k) = random_unit_vector(rng);
  return p;
}

/// Median of a copy of v (mean of the two middle values for even sizes); NaN when empty.
inline double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  const std::size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(h), v.end());
  const double hi = v[h];
  if (v.size() % 2) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(h)));
}

inline double mean(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

/// Which clock now_seconds() reads. The CPU time of the calling thread (default) leaves out the
/// time other processes hold the core, which on a shared machine is most of the noise; the
/// timed code is single-threaded. Wall time (steady_clock) on request.
inline bool use_wall_clock = false;

/// Seconds on the selected clock (only differences are meaningful).
inline double now_seconds() {
  if (use_wall_clock)
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// "model name" from /proc/cpuinfo, or "unknown".
inline std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) {
        std::string s = line.substr(colon + 1);
        s.erase(0, s.find_first_not_of(" \t"));
        return s;
      }
    }
  }
  return "unknown";
}

/// Compiler name and version from the predefined macros.
inline std::string compiler_id() {
  std::ostringstream os;
#if defined(__clang__)
  os << "clang " << __clang_major__ << "." << __clang_minor__ << "." << __clang_patchlevel__;
#elif defined(__GNUC__)
  os << "g++ " << __GNUC__ << "." << __GNUC_MINOR__ << "." << __GNUC_PATCHLEVEL__;
#else
  os << "unknown compiler";
#endif
  return os.str();
}

/// Current UTC time as "YYYY-MM-DD HH:MM UTC".
inline std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M UTC", &tm);
  return buf;
}

/// Replaces the text between `begin_marker` and `end_marker` (markers kept) in the file at
/// `path`. If the markers are absent they are inserted at the end of the section whose heading
/// line is `section_heading` (before the next "## " heading).
/// @throws std::runtime_error when the file or the section is missing.
inline void replace_between_markers(const std::string& path, const std::string& section_heading,
                                    const std::string& begin_marker, const std::string& end_marker,
                                    const std::string& content) {
  std::string text;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot read '" + path + "'");
    text.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  std::size_t b = text.find(begin_marker);
  std::size_t e = text.find(end_marker);
  if (b == std::string::npos || e == std::string::npos || e < b) {
    const std::size_t h = text.find(section_heading + "\n");
    if (h == std::string::npos)
      throw std::runtime_error("'" + path + "' has no line '" + section_heading + "'");
    std::size_t next = text.find("\n## ", h + section_heading.size());
    next = next == std::string::npos ? text.size() : next + 1;
    const std::string block = begin_marker + "\n" + end_marker + "\n\n";
    std::string before = text.substr(0, next);
    while (before.size() > 1 && before[before.size() - 1] == '\n' && before[before.size() - 2] == '\n')
      before.pop_back();
    text = before + "\n" + block + text.substr(next);
    b = text.find(begin_marker);
    e = text.find(end_marker);
  }
  text = text.substr(0, b + begin_marker.size()) + "\n" + content + text.substr(e);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write '" + path + "'");
  out << text;
}

}  // namespace bench
