// CGAL as the second reference of the hull benchmark: a d-dimensional triangulation with the
// fast filtered kernel in 6-D, convex_hull_3 in 3-D. Kept alone in this file: CGAL compiles slowly.
#include "reference_hulls.hpp"

#include <CGAL/Epick_d.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation.h>
#include <CGAL/config.h>
#include <CGAL/convex_hull_3.h>

#include <Eigen/LU>

#include <array>
#include <memory>
#include <stdexcept>
#include <unordered_set>

#include "bench_common.hpp"

namespace bench {
namespace {
using Kernel6 = CGAL::Epick_d<CGAL::Dimension_tag<6>>;
using Triangulation6 = CGAL::Triangulation<Kernel6>;
using Kernel3 = CGAL::Exact_predicates_inexact_constructions_kernel;
}  // namespace

std::string cgal_version() { return CGAL_VERSION_STR; }

ReferenceHull cgal_hull_6d(const Eigen::Ref<const Eigen::MatrixXd>& points) {
  if (points.rows() != 6)
    throw std::invalid_argument("cgal_hull_6d: points must be 6 x N, got " + std::to_string(points.rows()) +
                                " rows");
  std::vector<Triangulation6::Point> pts;
  pts.reserve(static_cast<std::size_t>(points.cols()));
  for (Eigen::Index p = 0; p < points.cols(); ++p) {
    const double* c = points.col(p).data();
    pts.emplace_back(c, c + 6);
  }
  ReferenceHull out;
  const double t0 = now_seconds();
  auto t = std::make_unique<Triangulation6>(6);
  t->insert(pts.begin(), pts.end());
  const double t1 = now_seconds();

  if (t->current_dimension() == 6) {
    out.ok = true;
    std::unordered_set<const void*> hull_vertices;
    Eigen::Matrix<double, 6, 6> m;
    for (auto c = t->full_cells_begin(); c != t->full_cells_end(); ++c) {
      if (t->is_infinite(c)) {
        ++out.num_facets;
        for (int i = 0; i <= 6; ++i)
          if (!t->is_infinite(c->vertex(i))) hull_vertices.insert(&*c->vertex(i));
        continue;
      }
      const auto& p0 = c->vertex(0)->point();
      for (int i = 1; i <= 6; ++i) {
        const auto& pi = c->vertex(i)->point();
        for (int k = 0; k < 6; ++k) m(k, i - 1) = pi[k] - p0[k];
      }
      out.volume += std::abs(m.determinant()) / 720.0;  // 6!
    }
    out.num_vertices = static_cast<int>(hull_vertices.size());
  } else {
    out.error = "CGAL triangulation has dimension " + std::to_string(t->current_dimension());
  }

  const double t2 = now_seconds();
  t.reset();
  const double t3 = now_seconds();
  out.seconds = (t1 - t0) + (t3 - t2);
  return out;
}

ReferenceHull cgal_hull_3d(const Eigen::Ref<const Eigen::MatrixXd>& points) {
  if (points.rows() != 3)
    throw std::invalid_argument("cgal_hull_3d: points must be 3 x N, got " + std::to_string(points.rows()) +
                                " rows");
  std::vector<Kernel3::Point_3> pts;
  pts.reserve(static_cast<std::size_t>(points.cols()));
  for (Eigen::Index p = 0; p < points.cols(); ++p) pts.emplace_back(points(0, p), points(1, p), points(2, p));
  ReferenceHull out;
  std::vector<Kernel3::Point_3> vertices;
  std::vector<std::array<std::size_t, 3>> faces;
  const double t0 = now_seconds();
  CGAL::convex_hull_3(pts.begin(), pts.end(), vertices, faces);
  const double t1 = now_seconds();
  out.ok = !faces.empty();
  if (!out.ok) out.error = "CGAL convex_hull_3 returned no faces (degenerate input)";
  out.num_facets = static_cast<int>(faces.size());
  out.num_vertices = static_cast<int>(vertices.size());
  for (const auto& f : faces) {
    const Eigen::Vector3d a(vertices[f[0]].x(), vertices[f[0]].y(), vertices[f[0]].z());
    const Eigen::Vector3d b(vertices[f[1]].x(), vertices[f[1]].y(), vertices[f[1]].z());
    const Eigen::Vector3d c(vertices[f[2]].x(), vertices[f[2]].y(), vertices[f[2]].z());
    out.volume += a.dot(b.cross(c)) / 6.0;  // outward-oriented faces: signed volumes add up
  }
  const double t2 = now_seconds();
  vertices = {};
  faces = {};
  const double t3 = now_seconds();
  out.seconds = (t1 - t0) + (t3 - t2);
  return out;
}

}  // namespace bench
