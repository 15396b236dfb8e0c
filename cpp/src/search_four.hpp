#pragma once
// Seeding of the 4-contact power search under L1 (docs/search.md, "Four-contact seeding"). Under
// L1 the GWS of a grasp is the hull of its contacts' wrenches, so adding a contact never
// shrinks it: every 4-contact grasp containing a triple has at least the triple's epsilon, and
// the best triples are good starts. A 3-contact default search (with its anchor sweep, which
// the 4-contact search lacks) runs on the same sample and constraints; each of its best
// distinct triples then gets the best fourth contact of the whole surface (the one-contact best
// response with the triple fixed).
#include "search_directions.hpp"

#include <cstdint>
#include <vector>

namespace grasp_tool::detail {

/// The 4-contact grasps it made (each record's quality is its own evaluation) and its counters
/// (the 3-contact search's included).
struct FourSeeds {
  std::vector<GraspRecord> rows;
  std::int64_t evaluations = 0;
  std::int64_t force_closure = 0;
  std::int64_t pruned = 0;
  int triples = 0;  // triples extended
};

/// 4 contacts, power, L1 (`sh` of that problem, base directions initialised). Runs the
/// 3-contact default search with `triple_budget` evaluations (seed derived from
/// options.seed), then extends its best `count` distinct qualifying triples in `count` tasks on
/// `threads` threads, each with at most `extend_budget` evaluations. Deterministic for a given
/// seed and any thread count; adds its evaluations to control.evaluations and stops on
/// control's deadline or cancel.
FourSeeds four_seeds(const Shared& sh, const SearchOptions& options, RunControl& control,
                     std::int64_t triple_budget, std::int64_t extend_budget, int count, int threads);

}  // namespace grasp_tool::detail
