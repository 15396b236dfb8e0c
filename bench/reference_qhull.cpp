// libqhull_r (reentrant C API) as the speed reference of the hull benchmark.
#include "reference_hulls.hpp"

extern "C" {
#include <libqhull_r/qhull_ra.h>
}

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numeric>

#include "bench_common.hpp"

namespace bench {

std::string qhull_version() { return qh_version; }

int count_hyperplanes(int dim, const std::vector<double>& normals, const std::vector<double>& offsets,
                      const std::vector<int>& neighbors, double scale, double tolerance) {
  const int nf = static_cast<int>(offsets.size());
  std::vector<int> parent(static_cast<std::size_t>(nf));
  std::iota(parent.begin(), parent.end(), 0);
  auto root = [&](int f) {
    while (parent[f] != f) f = parent[f] = parent[parent[f]];
    return f;
  };
  int groups = nf;
  for (int f = 0; f < nf; ++f) {
    for (int j = 0; j < dim; ++j) {
      const int g = neighbors[static_cast<std::size_t>(f * dim + j)];
      if (g < 0 || g <= f) continue;
      bool same = std::abs(offsets[f] - offsets[g]) <= tolerance * scale;
      for (int k = 0; same && k < dim; ++k)
        same = std::abs(normals[static_cast<std::size_t>(f * dim + k)] -
                        normals[static_cast<std::size_t>(g * dim + k)]) <= tolerance;
      if (!same) continue;
      const int a = root(f), b = root(g);
      if (a != b) {
        parent[a] = b;
        --groups;
      }
    }
  }
  return groups;
}

ReferenceHull qhull_hull(const Eigen::Ref<const Eigen::MatrixXd>& points, const std::string& options) {
  ReferenceHull out;
  const int dim = static_cast<int>(points.rows());
  const int n = static_cast<int>(points.cols());
  // qhull wants a mutable point-major array; copying is not part of the timing.
  std::vector<coordT> coords(static_cast<std::size_t>(dim) * n);
  for (int p = 0; p < n; ++p)
    for (int k = 0; k < dim; ++k) coords[static_cast<std::size_t>(p) * dim + k] = points(k, p);
  std::string command = "qhull " + options;
  static thread_local std::unique_ptr<qhT> storage(new qhT);  // qhT is large: allocate once
  qhT* qh = storage.get();

  const double t0 = now_seconds();
  qh_zero(qh, stderr);
  const int exitcode = qh_new_qhull(qh, dim, n, coords.data(), False, &command[0], nullptr, stderr);
  const double t1 = now_seconds();

  if (exitcode == 0) {
    out.ok = true;
    facetT* facet;
    vertexT* vertex;
    std::vector<int> index_of(static_cast<std::size_t>(qh->facet_id) + 1, -1);
    int nf = 0;
    FORALLfacets {
      if (!facet->visible) index_of[facet->id] = nf++;
    }
    std::vector<double> normals(static_cast<std::size_t>(nf) * dim), offsets(static_cast<std::size_t>(nf));
    std::vector<int> neighbors(static_cast<std::size_t>(nf) * dim, -1);
    FORALLfacets {
      const int f = index_of[facet->id];
      if (f < 0) continue;
      for (int k = 0; k < dim; ++k) normals[static_cast<std::size_t>(f) * dim + k] = facet->normal[k];
      offsets[f] = -facet->offset;  // qhull: normal . x + offset = 0
      facetT *neighbor, **neighborp;
      int j = 0;
      FOREACHneighbor_(facet) {
        if (j < dim) neighbors[static_cast<std::size_t>(f) * dim + j++] = index_of[neighbor->id];
      }
    }
    out.num_facets = nf;
    FORALLvertices { out.vertices.push_back(qh_pointid(qh, vertex->point)); }
    std::sort(out.vertices.begin(), out.vertices.end());
    out.num_vertices = static_cast<int>(out.vertices.size());
    qh_getarea(qh, qh->facet_list);
    out.volume = qh->totvol;
    out.num_hyperplanes = count_hyperplanes(dim, normals, offsets, neighbors, points.cwiseAbs().maxCoeff());
  } else {
    out.error = "qhull exit code " + std::to_string(exitcode);
  }

  const double t2 = now_seconds();
  int curlong = 0, totlong = 0;
  qh_freeqhull(qh, !qh_ALL);
  qh_memfreeshort(qh, &curlong, &totlong);
  const double t3 = now_seconds();
  out.seconds = (t1 - t0) + (t3 - t2);
  if (curlong || totlong) {
    out.ok = false;
    out.error = "qhull did not free " + std::to_string(totlong) + " bytes";
  }
  return out;
}

}  // namespace bench
