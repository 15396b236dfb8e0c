// Our hull against CGAL's d-dimensional triangulation (exact predicates, Epick_d), d = 2..7,
// over 1000+ point sets: in a ball, on a sphere, cube corners and grids, duplicates, sets in
// a lower-dimensional flat, near-degenerate (1e-12 jitter) grids and 6-D grasp wrench sets.
// CGAL's hull: the finite vertices of the full cells incident to the infinite vertex (its
// boundary facets), reduced to the extreme points with exact predicates (cgal_hull).
#include "hull_test_sets.hpp"

#include <CGAL/Epick_d.h>
#include <CGAL/Triangulation.h>

#include <chrono>
#include <map>
#include <unordered_map>

namespace {

using K = CGAL::Epick_d<CGAL::Dynamic_dimension_tag>;
using Vb = CGAL::Triangulation_vertex<K, int>;
using Cb = CGAL::Triangulation_full_cell<K>;
using TDS = CGAL::Triangulation_data_structure<CGAL::Dynamic_dimension_tag, Vb, Cb>;
using Triangulation = CGAL::Triangulation<K, TDS>;
using Point = K::Point_d;

using hull_test::MatrixXd;
using hull_test::VectorXd;

Point to_point(const MatrixXd& P, int j) {
  return Point(static_cast<int>(P.rows()), P.col(j).data(), P.col(j).data() + P.rows());
}

struct Reference {
  int rank = -1;
  std::vector<int> vertices;                // extreme points, smallest index of duplicates
  std::vector<std::vector<int>> facets;     // boundary simplices (full rank only)
};

/// Whether the point q lies in conv(pts) (exactly).
bool in_convex_hull(const MatrixXd& P, const std::vector<int>& pts, int q) {
  if (pts.empty()) return false;
  Triangulation t(static_cast<int>(P.rows()));
  for (int j : pts) t.insert(to_point(P, j));
  Triangulation::Locate_type lt;
  Triangulation::Face f(t.maximal_dimension());
  Triangulation::Facet ft;
  t.locate(to_point(P, q), lt, f, ft);
  return lt != Triangulation::OUTSIDE_CONVEX_HULL && lt != Triangulation::OUTSIDE_AFFINE_HULL;
}

/// Full rank: the polytope's facets are the classes of boundary simplices joined across
/// ridges when coplanar (exact orientation test); a boundary vertex v is a vertex of the
/// polytope iff no other point lies on every facet containing v (the facets through a vertex
/// meet in that vertex only, those through a point inside a face meet in that face).
/// Lower rank: a boundary vertex inside a face lies in the convex hull of its boundary
/// neighbours (located exactly with a small triangulation).
Reference cgal_hull(const MatrixXd& P) {
  const int d = static_cast<int>(P.rows());
  Triangulation t(d);
  std::unordered_map<const void*, int> index;  // vertex -> first input column
  Triangulation::Vertex_handle hint;
  for (int j = 0; j < P.cols(); ++j) {
    hint = t.insert(to_point(P, j), hint);
    if (index.emplace(&*hint, j).second) hint->data() = j;
  }
  Reference ref;
  ref.rank = t.current_dimension();
  const int k = ref.rank;
  if (k == 0) {
    ref.vertices = {t.finite_vertices_begin()->data()};
    return ref;
  }
  std::vector<Triangulation::Full_cell_handle> cells;
  std::unordered_map<const void*, int> cell_index;
  for (auto c = t.full_cells_begin(); c != t.full_cells_end(); ++c) {
    if (!t.is_infinite(c)) continue;
    std::vector<int> facet;
    for (int i = 0; i <= k; ++i)
      if (!t.is_infinite(c->vertex(i))) facet.push_back(c->vertex(i)->data());
    cell_index[&*c] = static_cast<int>(cells.size());
    cells.push_back(c);
    ref.facets.push_back(facet);
  }
  const int nf = static_cast<int>(cells.size());
  std::map<int, std::vector<int>> incident;  // boundary vertex -> its boundary facets
  for (int f = 0; f < nf; ++f)
    for (int v : ref.facets[f]) incident[v].push_back(f);
  if (k < d) {
    for (auto& [v, fs] : incident) {
      std::vector<int> nb;
      for (int f : fs)
        for (int u : ref.facets[f])
          if (u != v) nb.push_back(u);
      std::sort(nb.begin(), nb.end());
      nb.erase(std::unique(nb.begin(), nb.end()), nb.end());
      if (!in_convex_hull(P, nb, v)) ref.vertices.push_back(v);
    }
    ref.facets.clear();
    return ref;
  }
  std::vector<int> root(nf);
  for (int f = 0; f < nf; ++f) root[f] = f;
  auto find = [&](int f) {
    while (root[f] != f) f = root[f] = root[root[f]];
    return f;
  };
  const auto orientation = K().orientation_d_object();
  for (int f = 0; f < nf; ++f) {
    const auto c = cells[f];
    for (int i = 0; i <= d; ++i) {
      if (t.is_infinite(c->vertex(i))) continue;
      const auto n = c->neighbor(i);
      const int g = cell_index.at(&*n);
      if (g < f) continue;
      std::vector<Point> pts;
      for (int v : ref.facets[f]) pts.push_back(to_point(P, v));
      pts.push_back(n->vertex(c->mirror_index(i))->point());
      if (orientation(pts.begin(), pts.end()) == CGAL::ZERO) root[find(f)] = find(g);
    }
  }
  std::map<int, std::vector<int>> face_points;  // polytope facet -> the points on it
  for (int f = 0; f < nf; ++f) {
    auto& pts = face_points[find(f)];
    pts.insert(pts.end(), ref.facets[f].begin(), ref.facets[f].end());
  }
  for (auto& [r, pts] : face_points) {
    std::sort(pts.begin(), pts.end());
    pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  }
  for (auto& [v, fs] : incident) {
    std::vector<int> common = face_points[find(fs[0])];
    for (int f : fs) {
      const auto& pts = face_points[find(f)];
      std::vector<int> both;
      std::set_intersection(common.begin(), common.end(), pts.begin(), pts.end(), std::back_inserter(both));
      common.swap(both);
    }
    if (common.size() == 1) ref.vertices.push_back(v);
  }
  return ref;
}

/// Column j -> the smallest column with the same coordinates.
std::vector<int> canonical_columns(const MatrixXd& P) {
  std::map<std::vector<double>, int> first;
  std::vector<int> c(P.cols());
  for (int j = 0; j < P.cols(); ++j) {
    std::vector<double> key(P.col(j).data(), P.col(j).data() + P.rows());
    c[j] = first.emplace(key, j).first->second;
  }
  return c;
}

enum class Match { exact, within_tolerance };

struct Stats {
  int sets = 0;
  std::map<int, int> per_dim;
  std::map<std::string, double> cgal_seconds;  // per kind of set and dimension
  double our_seconds = 0.0;
};

void compare(const MatrixXd& P, Match match, const std::string& what, Stats& stats) {
  SCOPED_TRACE(what + " d = " + std::to_string(P.rows()) + " n = " + std::to_string(P.cols()));
  const int d = static_cast<int>(P.rows());
  ++stats.sets;
  ++stats.per_dim[d];
  const auto t0 = std::chrono::steady_clock::now();
  const Reference ref = cgal_hull(P);
  stats.cgal_seconds[what.substr(0, what.find(' ')) + " d" + std::to_string(d)] +=
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto t1 = std::chrono::steady_clock::now();
  const grasp_tool::HullResult ours = grasp_tool::convex_hull(P);
  stats.our_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  const auto canon = canonical_columns(P);
  std::vector<int> ov;
  for (int v : ours.vertices) ov.push_back(canon[v]);
  std::sort(ov.begin(), ov.end());
  ov.erase(std::unique(ov.begin(), ov.end()), ov.end());
  ASSERT_EQ(ov.size(), ours.vertices.size()) << "two vertices at the same point";
  std::vector<int> rv = ref.vertices;
  std::sort(rv.begin(), rv.end());

  if (match == Match::exact) {
    ASSERT_EQ(ours.rank, ref.rank);
    EXPECT_EQ(ov, rv) << "vertex sets differ";
  } else {
    // Near-degenerate: our rank and vertices may drop what is within tolerance.
    EXPECT_LE(ours.rank, ref.rank);
    EXPECT_TRUE(std::includes(rv.begin(), rv.end(), ov.begin(), ov.end())) << "a vertex CGAL does not have";
  }
  if (ours.rank < d) {
    EXPECT_EQ(ours.num_facets(), 0);
    return;
  }
  hull_test::expect_valid_hull(P, ours);  // includes: every point inside within tolerance
  if (ref.rank < d) return;
  // Same facet hyperplanes: each CGAL boundary facet lies in one of our hyperplanes, and
  // each of our hyperplanes holds a CGAL facet. Most facets are the same simplex in both.
  const double tol = ours.tolerance;
  std::map<std::vector<int>, int> ours_by_vertices;
  for (int f = 0; f < ours.num_facets(); ++f) {
    std::vector<int> key;
    for (int j = 0; j < d; ++j) key.push_back(canon[ours.facets[std::size_t(f) * d + j]]);
    std::sort(key.begin(), key.end());
    ours_by_vertices.emplace(key, f);
  }
  auto holds = [&](int f, const std::vector<int>& facet) {
    const VectorXd a = ours.normal(f);
    for (int v : facet)
      if (std::abs(a.dot(P.col(v)) - ours.offsets[f]) > tol) return false;
    return true;
  };
  std::vector<char> used(ours.num_facets(), 0);
  std::vector<const std::vector<int>*> other;  // CGAL facets not among our simplices
  int unmatched = 0;
  for (const auto& facet : ref.facets) {
    std::vector<int> key = facet;
    std::sort(key.begin(), key.end());
    const auto it = ours_by_vertices.find(key);
    if (it != ours_by_vertices.end() && holds(it->second, facet))
      used[it->second] = 1;
    else
      other.push_back(&facet);
  }
  for (const auto* facet : other) {
    bool found = false;
    for (int f = 0; f < ours.num_facets(); ++f)
      if (holds(f, *facet)) {
        used[f] = 1;
        found = true;
      }
    if (!found) ++unmatched;
  }
  EXPECT_EQ(unmatched, 0) << "CGAL facets in none of our hyperplanes (of " << ref.facets.size() << ")";
  // Our simplices whose hyperplane holds no CGAL facet as a simplex may still share it with
  // one: check against every CGAL facet.
  for (int f = 0; f < ours.num_facets(); ++f)
    if (!used[f])
      for (const auto& facet : ref.facets)
        if (holds(f, facet)) {
          used[f] = 1;
          break;
        }
  if (match == Match::exact) {
    int unused = 0;
    for (char u : used) unused += !u;
    EXPECT_EQ(unused, 0) << "our facets whose hyperplane holds no CGAL facet";
  }
}

TEST(HullVsCgal, ThousandSets) {
  std::mt19937 rng(20240601);
  Stats stats;
  const auto t0 = std::chrono::steady_clock::now();
  std::uniform_int_distribution<int> small(-4, 4);
  for (int d = 2; d <= 7; ++d) {
    // Fewer and smaller sets in high dimension: the exact triangulation grows fast there.
    const int reps = d <= 4 ? 60 : d == 5 ? 25 : d == 6 ? 20 : 6;
    const int nmax = d <= 3 ? 200 : d <= 5 ? 60 : d == 6 ? 40 : 18;
    for (int r = 0; r < reps; ++r) {
      const int n = d + 2 + static_cast<int>(rng() % (nmax - d - 1));
      compare(hull_test::in_ball(d, n, rng), Match::exact, "ball", stats);
      compare(hull_test::on_sphere(d, n, rng), Match::exact, "sphere", stats);
      // Duplicates of a random set.
      compare(hull_test::with_duplicates(hull_test::in_ball(d, std::max(d + 1, n / 3), rng), 3, rng),
              Match::exact, "duplicates", stats);
      // Integer points in a lower-dimensional flat (exactly in it).
      {
        const int k = static_cast<int>(rng() % d);
        MatrixXd B(d, std::max(k, 1)), P(d, n);
        for (int i = 0; i < B.size(); ++i) B(i) = small(rng);
        VectorXd o(d), y(B.cols());
        for (int i = 0; i < d; ++i) o(i) = small(rng);
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < y.size(); ++i) y(i) = small(rng);
          P.col(j) = k == 0 ? o : VectorXd(o + B * y);
        }
        compare(P, Match::exact, "flat rank " + std::to_string(k), stats);
      }
    }
    // Cube corners and grids (many coplanar points), also rotated off the axes by a
    // permutation and a shuffle.
    for (int k = 2; k <= (d <= 3 ? 6 : d <= 5 ? 3 : 2); ++k) {
      const MatrixXd G = hull_test::cube_grid(d, k);
      compare(G, Match::exact, "grid " + std::to_string(k), stats);
      compare(hull_test::with_duplicates(G, 2, rng), Match::exact, "grid with duplicates", stats);
      MatrixXd J = G;
      std::uniform_real_distribution<double> jitter(-1e-12, 1e-12);
      for (int i = 0; i < J.size(); ++i) J(i) += jitter(rng);
      compare(J, Match::within_tolerance, "jittered grid", stats);
    }
  }
  // Grasp wrench spaces: n contacts x 8 friction-cone edges in 6-D.
  for (int r = 0; r < 40; ++r) {
    const int contacts = 3 + r % 2;
    const double mu = 0.2 + 0.1 * (r % 7);
    compare(hull_test::grasp_wrenches(contacts, 8, mu, rng), Match::exact, "wrenches", stats);
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::string dims;
  for (auto& [d, c] : stats.per_dim) dims += " d" + std::to_string(d) + ":" + std::to_string(c);
  std::printf("compared %d point sets with CGAL in %.1f s (%s)\n", stats.sets, secs, dims.c_str());
  for (auto& [kind, t] : stats.cgal_seconds)
    if (t > 0.5) std::printf("  CGAL time %-16s %.2f s\n", kind.c_str(), t);
  std::printf("  our hulls: %.2f s\n", stats.our_seconds);
  EXPECT_GE(stats.sets, 1000);
}

}  // namespace
