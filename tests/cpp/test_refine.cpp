// Tests of the surface refinement (refine.hpp, refine.cpp): a refined grasp is never worse
// than its start and the search's best; its contacts lie on the mesh; constraints hold; on a
// small sample, where the sample's optimum is clearly below the surface's, it raises epsilon
// by a clear margin; restarts only continue a run; the same result for one and two threads;
// bad input throws.
#include "grasp_tool/refine.hpp"
#include "search_test_objects.hpp"

#include <gtest/gtest.h>

#include <string>

namespace gt = grasp_tool;

namespace {

struct Refined {
  gt::SearchResult search;
  gt::RefineResult refine;
};

Refined search_and_refine(const gt::GraspObject& o, const gt::SearchProblem& sp, std::int64_t budget,
                          int threads = 2) {
  gt::SearchOptions so;
  so.seed = 0;
  so.threads = threads;
  so.max_evaluations = budget;
  Refined r;
  r.search = gt::optimize_grasp(sp, so);
  const gt::SurfaceIndex surface(o.mesh);
  gt::RefineOptions ro;
  ro.threads = threads;
  r.refine = gt::refine_result(surface, sp, r.search, ro);
  return r;
}

double diagonal(const gt::GraspObject& o) {
  return (o.mesh.V.rowwise().maxCoeff() - o.mesh.V.rowwise().minCoeff()).norm();
}

// Every contact of g within 1e-9 of the object size from the mesh.
void expect_on_mesh(const gt::GraspObject& o, const gt::RefinedGrasp& g) {
  const gt::SurfaceIndex surface(o.mesh);
  for (Eigen::Index i = 0; i < g.points.cols(); ++i) {
    const gt::SurfacePoint sp = surface.nearest(g.points.col(i));
    EXPECT_LE(sp.distance, 1e-9 * diagonal(o)) << "contact " << i;
    EXPECT_NEAR(g.normals.col(i).norm(), 1.0, 1e-12);
  }
}

}  // namespace

TEST(Refine, NeverLowersTheQualityAndStaysOnTheMesh) {
  for (const char* name : {"screwdriver", "hammer", "tweezers", "048_hammer"}) {
    for (gt::GraspType type : {gt::GraspType::Power, gt::GraspType::Precision}) {
      SCOPED_TRACE(std::string(name) + (type == gt::GraspType::Power ? " power" : " precision"));
      const gt::GraspObject o = search_test_object(name, 400);
      const gt::SearchProblem sp(search_test_problem(o, 0.5), 3, type);
      const Refined r = search_and_refine(o, sp, 2000);
      ASSERT_TRUE(r.search.found);
      ASSERT_FALSE(r.refine.skipped) << r.refine.reason;
      ASSERT_FALSE(r.refine.grasps.empty());
      for (const gt::RefinedGrasp& g : r.refine.grasps) {
        EXPECT_TRUE(gt::qualifies(g.quality));
        if (type == gt::GraspType::Power)
          EXPECT_GE(g.quality.epsilon, g.start_quality.epsilon);
        else
          EXPECT_LE(g.quality.precision, g.start_quality.precision);
        EXPECT_LE(g.evaluations, gt::RefineOptions{}.max_evaluations);
        expect_on_mesh(o, g);
      }
      if (r.refine.refined) {
        const double before = gt::objective_value(r.search.best.quality, type);
        const double after = gt::objective_value(r.refine.best.quality, type);
        if (type == gt::GraspType::Power)
          EXPECT_GT(after, before);
        else
          EXPECT_LT(after, before);
      }
    }
  }
}

TEST(Refine, RaisesEpsilonWellAboveASmallSamplesOptimum) {
  // 300 samples of the YCB hammer: the sample's optimum (the default search reaches 0.1246)
  // is far below the surface's (2000 samples give 0.1384).
  const gt::GraspObject o = search_test_object("048_hammer", 300);
  const gt::SearchProblem sp(search_test_problem(o, 0.5), 3, gt::GraspType::Power);
  const Refined r = search_and_refine(o, sp, 16000);
  ASSERT_TRUE(r.search.found);
  ASSERT_TRUE(r.refine.refined);
  EXPECT_GT(r.refine.best.quality.epsilon, 1.05 * r.search.best.quality.epsilon);
  expect_on_mesh(o, r.refine.best);
}

TEST(Refine, ConstraintsHold) {
  const gt::GraspObject o = search_test_object("hammer", 400);
  gt::GraspConstraints con;
  con.max_aperture = 0.5 * o.radius;
  con.min_spacing = 0.05 * o.radius;
  con.exclude.emplace_back(Eigen::Vector3d(-1, -1, -1), Eigen::Vector3d(1, 1, 0.0));
  const gt::SearchProblem sp(search_test_problem(o, 0.5), 3, gt::GraspType::Power, con);
  const Refined r = search_and_refine(o, sp, 2000);
  ASSERT_TRUE(r.search.found);
  for (const gt::RefinedGrasp& g : r.refine.grasps) {
    for (Eigen::Index i = 0; i < 3; ++i) {
      EXPECT_GT(g.points(2, i), 0.0);
      for (Eigen::Index j = i + 1; j < 3; ++j) {
        const double d = (g.points.col(i) - g.points.col(j)).norm();
        EXPECT_LE(d, con.max_aperture);
        EXPECT_GE(d, con.min_spacing);
      }
    }
  }
}

TEST(Refine, SameResultForOneAndTwoThreads) {
  const gt::GraspObject o = search_test_object("tweezers", 300);
  const gt::SearchProblem sp(search_test_problem(o, 0.3), 3, gt::GraspType::Power);
  const Refined a = search_and_refine(o, sp, 2000, 1), b = search_and_refine(o, sp, 2000, 2);
  ASSERT_EQ(a.refine.grasps.size(), b.refine.grasps.size());
  for (std::size_t i = 0; i < a.refine.grasps.size(); ++i) {
    EXPECT_EQ(a.refine.grasps[i].points, b.refine.grasps[i].points);
    EXPECT_EQ(a.refine.grasps[i].quality.epsilon, b.refine.grasps[i].quality.epsilon);
  }
}

TEST(Refine, RestartsContinueTheRunWithoutThem) {
  // A restart begins only where the run without restarts stopped (its step below the
  // tolerance), so with the same budget it ends at least as high, within the budget; it
  // turns the pattern, and on some of these grasps that moves them further.
  for (const char* name : {"048_hammer", "screwdriver"}) {
    SCOPED_TRACE(name);
    const gt::GraspObject o = search_test_object(name, 300);
    const gt::SearchProblem sp(search_test_problem(o, 0.5), 3, gt::GraspType::Power);
    gt::SearchOptions so;
    so.max_evaluations = 4000;
    const gt::SearchResult r = gt::optimize_grasp(sp, so);
    ASSERT_TRUE(r.found);
    const gt::SurfaceIndex surface(o.mesh);
    gt::RefineOptions ro;
    ro.grasps = 8;
    ro.max_evaluations = 3000;
    ro.restarts = 0;
    const gt::RefineResult plain = gt::refine_result(surface, sp, r, ro);
    ro.restarts = 4;
    const gt::RefineResult restarted = gt::refine_result(surface, sp, r, ro);
    ASSERT_EQ(plain.grasps.size(), restarted.grasps.size());
    int further = 0;
    for (std::size_t i = 0; i < plain.grasps.size(); ++i) {
      const gt::RefinedGrasp &a = plain.grasps[i], &b = restarted.grasps[i];
      EXPECT_GE(b.quality.epsilon, a.quality.epsilon) << "row " << i;
      EXPECT_GE(b.evaluations, a.evaluations) << "row " << i;
      EXPECT_LE(b.evaluations, ro.max_evaluations) << "row " << i;
      if (b.quality.epsilon > a.quality.epsilon * (1 + 1e-9)) ++further;
      expect_on_mesh(o, b);
    }
    EXPECT_GE(further, 1);
  }
}

TEST(Refine, SkipsASampleMaskAndRejectsBadInput) {
  const gt::GraspObject o = search_test_object("hammer", 200);
  gt::GraspConstraints con;
  con.allowed.assign(200, 1);
  const gt::SearchProblem sp(search_test_problem(o, 0.5), 3, gt::GraspType::Power, con);
  gt::SearchOptions so;
  so.max_evaluations = 500;
  const gt::SearchResult r = gt::optimize_grasp(sp, so);
  const gt::SurfaceIndex surface(o.mesh);
  const gt::RefineResult rr = gt::refine_result(surface, sp, r, gt::RefineOptions{});
  EXPECT_TRUE(rr.skipped);
  EXPECT_FALSE(rr.refined);

  const Eigen::Matrix3Xd p = o.samples.points.leftCols(3), n = o.samples.normals.leftCols(3);
  gt::WrenchSpaceOptions wo;
  wo.torque_scale = o.radius;
  gt::RefineOptions ro;  // object_size 0: refine_grasp needs it
  EXPECT_THROW(gt::refine_grasp(surface, p, n, 0.5, wo, gt::GraspType::Power, {}, ro), std::invalid_argument);
  ro.object_size = 0.1;
  ro.tolerance = 0.5;  // above initial_step
  EXPECT_THROW(gt::refine_grasp(surface, p, n, 0.5, wo, gt::GraspType::Power, {}, ro), std::invalid_argument);
  ro.tolerance = 1e-4;
  ro.restarts = -1;
  EXPECT_THROW(gt::refine_grasp(surface, p, n, 0.5, wo, gt::GraspType::Power, {}, ro), std::invalid_argument);
  ro.restarts = 0;
  EXPECT_THROW(gt::refine_grasp(surface, p, n, 0.5, wo, gt::GraspType::Power, con, ro), std::invalid_argument);
  EXPECT_NO_THROW(gt::refine_grasp(surface, p, n, 0.5, wo, gt::GraspType::Power, {}, ro));
}
