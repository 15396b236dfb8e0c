// Tests of search.hpp: the paper's schedule, determinism across thread counts, constraints,
// and optima checked against exhaustive enumeration and a closed form.
#include "grasp_tool/search.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <set>

namespace gt = grasp_tool;

namespace {

// K points of a Fibonacci lattice on the sphere of radius r centred at the origin, inward
// normals.
void sphere_sample(int K, double r, Eigen::Matrix3Xd& P, Eigen::Matrix3Xd& N) {
  P.resize(3, K);
  N.resize(3, K);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int k = 0; k < K; ++k) {
    const double z = 1.0 - (2.0 * k + 1.0) / K;
    const double s = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d u(s * std::cos(golden * k), s * std::sin(golden * k), z);
    P.col(k) = r * u;
    N.col(k) = -u;
  }
}

// A q x q grid on each face of the cube [-h, h]^3 (cell centres), inward normals.
void cube_sample(int q, double h, Eigen::Matrix3Xd& P, Eigen::Matrix3Xd& N) {
  P.resize(3, 6 * q * q);
  N.resize(3, 6 * q * q);
  int k = 0;
  for (int axis = 0; axis < 3; ++axis)
    for (double side : {-1.0, 1.0})
      for (int a = 0; a < q; ++a)
        for (int b = 0; b < q; ++b) {
          Eigen::Vector3d p;
          const int u = (axis + 1) % 3, v = (axis + 2) % 3;
          p[axis] = side * h;
          p[u] = -h + (2.0 * a + 1.0) * h / q;
          p[v] = -h + (2.0 * b + 1.0) * h / q;
          P.col(k) = p;
          N.col(k) = Eigen::Vector3d::Zero();
          N(axis, k) = -side;
          ++k;
        }
}

gt::GraspProblem make_problem(const Eigen::Matrix3Xd& P, const Eigen::Matrix3Xd& N, double mu,
                              double rho, gt::GwsType gws = gt::GwsType::L1) {
  gt::WrenchSpaceOptions o;
  o.torque_scale = rho;
  o.gws = gws;
  return gt::GraspProblem(P, N, mu, o);
}

// Best objective over every n-subset of the sample (the oracle), by recursion.
double exhaustive_best(const gt::GraspProblem& gp, int n, gt::GraspType type) {
  gt::GraspWorkspace ws;
  const int K = gp.num_samples();
  std::vector<int> idx(static_cast<std::size_t>(n));
  double best = type == gt::GraspType::Power ? 0.0 : std::numeric_limits<double>::infinity();
  std::function<void(int, int)> rec = [&](int depth, int from) {
    if (depth == n) {
      const gt::GraspQuality q = gt::evaluate_grasp(gp, idx.data(), n, ws);
      if (!gt::qualifies(q)) return;
      best = type == gt::GraspType::Power ? std::max(best, q.epsilon) : std::min(best, q.precision);
      return;
    }
    for (int k = from; k < K; ++k) {
      idx[static_cast<std::size_t>(depth)] = k;
      rec(depth + 1, k + 1);
    }
  };
  rec(0, 0);
  return best;
}

void expect_valid(const gt::SearchProblem& sp, const gt::GraspRecord& r) {
  ASSERT_EQ(static_cast<int>(r.indices.size()), sp.contacts());
  EXPECT_TRUE(sp.grasp_ok(r.indices.data()));
  // Re-evaluated independently: force closure, and the stored quality is the true one.
  gt::GraspWorkspace ws;
  const gt::GraspQuality q = gt::evaluate_grasp(sp.grasp_problem(), r.indices.data(), sp.contacts(),
                                                ws, gt::EvalMethod::FullHull);
  EXPECT_TRUE(q.force_closure);
  EXPECT_NEAR(q.epsilon, r.quality.epsilon, 1e-9);
  EXPECT_NEAR(q.precision, r.quality.precision, 1e-9);
}

// Checks every returned grasp against the constraints, with distances computed here.
void expect_constraints(const gt::SearchProblem& sp, const gt::SearchResult& r, double aperture,
                        double spacing, const Eigen::AlignedBox3d& box) {
  const auto& P = sp.grasp_problem().points();
  std::vector<gt::GraspRecord> all = r.ggl;
  all.push_back(r.best);
  for (const auto& g : all) {
    for (std::size_t a = 0; a < g.indices.size(); ++a) {
      EXPECT_FALSE(box.contains(P.col(g.indices[a])));
      for (std::size_t b = 0; b < a; ++b) {
        const double d = (P.col(g.indices[a]) - P.col(g.indices[b])).norm();
        EXPECT_LE(d, aperture);
        EXPECT_GE(d, spacing);
      }
    }
    expect_valid(sp, g);
  }
}

}  // namespace

TEST(SearchProblem, RejectsBadArguments) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(50, 0.05, P, N);
  const gt::GraspProblem gp = make_problem(P, N, 0.5, 0.05);
  EXPECT_THROW(gt::SearchProblem(gp, 1, gt::GraspType::Power), std::invalid_argument);
  EXPECT_THROW(gt::SearchProblem(gp, 7, gt::GraspType::Power), std::invalid_argument);
  gt::GraspConstraints c;
  c.max_aperture = 0.0;
  EXPECT_THROW(gt::SearchProblem(gp, 3, gt::GraspType::Power, c), std::invalid_argument);
  c = gt::GraspConstraints{};
  c.min_spacing = -1.0;
  EXPECT_THROW(gt::SearchProblem(gp, 3, gt::GraspType::Power, c), std::invalid_argument);
  c = gt::GraspConstraints{};
  c.allowed.assign(10, 1);
  try {
    gt::SearchProblem(gp, 3, gt::GraspType::Power, c);
    FAIL() << "a mask of the wrong size was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("allowed"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("50"), std::string::npos) << e.what();
  }
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
  gt::SearchOptions o;
  o.max_evaluations = -1;
  EXPECT_THROW(gt::optimize_grasp(sp, o), std::invalid_argument);
  o = gt::SearchOptions{};
  o.mutation_probability = 1.5;
  EXPECT_THROW(gt::optimize_grasp(sp, o), std::invalid_argument);
}

TEST(SearchProblem, NeighboursAreTheNearestAllowedSamples) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(120, 0.05, P, N);
  const gt::GraspProblem gp = make_problem(P, N, 0.5, 0.05);
  gt::GraspConstraints c;
  c.exclude.emplace_back(Eigen::Vector3d(-1, -1, 0.02), Eigen::Vector3d(1, 1, 1));  // a cap
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power, c, 6);
  for (int k : sp.allowed_samples()) EXPECT_LT(P(2, k), 0.02);
  ASSERT_EQ(sp.num_neighbors(), 6);
  for (int i = 0; i < 120; ++i) {
    std::vector<std::pair<double, int>> d;
    for (int j : sp.allowed_samples())
      if (j != i) d.push_back({(P.col(i) - P.col(j)).norm(), j});
    std::sort(d.begin(), d.end());
    for (int a = 0; a < 6; ++a) {
      EXPECT_TRUE(sp.is_allowed(sp.neighbors(i)[a]));
      EXPECT_NEAR((P.col(i) - P.col(sp.neighbors(i)[a])).norm(), d[static_cast<std::size_t>(a)].first, 1e-15);
    }
  }
}

// The paper's GA: 40 generations, 2 children each, a population of 6, the evaluation count
// = initial random draws + evaluated children, the best never gets worse, same seed same run.
TEST(SearchPaper, FollowsItsSchedule) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(300, 0.05, P, N);
  const gt::GraspProblem gp = make_problem(P, N, 0.5, 0.05);
  for (gt::GraspType type : {gt::GraspType::Power, gt::GraspType::Precision}) {
    const gt::SearchProblem sp(gp, 3, type);
    gt::SearchOptions o;
    o.strategy = gt::SearchStrategy::Paper;
    o.seed = 11;
    const gt::SearchResult r = gt::optimize_grasp(sp, o);
    ASSERT_TRUE(r.found);
    EXPECT_EQ(r.stats.generations, 40);
    EXPECT_EQ(r.stats.children, 80);
    EXPECT_EQ(r.stats.evaluations, r.stats.seed_evaluations + r.stats.children - r.stats.infeasible);
    EXPECT_GE(r.stats.seed_evaluations, 6);
    EXPECT_EQ(r.stats.threads, 1);
    ASSERT_EQ(r.history.size(), 41u);
    EXPECT_EQ(r.ggl.size(), 6u);
    for (std::size_t g = 1; g < r.history.size(); ++g) {
      if (type == gt::GraspType::Power) EXPECT_GE(r.history[g], r.history[g - 1]);
      else EXPECT_LE(r.history[g], r.history[g - 1]);
    }
    EXPECT_EQ(r.history.back(), gt::objective_value(r.best.quality, type));
    for (const auto& g : r.ggl) expect_valid(sp, g);
    for (std::size_t a = 1; a < r.ggl.size(); ++a) {  // sorted best first
      if (type == gt::GraspType::Power) EXPECT_GE(r.ggl[a - 1].quality.epsilon, r.ggl[a].quality.epsilon);
      else EXPECT_LE(r.ggl[a - 1].quality.precision, r.ggl[a].quality.precision);
    }
    const gt::SearchResult again = gt::optimize_grasp(sp, o);
    EXPECT_EQ(again.best.indices, r.best.indices);
    EXPECT_EQ(again.stats.evaluations, r.stats.evaluations);
    EXPECT_EQ(again.history, r.history);
  }
}

// The paper's initial population is only the first `population` force-closure draws: with
// 2 contacts (never force closure) it stops at its budget and finds nothing.
TEST(SearchPaper, StopsAtItsBudget) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(100, 0.05, P, N);
  const gt::GraspProblem gp = make_problem(P, N, 0.5, 0.05);
  const gt::SearchProblem sp(gp, 2, gt::GraspType::Power);
  gt::SearchOptions o;
  o.strategy = gt::SearchStrategy::Paper;
  o.max_evaluations = 500;
  const gt::SearchResult r = gt::optimize_grasp(sp, o);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.stats.evaluations, 500);
  EXPECT_EQ(r.stats.force_closure, 0);
  EXPECT_EQ(r.stats.generations, 0);
}

TEST(SearchDefault, SameResultForOneAndTwoThreads) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(400, 0.05, P, N);
  const gt::GraspProblem gp = make_problem(P, N, 0.4, 0.05);
  for (gt::GraspType type : {gt::GraspType::Power, gt::GraspType::Precision}) {
    const gt::SearchProblem sp(gp, 3, type);
    gt::SearchOptions o;
    o.seed = 5;
    o.max_evaluations = 1500;
    o.threads = 1;
    const gt::SearchResult one = gt::optimize_grasp(sp, o);
    o.threads = 2;
    const gt::SearchResult two = gt::optimize_grasp(sp, o);
    ASSERT_TRUE(one.found);
    EXPECT_EQ(one.best.indices, two.best.indices);
    EXPECT_EQ(one.best.quality.epsilon, two.best.quality.epsilon);
    EXPECT_EQ(one.stats.evaluations, two.stats.evaluations);
    EXPECT_EQ(one.stats.force_closure, two.stats.force_closure);
    EXPECT_EQ(one.history, two.history);
    ASSERT_EQ(one.ggl.size(), two.ggl.size());
    for (std::size_t i = 0; i < one.ggl.size(); ++i) EXPECT_EQ(one.ggl[i].indices, two.ggl[i].indices);
    EXPECT_LE(one.stats.evaluations, 1500 + 64);  // the budget, overshot by at most a task step
  }
}

// Every grasp returned (best and GGL) by both strategies is force closure and respects the
// aperture, spacing and excluded box, checked with distances computed here.
TEST(Search, ReturnedGraspsRespectEveryConstraint) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(500, 0.05, P, N);
  const gt::GraspProblem gp = make_problem(P, N, 0.5, 0.05);
  gt::GraspConstraints c;
  c.max_aperture = 0.085;
  c.min_spacing = 0.02;
  const Eigen::AlignedBox3d box(Eigen::Vector3d(-1, -1, 0.03), Eigen::Vector3d(1, 1, 1));
  c.exclude.push_back(box);
  c.allowed.assign(500, 1);
  for (int k = 0; k < 500; k += 7) c.allowed[static_cast<std::size_t>(k)] = 0;
  for (gt::GraspType type : {gt::GraspType::Power, gt::GraspType::Precision}) {
    const gt::SearchProblem sp(gp, 3, type, c);
    for (int k : sp.allowed_samples()) EXPECT_NE(k % 7, 0);
    for (gt::SearchStrategy s : {gt::SearchStrategy::Paper, gt::SearchStrategy::Default}) {
      gt::SearchOptions o;
      o.strategy = s;
      o.seed = 3;
      o.max_evaluations = s == gt::SearchStrategy::Default ? 1500 : 0;
      const gt::SearchResult r = gt::optimize_grasp(sp, o);
      ASSERT_TRUE(r.found);
      expect_constraints(sp, r, c.max_aperture, c.min_spacing, box);
    }
  }
}

// Constraints that no grasp satisfies: no result, no hang, no crash.
TEST(Search, ImpossibleConstraintsFindNothing) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(100, 0.05, P, N);
  const gt::GraspProblem gp = make_problem(P, N, 0.5, 0.05);
  gt::GraspConstraints c;
  c.max_aperture = 0.001;  // below the sample spacing
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power, c);
  for (gt::SearchStrategy s : {gt::SearchStrategy::Paper, gt::SearchStrategy::Default}) {
    gt::SearchOptions o;
    o.strategy = s;
    const gt::SearchResult r = gt::optimize_grasp(sp, o);
    EXPECT_FALSE(r.found);
    EXPECT_EQ(r.stats.evaluations, 0);
  }
}

// Sphere of radius R = rho centred at the centre of mass, normals through the centre: with
// p - c = -R n and f_j = n + mu t_j (t_j a unit tangent), the torque part of every primitive
// wrench is (p - c) x f_j / rho = -mu (n x t_j), of norm mu, and the force part has norm
// sqrt(1 + mu^2). So every primitive wrench has norm sqrt(1 + 2 mu^2), and (L1) the precision
// measure of every force-closure grasp is exactly sqrt(1 + 2 mu^2): the precision optimum.
TEST(SearchDefault, SpherePrecisionOptimumIsTheClosedForm) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(200, 0.04, P, N);
  const double mu = 0.3;
  const gt::GraspProblem gp = make_problem(P, N, mu, 0.04);
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Precision);
  gt::SearchOptions o;
  o.max_evaluations = 500;
  const gt::SearchResult r = gt::optimize_grasp(sp, o);
  ASSERT_TRUE(r.found);
  EXPECT_NEAR(r.best.quality.precision, std::sqrt(1 + 2 * mu * mu), 1e-12);
  expect_valid(sp, r.best);
}

// Power optimum against exhaustive enumeration of every triple of a 40-point sphere sample
// (9880 grasps) and every 4-subset of a 24-point cube sample (10626 grasps): the default
// strategy must find the exact optimum, for several seeds.
TEST(SearchDefault, FindsTheExhaustiveOptimum) {
  struct Case {
    int n;
    bool cube;
  };
  for (const Case& cs : {Case{3, false}, Case{4, true}}) {
    Eigen::Matrix3Xd P, N;
    if (cs.cube) cube_sample(2, 0.03, P, N);
    else sphere_sample(40, 0.05, P, N);
    const gt::GraspProblem gp = make_problem(P, N, 0.5, 0.05);
    const double oracle = exhaustive_best(gp, cs.n, gt::GraspType::Power);
    ASSERT_GT(oracle, 0.0);
    const gt::SearchProblem sp(gp, cs.n, gt::GraspType::Power);
    for (std::uint64_t seed : {0u, 1u, 2u}) {
      gt::SearchOptions o;
      o.seed = seed;
      o.max_evaluations = 1000;
      const gt::SearchResult r = gt::optimize_grasp(sp, o);
      ASSERT_TRUE(r.found);
      EXPECT_NEAR(r.best.quality.epsilon, oracle, 1e-12) << "n " << cs.n << " seed " << seed;
      expect_valid(sp, r.best);
    }
  }
}

// The default beats the paper's GA on average over seeds (sphere with an off-centre
// reference, so that the optimum is unique up to the lattice).
TEST(SearchDefault, BeatsThePaperOnAverage) {
  Eigen::Matrix3Xd P, N;
  cube_sample(6, 0.03, P, N);
  gt::WrenchSpaceOptions opt;
  opt.torque_scale = 0.05;
  opt.center = Eigen::Vector3d(0.01, -0.005, 0.0);
  const gt::GraspProblem gp(P, N, 0.4, opt);
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
  double paper = 0, ours = 0;
  for (std::uint64_t seed = 0; seed < 5; ++seed) {
    gt::SearchOptions o;
    o.seed = seed;
    o.strategy = gt::SearchStrategy::Paper;
    paper += gt::optimize_grasp(sp, o).best.quality.epsilon;
    o.strategy = gt::SearchStrategy::Default;
    o.max_evaluations = 1500;
    ours += gt::optimize_grasp(sp, o).best.quality.epsilon;
  }
  EXPECT_GT(ours, paper * 1.05);
}

TEST(Search, ProgressIsReportedAndCanCancel) {
  Eigen::Matrix3Xd P, N;
  sphere_sample(300, 0.05, P, N);
  const gt::GraspProblem gp = make_problem(P, N, 0.5, 0.05);
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
  gt::SearchOptions o;
  o.max_evaluations = 800;
  std::vector<std::pair<std::int64_t, std::int64_t>> calls;
  gt::SearchResult r = gt::optimize_grasp(sp, o, [&](std::int64_t d, std::int64_t t) {
    calls.push_back({d, t});
    return true;
  });
  ASSERT_FALSE(calls.empty());
  EXPECT_EQ(calls.back().first, calls.back().second);
  EXPECT_EQ(calls.back().second, 800);
  for (std::size_t i = 1; i < calls.size(); ++i) EXPECT_GE(calls[i].first, calls[i - 1].first);
  EXPECT_FALSE(r.stats.cancelled);

  int count = 0;
  r = gt::optimize_grasp(sp, o, [&](std::int64_t, std::int64_t) { return ++count < 1; });
  EXPECT_TRUE(r.stats.cancelled);
  EXPECT_LT(r.stats.evaluations, 800);
}
