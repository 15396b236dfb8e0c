// Hull tests without CGAL: closed-form volumes, degenerate input, errors, allocation
// counting after warm-up, and one workspace per OpenMP thread.
#include "hull_sweep.hpp"
#include "hull_test_sets.hpp"

#include <omp.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>

#include "malloc_counter.hpp"

namespace {

using grasp_tool::convex_hull;
using grasp_tool::HullOptions;
using grasp_tool::HullResult;
using grasp_tool::HullWorkspace;
using hull_test::MatrixXd;
using hull_test::VectorXd;
using hull_test::near_degenerate_sweep;
using hull_test::orientation_errors;

double factorial(int d) {
  double f = 1.0;
  for (int k = 2; k <= d; ++k) f *= k;
  return f;
}

MatrixXd simplex_points(int d) {
  MatrixXd P = MatrixXd::Zero(d, d + 1);
  for (int i = 0; i < d; ++i) P(i, i + 1) = 1.0;
  return P;
}

MatrixXd cross_polytope(int d) {
  MatrixXd P = MatrixXd::Zero(d, 2 * d);
  for (int i = 0; i < d; ++i) {
    P(i, 2 * i) = 1.0;
    P(i, 2 * i + 1) = -1.0;
  }
  return P;
}

int count_distinct_planes(const HullResult& h) {
  return static_cast<int>(hull_test::distinct_planes(hull_test::hull_planes(h, 1.0), 1e-9).size());
}

std::vector<int> iota_vec(int n) {
  std::vector<int> v(n);
  for (int i = 0; i < n; ++i) v[i] = i;
  return v;
}

TEST(Hull, SimplexVolume) {
  for (int d = 2; d <= 8; ++d) {
    const MatrixXd P = simplex_points(d);
    const HullResult h = convex_hull(P);
    hull_test::expect_valid_hull(P, h);
    EXPECT_EQ(h.num_facets(), d + 1);
    EXPECT_NEAR(h.volume, 1.0 / factorial(d), 1e-12) << "d = " << d;
    EXPECT_EQ(h.vertices, iota_vec(d + 1));
  }
}

TEST(Hull, CubeVolumeAndFacets) {
  for (int d = 2; d <= 7; ++d) {
    // Side 3, translated: volume 3^d, 2d distinct facet hyperplanes.
    MatrixXd P = hull_test::cube_grid(d, 2);
    P = (3.0 * P).colwise() + VectorXd::Constant(d, -7.5);
    const HullResult h = convex_hull(P);
    hull_test::expect_valid_hull(P, h);
    EXPECT_NEAR(h.volume, std::pow(3.0, d), 1e-9 * std::pow(3.0, d)) << "d = " << d;
    EXPECT_EQ(h.vertices, iota_vec(1 << d));
    EXPECT_EQ(count_distinct_planes(h), 2 * d) << "d = " << d;
  }
}

TEST(Hull, CrossPolytopeVolume) {
  for (int d = 2; d <= 8; ++d) {
    const MatrixXd P = cross_polytope(d);
    const HullResult h = convex_hull(P);
    hull_test::expect_valid_hull(P, h);
    EXPECT_EQ(h.num_facets(), 1 << d);  // simplicial already: one simplex per orthant
    EXPECT_NEAR(h.volume, std::pow(2.0, d) / factorial(d), 1e-12) << "d = " << d;
    for (int f = 0; f < h.num_facets(); ++f) EXPECT_NEAR(h.offsets[f], 1.0 / std::sqrt(double(d)), 1e-12);
  }
}

TEST(Hull, CubeGridKeepsOnlyCorners) {
  for (int d = 2; d <= 5; ++d) {
    const int k = d <= 3 ? 5 : 3;
    const MatrixXd P = hull_test::cube_grid(d, k);
    const HullResult h = convex_hull(P);
    hull_test::expect_valid_hull(P, h);
    std::vector<int> corners;
    for (int j = 0; j < P.cols(); ++j) {
      bool corner = true;
      for (int i = 0; i < d; ++i) corner = corner && (P(i, j) == 0.0 || P(i, j) == 1.0);
      if (corner) corners.push_back(j);
    }
    EXPECT_EQ(h.vertices, corners) << "d = " << d;
    EXPECT_NEAR(h.volume, 1.0, 1e-12) << "d = " << d;
    EXPECT_EQ(count_distinct_planes(h), 2 * d);
  }
}

TEST(Hull, JitteredGridWithinTolerance) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1e-12, 1e-12);
  for (int d = 2; d <= 4; ++d) {
    MatrixXd P = hull_test::cube_grid(d, 4);
    for (int j = 0; j < P.cols(); ++j)
      for (int i = 0; i < d; ++i) P(i, j) += u(rng);
    const HullResult h = convex_hull(P);
    hull_test::expect_valid_hull(P, h);
    EXPECT_EQ(static_cast<int>(h.vertices.size()), 1 << d) << "d = " << d;
    EXPECT_NEAR(h.volume, 1.0, 1e-9);
  }
}

TEST(Hull, DuplicatesAndPointsOnFacets) {
  std::mt19937 rng(3);
  for (int d = 2; d <= 6; ++d) {
    const MatrixXd base = cross_polytope(d);
    // Midpoints of cross-polytope edges lie on its boundary (on facets' ridges).
    MatrixXd P(d, 2 * d + d * (d - 1));
    P.leftCols(2 * d) = base;
    int c = 2 * d;
    for (int i = 0; i < d; ++i)
      for (int j = i + 1; j < d; ++j) P.col(c++) = 0.5 * (base.col(2 * i) + base.col(2 * j + 1));
    for (int i = 0; i < d; ++i)
      for (int j = i + 1; j < d && c < P.cols(); ++j) P.col(c++) = 0.5 * (base.col(2 * i + 1) + base.col(2 * j));
    const MatrixXd Q = hull_test::with_duplicates(P, 3, rng);
    const HullResult h = convex_hull(Q);
    hull_test::expect_valid_hull(Q, h);
    EXPECT_EQ(static_cast<int>(h.vertices.size()), 2 * d);
    EXPECT_NEAR(h.volume, std::pow(2.0, d) / factorial(d), 1e-12);
  }
}

TEST(Hull, FixedAndGeneralPathsAgree) {
  std::mt19937 rng(11);
  for (int d : {3, 6}) {
    for (int t = 0; t < 20; ++t) {
      const MatrixXd P = t % 2 ? hull_test::in_ball(d, 60, rng) : hull_test::grasp_wrenches(4, 8, 0.5, rng);
      HullOptions general;
      general.force_general_path = true;
      const HullResult a = convex_hull(P), b = convex_hull(P, general);
      hull_test::expect_valid_hull(P, a);
      hull_test::expect_valid_hull(P, b);
      EXPECT_EQ(a.vertices, b.vertices);
      EXPECT_EQ(a.num_facets(), b.num_facets());
      EXPECT_NEAR(a.volume, b.volume, 1e-12 * a.volume);
    }
  }
}

TEST(Hull, RandomSetsInvariants) {
  std::mt19937 rng(5);
  for (int d = 2; d <= 8; ++d)
    for (int t = 0; t < 10; ++t) {
      const int n = d + 1 + static_cast<int>(rng() % 80);
      const MatrixXd P = t % 2 ? hull_test::on_sphere(d, n, rng) : hull_test::in_ball(d, n, rng);
      const HullResult h = convex_hull(P);
      hull_test::expect_valid_hull(P, h);
      if (t % 2) EXPECT_EQ(static_cast<int>(h.vertices.size()), n);  // all on the sphere
    }
}

// A large user tolerance used to let a vertex end up far above a facet (0.2 with tolerance
// 1.1e-4 on a 5-contact wrench set): the cone over a facet visible as coplanar dips below its
// plane by up to the coplanarity margin, times a lever arm. Tolerance 0 used to throw (the
// visible region was not a ball). Every point must be within the tolerance used.
TEST(Hull, LargeAndZeroTolerances) {
  std::mt19937 rng(11);
  for (const double rel : {1e-3, 1e-4, 1e-6, 1e-8, 0.0})
    for (int t = 0; t < 12; ++t) {
      const MatrixXd P = t % 3 == 2 ? hull_test::on_sphere(3, 400, rng)
                                    : hull_test::grasp_wrenches(3 + t % 4, 8, 0.5, rng);
      HullOptions opt;
      opt.relative_tolerance = rel;
      HullResult h;
      ASSERT_NO_THROW(h = convex_hull(P, opt)) << "relative tolerance " << rel << ", set " << t;
      if (rel > 0.0) {
        SCOPED_TRACE("relative tolerance " + std::to_string(rel) + ", set " + std::to_string(t));
        hull_test::expect_valid_hull(P, h);
      } else {  // containment up to rounding
        double worst = 0.0;
        for (int f = 0; f < h.num_facets(); ++f)
          worst = std::max(worst, (h.normal(f).transpose() * P).maxCoeff() - h.offsets[f]);
        EXPECT_LE(worst, 1e-13) << "set " << t;
      }
    }
}

// Near-duplicates (pairs 1e-7 apart) and grids jittered by 1e-7: a facet visible from p with
// p just below its plane, p close to the ridge's affine hull (p's near-twin is a ridge
// vertex), used to fold the cone: a vertex ended up 5e-4 above a facet with tol 1e-10.
// Near-duplicates and grids jittered by 1e-11 to 1e-7 (around the tolerance, 1e-10): a cone
// facet over a facet with p just below its plane, p close to the ridge, used to fold (a vertex
// 5e-4 above a facet), a sliver facet's plane is tilted by rounding more than tol far from it,
// and the facet complex could break (a duplicated 4-contact wrench set: wrong by 0.4, or a
// throw). The contract now: the result contains every point within result.tolerance (widened
// 10x at a time up to 1e-6 of the scale when the check fails), or a std::runtime_error says
// why; never a silently wrong hull. Facet orientation on the same sets:
// NearDuplicatesKeepFacetOrientation.
TEST(Hull, NearDuplicatesGiveAContainingHullOrAClearError) {
  int returned = 0;
  near_degenerate_sweep(
      [&](const MatrixXd& P, const HullResult& h, const std::string& where) {
        ++returned;
        ASSERT_EQ(h.rank, P.rows()) << where;
        EXPECT_LE(h.tolerance, 1e-6 * P.cwiseAbs().maxCoeff()) << where;
        double worst = 0.0;
        for (int f = 0; f < h.num_facets(); ++f)
          worst = std::max(worst, (h.normal(f).transpose() * P).maxCoeff() - h.offsets[f]);
        EXPECT_LE(worst, h.tolerance) << where << ": a point lies outside the hull";
      },
      [](const std::string& what) { EXPECT_NE(what.find("convex_hull:"), std::string::npos); });
  EXPECT_GE(returned, 100);  // of 108: an error is the exception
}

// The near-degenerate sweep above: every facet's vertex order agrees with its outward normal.
// Before, 51 facets of its 107 hulls came out inverted (geometrically and combinatorially
// consistent with their neighbours: a cone facet built over a ridge with p just below both
// facets there but beyond the ridge, over the horizon facet, overlapped it inside out), and
// 6 ridges were inconsistent (a visible region pinched at a (d-2)-face, its four ridges paired
// arbitrarily). Random points: the same convention, no errors.
TEST(Hull, NearDuplicatesKeepFacetOrientation) {
  int hulls = 0, facets = 0, inverted = 0, ridges = 0;
  near_degenerate_sweep(
      [&](const MatrixXd& P, const HullResult& h, const std::string& where) {
        const auto [inv, rid] = orientation_errors(P, h);
        EXPECT_EQ(inv, 0) << where << ": inverted facets";
        EXPECT_EQ(rid, 0) << where << ": inconsistent ridges";
        ++hulls;
        facets += h.num_facets();
        inverted += inv;
        ridges += rid;
      },
      [](const std::string&) {});  // NearDuplicatesGiveAContainingHullOrAClearError counts them
  EXPECT_GE(hulls, 100);
  EXPECT_GT(facets, 100000);  // the sweep is not vacuous
  EXPECT_EQ(inverted, 0);
  EXPECT_EQ(ridges, 0);
  std::mt19937 rng2(5);
  for (int d = 2; d <= 7; ++d)
    for (int t = 0; t < 4; ++t) {
      const MatrixXd P = t % 2 ? hull_test::on_sphere(d, 3 * d + 10, rng2) : hull_test::in_ball(d, 3 * d + 10, rng2);
      const auto [inv, rid] = orientation_errors(P, convex_hull(P));
      EXPECT_EQ(inv, 0) << "random points, d " << d;
      EXPECT_EQ(rid, 0) << "random points, d " << d;
    }
}

TEST(Hull, LowerDimensionalFlat) {
  std::mt19937 rng(2);
  for (int d = 2; d <= 7; ++d)
    for (int rank = 0; rank < d; ++rank) {
      const MatrixXd P = hull_test::in_flat(d, rank, 30, rng);
      const HullResult h = convex_hull(P);
      EXPECT_EQ(h.rank, rank) << "d = " << d;
      EXPECT_EQ(h.num_facets(), 0);
      EXPECT_EQ(h.volume, 0.0);
      ASSERT_EQ(h.affine_basis.rows(), d);
      ASSERT_EQ(h.affine_basis.cols(), rank);
      EXPECT_TRUE((h.affine_basis.transpose() * h.affine_basis).isApprox(Eigen::MatrixXd::Identity(rank, rank), 1e-12));
      // Every point is in the flat: origin + basis * coordinates.
      for (int j = 0; j < P.cols(); ++j) {
        const VectorXd r = P.col(j) - h.affine_origin;
        EXPECT_LE((r - h.affine_basis * (h.affine_basis.transpose() * r)).norm(), 1e-9);
      }
      if (rank == 0) EXPECT_EQ(h.vertices, std::vector<int>{0});
      if (rank == 1) EXPECT_EQ(h.vertices.size(), 2u);
      if (rank >= 2) {
        // Vertices: those of the hull of the coordinates within the flat.
        const MatrixXd Y = h.affine_basis.transpose() * (P.colwise() - h.affine_origin);
        const HullResult low = convex_hull(Y);
        EXPECT_EQ(low.rank, rank);
        EXPECT_EQ(h.vertices, low.vertices);
      }
    }
}

TEST(Hull, SquareInAPlaneOf3D) {
  // A 4 x 4 grid on the plane z = x + y: rank 2, the four corners.
  MatrixXd P(3, 16);
  for (int j = 0; j < 16; ++j) P.col(j) << j % 4, j / 4, j % 4 + j / 4;
  const HullResult h = convex_hull(P);
  EXPECT_EQ(h.rank, 2);
  EXPECT_EQ(h.vertices, (std::vector<int>{0, 3, 12, 15}));
  // Collinear points: rank 1, the two ends.
  MatrixXd L(3, 5);
  for (int j = 0; j < 5; ++j) L.col(j) << 2 - j, 1, 2 * (2 - j);
  const HullResult l = convex_hull(L);
  EXPECT_EQ(l.rank, 1);
  EXPECT_EQ(l.vertices, (std::vector<int>{0, 4}));
  // Fewer than d + 1 points.
  const HullResult few = convex_hull(MatrixXd::Random(6, 4));
  EXPECT_EQ(few.rank, 3);
  EXPECT_EQ(few.vertices.size(), 4u);
}

TEST(Hull, ErrorsNameTheProblem) {
  auto message = [](const MatrixXd& P, HullOptions o = {}) {
    try {
      convex_hull(P, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  MatrixXd P = MatrixXd::Random(3, 10);
  P(1, 7) = std::nan("");
  EXPECT_NE(message(P).find("column 7"), std::string::npos) << message(P);
  EXPECT_NE(message(P).find("NaN"), std::string::npos);
  P(1, 7) = 0.0;
  P(2, 4) = -INFINITY;
  EXPECT_NE(message(P).find("column 4"), std::string::npos) << message(P);
  EXPECT_NE(message(MatrixXd(3, 0)).find("no points"), std::string::npos);
  EXPECT_NE(message(MatrixXd::Random(1, 5)).find("got 1 x 5"), std::string::npos);
  EXPECT_NE(message(MatrixXd::Random(9, 20)).find("got 9 x 20"), std::string::npos);
  HullOptions bad;
  bad.relative_tolerance = -1.0;
  EXPECT_NE(message(MatrixXd::Random(3, 10), bad).find("relative_tolerance"), std::string::npos);
  bad.relative_tolerance = -1e-9;  // the value itself, not std::to_string's "-0.000000"
  EXPECT_NE(message(MatrixXd::Random(3, 10), bad).find("got -1e-09"), std::string::npos)
      << message(MatrixXd::Random(3, 10), bad);
}

TEST(Hull, NoAllocationAfterWarmUp) {
  GRASP_TOOL_SKIP_WITHOUT_MALLOC_COUNTER();
  std::mt19937 rng(13);
  std::vector<MatrixXd> sets;
  for (int t = 0; t < 120; ++t) sets.push_back(hull_test::grasp_wrenches(3 + t % 6, 8, 0.3 + 0.1 * (t % 5), rng));
  HullWorkspace ws;
  HullResult res;
  HullOptions opt;
  for (int rep = 0; rep < 2; ++rep)  // warm-up: buffers grow to the largest size seen
    for (const auto& P : sets) convex_hull(P, opt, ws, res);
  const long before = g_allocations.load();
  long facets = 0;
  for (const auto& P : sets) {
    convex_hull(P, opt, ws, res);
    facets += res.num_facets();
  }
  const long after = g_allocations.load();
  EXPECT_EQ(after - before, 0) << "allocations while hulling " << sets.size() << " sets of 24..64 points";
  EXPECT_GT(facets, 100 * static_cast<long>(sets.size()));
  // The counter does see allocations (the test could fail).
  const long c0 = g_allocations.load();
  std::vector<int>* v = new std::vector<int>(1000);
  delete v;
  EXPECT_GE(g_allocations.load() - c0, 2);
}

TEST(Hull, WorkspaceReusedAcrossDimensionsAndSizes) {
  // Buffers laid out for one dimension are reused by another: results must equal those of
  // a fresh workspace.
  std::mt19937 rng(19);
  HullWorkspace ws;
  HullResult res;
  for (int t = 0; t < 60; ++t) {
    const int d = 2 + static_cast<int>(rng() % 7);
    const int n = d + 1 + static_cast<int>(rng() % (t % 3 == 0 && d <= 3 ? 3000 : 60));
    const MatrixXd P = t % 4 == 0 ? hull_test::on_sphere(d, n, rng)
                       : t % 4 == 1 ? hull_test::grasp_wrenches(3 + t % 5, 8, 0.5, rng)
                                    : hull_test::in_ball(d, n, rng);
    convex_hull(P, HullOptions{}, ws, res);
    const HullResult fresh = convex_hull(P);
    EXPECT_EQ(res.vertices, fresh.vertices);
    EXPECT_EQ(res.facets, fresh.facets);
    EXPECT_EQ(res.neighbors, fresh.neighbors);
    EXPECT_EQ(res.volume, fresh.volume);
    if (d <= 4) hull_test::expect_valid_hull(P, res);
  }
}

TEST(Hull, OneWorkspacePerThread) {
  std::mt19937 rng(17);
  std::vector<MatrixXd> sets;
  for (int t = 0; t < 200; ++t) sets.push_back(hull_test::grasp_wrenches(3 + t % 5, 8, 0.5, rng));
  std::vector<HullResult> serial(sets.size()), parallel(sets.size());
  for (std::size_t i = 0; i < sets.size(); ++i) serial[i] = convex_hull(sets[i]);
#pragma omp parallel num_threads(4)
  {
    HullWorkspace ws;
    HullResult res;
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < static_cast<int>(sets.size()); ++i) {
      convex_hull(sets[i], HullOptions{}, ws, res);
      parallel[i] = res;
    }
  }
  for (std::size_t i = 0; i < sets.size(); ++i) {
    EXPECT_EQ(serial[i].vertices, parallel[i].vertices);
    EXPECT_EQ(serial[i].facets, parallel[i].facets);
    EXPECT_EQ(serial[i].volume, parallel[i].volume);
  }
}

}  // namespace
