#pragma once
// Hints a caller inside the library can give the evaluations of a workspace. Private.
#include "grasp_tool/quality.hpp"

namespace grasp_tool::detail {

/// While set, evaluations with `ws` skip the cheap 3-D rejection tests (force parts, torque
/// parts) and start with the exact 6-D one: for callers that expect force closure (a small
/// move of a force-closure grasp, or the same contacts with other positive forces), where
/// those tests cannot reject and only cost time. The answers are the same (the 3-D tests
/// only ever certify what the 6-D test also certifies); a grasp that is not force closure
/// then reports DecisionStage::ExactTest instead of ForceTest or TorqueTest.
void expect_force_closure(GraspWorkspace& ws, bool expect);

enum class SimplexHint {
  None,
  Remember,  ///< remember the columns of the simplex the 6-D test ends with
  Reuse,     ///< start from the remembered columns' simplex when it still fits
};

/// Reuse: an evaluation with `ws` (L1, no external wrench, no volume) first tries to start
/// the expanding polytope from the simplex made of the same primitive-wrench columns as the
/// last evaluation under Remember found: for grasps that differ little from that one (one
/// contact moved a little, or the same contacts with other forces), whose simplex then
/// still has the origin inside, which saves the 6-D test. Any simplex of the grasp's
/// wrenches around the origin is a valid start, so the answers are the same; when the
/// simplex no longer has the origin strictly inside, the evaluation goes the usual way.
void start_simplex_hint(GraspWorkspace& ws, SimplexHint hint);

}  // namespace grasp_tool::detail
