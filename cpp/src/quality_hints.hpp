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
  Remember,  ///< remember the columns of the weakest facet (and an apex) and of the 6-D test's simplex
  Reuse,     ///< start from the remembered columns' simplices when one still fits
};

/// Remember: a force-closure evaluation with `ws` (L1, no external wrench, no volume) keeps
/// the primitive-wrench columns of two simplices around the origin: the weakest facet its
/// expanding polytope ended on plus the column behind it whose ray meets it most centrally,
/// and the simplex its 6-D test ended with. Reuse: a later evaluation first tries to start
/// the expanding polytope from the facet's simplex made of the same columns (which ends in a
/// few steps when the weakest facet barely moved), then from the 6-D test's (which saves
/// that test): for grasps that differ little from the remembered one (one contact moved a
/// little, or the same contacts with other forces). Any simplex of the grasp's wrenches
/// around the origin is a valid start, so the answers are the same; when neither has the
/// origin strictly inside any more, the evaluation goes the usual way.
void start_simplex_hint(GraspWorkspace& ws, SimplexHint hint);

/// Both hints set on `ws` for one scope and cleared when it ends (an evaluation that throws
/// included), so that no later evaluation with `ws` inherits them.
class ScopedHints {
 public:
  ScopedHints(GraspWorkspace& ws, bool expect_fc, SimplexHint hint) : ws_(ws) {
    expect_force_closure(ws_, expect_fc);
    start_simplex_hint(ws_, hint);
  }
  ~ScopedHints() {
    expect_force_closure(ws_, false);
    start_simplex_hint(ws_, SimplexHint::None);
  }
  ScopedHints(const ScopedHints&) = delete;
  ScopedHints& operator=(const ScopedHints&) = delete;

 private:
  GraspWorkspace& ws_;
};

}  // namespace grasp_tool::detail
