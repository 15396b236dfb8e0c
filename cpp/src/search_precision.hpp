#pragma once
// Precision seeding of the default search (docs/search.md, "Precision seeding"): under the L1
// GWS the precision measure of a grasp is the largest wrench norm of its contacts, so the
// optimum lies in the shortest prefix of the samples sorted by that norm that holds a
// qualifying grasp. The prefix length is bisected with power searches restricted to the
// prefix: their moves find force-closure grasps by the thousand where random draws meet a few.
#include "search_detail.hpp"

#include <cstdint>
#include <vector>

namespace grasp_tool::detail {

/// What the bisection found: the qualifying grasps of every step's power search (each
/// record's quality is its own evaluation, precision included) and its counters.
struct PrecisionSeeds {
  std::vector<GraspRecord> rows;
  std::int64_t evaluations = 0;
  std::int64_t force_closure = 0;
  std::int64_t pruned = 0;
  int steps = 0;
};

/// Precision under L1 only (`problem.type() == Precision`, L1 GWS). Spends at most `budget`
/// evaluations in steps of `step_budget`, each a power search (run_default) over the prefix
/// halfway between the longest prefix a step found nothing in and the shortest that holds the
/// best grasp so far (of `known`, the qualifying grasps found before, and of the steps; the
/// whole allowed set when there is none), until the two prefixes' largest norms are within
/// kPrecisionTolerance. Deterministic for a given seed (each step's seed derives from it);
/// adds its evaluations to control.evaluations and stops on control's deadline or cancel.
PrecisionSeeds precision_seeds(const SearchProblem& problem, const SearchOptions& options,
                               RunControl& control, std::int64_t budget, std::int64_t step_budget,
                               const std::vector<GraspRecord>& known);

}  // namespace grasp_tool::detail
