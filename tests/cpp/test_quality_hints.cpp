// The private evaluation hints (cpp/src/quality_hints.hpp): a scoped hint changes how a
// workspace's evaluations decide, never what they answer, and is gone when its scope ends,
// also when an evaluation inside it throws.
#include <gtest/gtest.h>

#include "grasp_tool/quality.hpp"
#include "quality_hints.hpp"
#include "contacts_for_tests.hpp"

#include <cmath>
#include <stdexcept>

using namespace grasp_tool;
using grasp_tool::testing::make_contacts;

namespace {

/// Three contacts on the top face of the cube [-1, 1]^3, pushing down: every force has a
/// negative z part, so the force test rejects it (full rank: the torques differ).
Contacts top_face() {
  Eigen::Matrix3Xd p(3, 3), n(3, 3);
  p << -0.5, 0.5, 0.0, -0.5, -0.5, 0.5, 1, 1, 1;
  n << 0, 0, 0, 0, 0, 0, -1, -1, -1;
  return make_contacts(p, n, 0.5);
}

/// A three-finger grasp of the cube, two nearly opposed on x and one on top, off its
/// symmetric placement (where facets tie): force closure.
Contacts cube_grasp() {
  Eigen::Matrix3Xd p(3, 3), n(3, 3);
  p << 1, -1, 0.13, 0.21, -0.17, 0.08, 0.11, -0.06, 1;
  n << -1, 1, 0, 0, 0, 0, 0, 0, -1;
  return make_contacts(p, n, 0.5);
}

WrenchSpaceOptions options() {
  WrenchSpaceOptions o;
  o.torque_scale = std::sqrt(3.0);
  return o;
}

}  // namespace

TEST(ScopedHints, ExpectForceClosureOnlyInsideItsScope) {
  const WrenchSpaceOptions o = options();
  const Contacts c = top_face();
  GraspWorkspace ws;
  const GraspQuality plain = evaluate_contacts(c, o, ws).quality;
  ASSERT_FALSE(plain.force_closure);
  ASSERT_EQ(plain.rank, 6);
  ASSERT_EQ(plain.stage, DecisionStage::ForceTest);
  {
    const detail::ScopedHints hints(ws, true, detail::SimplexHint::None);
    const GraspQuality hinted = evaluate_contacts(c, o, ws).quality;
    EXPECT_FALSE(hinted.force_closure);  // the same answer, decided by the 6-D test
    EXPECT_EQ(hinted.stage, DecisionStage::ExactTest);
  }
  EXPECT_EQ(evaluate_contacts(c, o, ws).quality.stage, DecisionStage::ForceTest);
}

TEST(ScopedHints, ClearedWhenTheScopeThrows) {
  const WrenchSpaceOptions o = options();
  const Contacts c = top_face();
  GraspWorkspace ws;
  try {
    const detail::ScopedHints hints(ws, true, detail::SimplexHint::Reuse);
    EXPECT_EQ(evaluate_contacts(c, o, ws).quality.stage, DecisionStage::ExactTest);
    throw std::runtime_error("an evaluation failed");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(evaluate_contacts(c, o, ws).quality.stage, DecisionStage::ForceTest);
}

TEST(ScopedHints, RememberedStartsGiveTheSameAnswers) {
  const WrenchSpaceOptions o = options();
  Contacts c = cube_grasp();
  GraspWorkspace ws, plain_ws;
  {
    const detail::ScopedHints hints(ws, false, detail::SimplexHint::Remember);
    const GraspQuality q = evaluate_contacts(c, o, ws).quality;
    ASSERT_TRUE(q.force_closure);
    EXPECT_NEAR(q.epsilon, evaluate_contacts(c, o, plain_ws).quality.epsilon, 1e-12);
  }
  // The top contact slid along the face, then the same contacts with other forces: the
  // remembered simplices are tried first, the answers are those of a plain evaluation.
  for (double dy : {0.0, 0.02, 0.05, -0.1, 0.3}) {
    Contacts moved = c;
    moved.positions(1, 2) += dy;
    for (bool forces : {false, true}) {
      if (forces) moved.normal_forces = Eigen::Vector3d(1.0, 0.5, 2.0);
      const detail::ScopedHints hints(ws, true, detail::SimplexHint::Reuse);
      const GraspQuality q = evaluate_contacts(moved, o, ws).quality;
      const GraspQuality ref = evaluate_contacts(moved, o, plain_ws).quality;
      EXPECT_EQ(q.force_closure, ref.force_closure) << "dy " << dy << " forces " << forces;
      EXPECT_NEAR(q.epsilon, ref.epsilon, 1e-12) << "dy " << dy << " forces " << forces;
    }
  }
}
