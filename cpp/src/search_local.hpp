#pragma once
// The local search of the default strategy (docs/search.md, steps 2 and 3): from a start
// grasp, exact best-response moves (one contact over the whole surface, two contacts over
// the whole surface under L1 power, two contacts within their kNN neighbourhoods), each a
// branch and bound over the direction table's support bounds, until none improves (climb);
// then a kick from the best grasp the task knows (perturb), until the budget is spent. The
// anchor sweep asks, per anchor sample, for a pair that with the anchor beats the incumbent.
#include "search_directions.hpp"
#include "search_pairs.hpp"
#include "search_tasks.hpp"

#include <cstdint>
#include <vector>

namespace grasp_tool::detail {

constexpr std::size_t kPairCap = 20000;       // candidate pairs kept by one pair move
constexpr std::size_t kAnchorPairCap = 4000;  // the same for a sweep anchor
// Pairs one pair move may test after the masks: every pair of a 2000-sample set (so no cap
// below that), but a 20000-sample set with a weak incumbent would otherwise test all 2e8
// pairs against the line-moment bounds, for minutes per move.
constexpr std::int64_t kPairVisits = 2'000'000;
constexpr std::int64_t kMoveEvals = 100;     // evaluations a move spends without improving
constexpr std::int64_t kAnchorEvals = 24;    // the same for a sweep anchor
constexpr int kHarvest = 4;        // facets taken from an evaluation that built a hull
constexpr int kHullFacets = 24;    // facets taken from the full hull of a new incumbent
constexpr int kSinglePatience = 4; // evaluations a one-contact move goes on after improving
constexpr int kPairPatience = 8;   // the same for a pair move
constexpr int kKeptOptima = 8;      // local optima per task offered to the GGL

/// Per-thread buffers of a local search: evaluation workspace, direction slots with the
/// support of every sample, pair-enumeration scratch, candidate heap.
struct LocalWorkspace : DirectionTable, PairBuffers {
  GraspWorkspace ws;
  std::vector<Candidate> heap;
  std::vector<int> grasp;
  std::vector<int> kick;  // perturb()'s candidate grasp
  std::vector<int> order;
  std::vector<int> list_a, list_b;
  WrenchMatrix hull_points;
  HullWorkspace hull_ws;
  HullResult hull;
  std::vector<Wrench> pair_dirs;
  std::vector<int> fixed_samples;
  // Directions specific to one best response: +-the weakest singular directions of the
  // fixed contacts' wrenches (for n = 3 their null space: the moment about the line through
  // the two fixed contacts, which they cannot resist, so the moving contact must).
  static constexpr int kExtra = 4;
  int num_extra = 0;
  Wrench extra[kExtra];
  double extra_fixed[kExtra];
  std::vector<double> extra_support;  // K x kExtra
  WrenchMatrix fixed_wrenches;
  Eigen::VectorXd gilbert_dots;  // separating_direction() scratch

  void reset(const Shared& sh) {
    DirectionTable::reset(sh);
    grasp.resize(static_cast<std::size_t>(sh.n));
    extra_support.resize(static_cast<std::size_t>(sh.K) * kExtra);
    num_extra = 0;
  }
};

/// One task's iterated local search (or anchor sweep) on a thread's workspace; its counters
/// and local optima go to `out`.
class LocalSearch {
 public:
  LocalSearch(const Shared& sh, LocalWorkspace& lw, RunControl& control, Rng& rng,
              std::int64_t budget, bool master, TaskResult& out)
      : sh_(sh), p_(*sh.problem), lw_(lw), control_(control), rng_(rng), budget_(budget),
        master_(master), out_(out) {}

  void run(std::vector<int> start, const GraspQuality* start_quality);

  /// 3 contacts, power, L1: for each anchor sample c (in order), looks for a grasp that
  /// contains c and beats the best grasp known (the pair best response of the two other
  /// contacts with c fixed, whose branch and bound is cheap against a good incumbent);
  /// on success climbs from it. Against a fixed incumbent this is exhaustive over the
  /// anchors: no grasp containing a swept anchor beats the result (up to move patience).
  void sweep(std::vector<int> start, const GraspQuality& start_quality, const int* anchors, int count);

  void begin(std::vector<int> start, const GraspQuality* start_quality);

  /// Moves to a local optimum of the one-contact, pair and ridge moves (or until the budget).
  void climb();

  /// The grasp the task is at and its quality (after climb(): a local optimum of its moves).
  const std::vector<int>& current() const { return cur_; }
  const GraspQuality& current_quality() const { return cur_q_; }

 private:
  bool exhausted();

  GraspQuality evaluate(const int* idx);

  /// Adds the normals of the facets nearest the origin of the last hull (the directions
  /// that bound grasps sharing most contacts with this one). Calls on_slot(slot) for each.
  template <class OnSlot>
  void learn(const GraspQuality& q, OnSlot&& on_slot);

  /// Combined support, along slot s, of the contacts that stay (all but i and j).
  void fixed_support(int i, int j, int s);

  /// Upper bound of the key of the grasp with contact i moved to sample k (and contact j
  /// to k2 when j >= 0), over the direction slots with ids > seen, combined with c.bound.
  void bound(int i, int j, int k, int k2, std::int64_t seen, Candidate& c,
             double floor = -std::numeric_limits<double>::infinity());

  /// The weak directions of the fixed contacts (all but i) for the power bound.
  void weak_directions(int i);

  /// Moves contact i to the best allowed sample of the whole surface for the others fixed.
  bool best_response(int i);

  /// Moves contacts i and j together to the best pair among their kNN neighbourhoods (the
  /// ridge moves a one-contact move cannot make).
  bool pair_move(int i, int j);

  /// Moves contacts i and j together to the best pair of the whole surface for the others
  /// fixed, by branch and bound: a candidate pair must, along every direction where the
  /// fixed contacts' support is at most t (the incumbent epsilon), have a contact with
  /// support above t. A first sample's partners are the AND of the masks of the directions it
  /// leaves uncovered (partners above it only: each pair once). For n = 3 the directions include the moments about the fixed contact
  /// (26 axes) and, per pair, the moments about the lines through two of the three contacts.
  bool pair_best_response(int i, int j);

  /// Exact best move of contact i over list_i (and j over list_j when j >= 0) by branch and
  /// bound: candidates by decreasing bound, evaluated until no bound beats the best found.
  bool improve(int i, int j, const int* list_i, int ni, const int* list_j, int nj);

  /// Evaluates the candidates of lw_.heap by decreasing bound until no bound beats the best
  /// found (bounds are tightened lazily by the directions learned meanwhile); moves to the
  /// best when it beats `start`.
  bool run_candidates(int i, int j, const Key& start);

  /// The facets nearest the origin of the current grasp's full hull become directions: they
  /// bound the grasps near it, which are the ones that compete (the evaluator's fast path
  /// computes epsilon without building these facets).
  void learn_hull();

  void keep_optimum();

  /// Kicks one or two contacts of the task's best grasp; false when no feasible kick exists.
  bool perturb();

  const Shared& sh_;
  const SearchProblem& p_;
  LocalWorkspace& lw_;
  RunControl& control_;
  Rng& rng_;
  std::int64_t budget_;
  bool master_;
  TaskResult& out_;
  std::vector<int> cur_, best_;
  std::vector<std::int64_t> failed_single_, failed_pair_;
  std::int64_t version_ = 0;
  bool anchor_mode_ = false;  // pair_best_response() for a sweep anchor: capped harder
  GraspQuality cur_q_, best_q_;
  Key cur_key_, best_key_;
};

}  // namespace grasp_tool::detail
