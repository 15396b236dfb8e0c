// Tests of the certificate (SearchOptions::certify, search_certificate.cpp): on small samples
// of the built-in objects and YCB scans, at several mu and with a constraint, the certified
// optimum equals a brute force over every triple; a time limit gives an incomplete
// certificate whose bound still holds; other problems are refused.
#include "grasp_tool/search.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>

namespace gt = grasp_tool;

namespace {

// Best epsilon over every feasible triple (the oracle) and how many triples reach it.
double brute_force_best(const gt::SearchProblem& sp) {
  gt::GraspWorkspace ws;
  double best = 0.0;
  for_each_feasible_triple(sp, [&](const int* idx) {
    const gt::GraspQuality q = gt::evaluate_grasp(sp.grasp_problem(), idx, 3, ws);
    if (gt::qualifies(q)) best = std::max(best, q.epsilon);
  });
  return best;
}

}  // namespace

TEST(SearchCertificate, CertifiedOptimumEqualsABruteForceOverEveryTriple) {
  const SearchCase cases[] = {{"hammer", 60, 0.5, 0}, {"hammer", 50, 0.3, 0}, {"screwdriver", 70, 0.5, 0},
                        {"tweezers", 60, 0.8, 0}, {"048_hammer", 80, 0.3, 0}, {"048_hammer", 60, 0.5, 0.6},
                        {"044_flat_screwdriver", 70, 0.5, 0}, {"043_phillips_screwdriver", 40, 0.4, 0}};
  int improved = 0;
  for (const SearchCase& cs : cases) {
    SCOPED_TRACE(search_case_label(cs));
    const gt::SearchProblem sp = search_case_problem(cs, gt::GraspType::Power);
    const double oracle = brute_force_best(sp);
    gt::SearchOptions so;
    so.seed = 1;
    so.threads = 2;
    // A weak incumbent (two random force-closure grasps): the certificate does the work.
    so.strategy = gt::SearchStrategy::Paper;
    so.population = 2;
    so.generations = 0;
    so.certify = true;
    const gt::SearchResult r = gt::optimize_grasp(sp, so);
    const gt::SearchCertificate& c = r.certificate;
    ASSERT_TRUE(c.requested);
    EXPECT_TRUE(c.complete);
    EXPECT_EQ(c.anchors_done, c.anchors);
    EXPECT_EQ(c.anchors, static_cast<std::int64_t>(sp.allowed_samples().size()));
    if (oracle > 0) {
      ASSERT_TRUE(r.found);
      EXPECT_NEAR(r.best.quality.epsilon, oracle, 1e-12 * oracle);
      EXPECT_TRUE(sp.grasp_ok(r.best.indices.data()));
      EXPECT_EQ(r.ggl.front().indices, r.best.indices);
    }
    EXPECT_EQ(c.upper_bound, r.found ? r.best.quality.epsilon : 0.0);
    EXPECT_EQ(c.gap, 0.0);
    // The bounds prune: far fewer evaluations than triples.
    const double triples = cs.K * (cs.K - 1.0) * (cs.K - 2.0) / 6.0;
    EXPECT_LT(static_cast<double>(c.evaluations), 0.5 * triples);
    improved += c.improved;
  }
  EXPECT_GE(improved, 6);  // the random incumbents were rarely optimal
}

TEST(SearchCertificate, TimeLimitGivesAnIncompleteCertificateWithATrueBound) {
  const gt::GraspObject o = search_test_object("048_hammer", 600);
  const gt::GraspProblem gp = search_test_problem(o, 0.5);
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
  gt::SearchOptions so;
  so.threads = 2;
  so.max_evaluations = 200;
  so.certify = true;
  so.certify_seconds = 1e-4;
  const gt::SearchResult r = gt::optimize_grasp(sp, so);
  const gt::SearchCertificate& c = r.certificate;
  ASSERT_TRUE(r.found);
  EXPECT_FALSE(c.complete);
  EXPECT_LT(c.anchors_done, c.anchors);
  EXPECT_GE(c.upper_bound, r.best.quality.epsilon);
  EXPECT_GT(c.gap, 0.0);
  EXPECT_LE(c.gap, 1.0);
  // The full certificate's optimum lies below the incomplete bound.
  so.certify_seconds = 0;
  const gt::SearchResult full = gt::optimize_grasp(sp, so);
  ASSERT_TRUE(full.certificate.complete);
  EXPECT_LE(full.best.quality.epsilon, c.upper_bound);
  EXPECT_GE(full.best.quality.epsilon, r.best.quality.epsilon);
}

TEST(SearchCertificate, ACancelDuringTheCertificateLeavesItIncomplete) {
  const gt::GraspObject o = search_test_object("048_hammer", 1000);
  const gt::GraspProblem gp = search_test_problem(o, 0.5);
  const gt::SearchProblem sp(gp, 3, gt::GraspType::Power);
  gt::SearchOptions so;
  so.threads = 2;
  so.max_evaluations = 200;
  so.certify = true;
  // The certificate reports progress in anchors (1000 in all; it reports every 50 ms, and takes longer): cancel at its first report.
  bool seen = false;
  const gt::SearchResult r = gt::optimize_grasp(sp, so, [&](std::int64_t, std::int64_t total) {
    if (total == 1000) seen = true;
    return total != 1000;
  });
  EXPECT_TRUE(seen);
  EXPECT_TRUE(r.stats.cancelled);
  EXPECT_FALSE(r.certificate.complete);
  EXPECT_GE(r.certificate.upper_bound, r.best.quality.epsilon);
}

TEST(SearchCertificate, RefusesProblemsItDoesNotCover) {
  const gt::GraspObject o = search_test_object("hammer", 40);
  gt::SearchOptions so;
  so.certify = true;
  const gt::GraspProblem l1 = search_test_problem(o, 0.5);
  const gt::GraspProblem linf = search_test_problem(o, 0.5, gt::GwsType::LInfinity);
  EXPECT_THROW(gt::optimize_grasp(gt::SearchProblem(l1, 4, gt::GraspType::Power), so), std::invalid_argument);
  EXPECT_THROW(gt::optimize_grasp(gt::SearchProblem(l1, 3, gt::GraspType::Precision), so), std::invalid_argument);
  EXPECT_THROW(gt::optimize_grasp(gt::SearchProblem(linf, 3, gt::GraspType::Power), so), std::invalid_argument);
  so.certify_seconds = -1;
  EXPECT_THROW(gt::optimize_grasp(gt::SearchProblem(l1, 3, gt::GraspType::Power), so), std::invalid_argument);
}
