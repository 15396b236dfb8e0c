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

}  // namespace grasp_tool::detail
