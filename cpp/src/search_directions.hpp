#pragma once
// The support-direction table of the default search and its bounds (docs/search.md, "Every
// move is a branch and bound"): a ball of radius eps around the origin inside the GWS W means
// h_W(u) >= eps for every unit u, with h_W(u) = max_i max_j u . w_ij (L1) or the sum over the
// contacts (L-infinity), so min_u h_W(u) over any finite set of directions bounds epsilon from
// above. The table keeps the support of every sample along each of its directions, so a
// candidate's bound costs one lookup per direction and contact.
#include "search_detail.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <limits>
#include <vector>

namespace grasp_tool::detail {

constexpr int kLearned = 64;  // learned direction slots per local-search task
constexpr int kSphere = 32;   // pure-force and pure-torque base directions each
constexpr double kNovelDirection = 0.999;

/// Lexicographic objective, larger is better. Power: (eps, 0). Precision L1:
/// (-precision, -sum of the contacts' wrench norms), the second term breaking the plateaus
/// where only the worst contact matters.
struct Key {
  double a = -std::numeric_limits<double>::infinity();
  double b = 0.0;
};
inline bool better(const Key& x, const Key& y) { return x.a > y.a || (x.a == y.a && x.b > y.b); }

/// The state shared read-only by all tasks of a search.
struct Shared {
  const SearchProblem* problem = nullptr;
  GraspType type = GraspType::Power;
  bool linf = false;
  bool exact_precision = false;  // precision under L1: ranked exactly from wrench norms
  int K = 0, n = 0, m = 0;
  std::vector<Wrench> base_dirs;
  std::vector<double> base_support;  // K x base_dirs, column-major
};

/// Shared state of a problem (no base directions yet: see init_base_directions()).
Shared make_shared_state(const SearchProblem& problem);

/// The anchor sweep and the pair move with one fixed contact need 3 contacts, power, L1.
inline bool sweep_applies(const Shared& sh) {
  return sh.n == 3 && sh.type == GraspType::Power && !sh.linf;
}

/// Support of every sample along u: out[k] = max_j u . w_kj (out has K entries; buf is
/// scratch reused between calls).
void sample_support(const Shared& sh, const Wrench& u, Eigen::RowVectorXd& buf, double* out);
/// The same for `count` directions at once (one pass over the wrenches instead of one per
/// direction: the pair moves' 26 moment directions at 20000 samples were a pass over 7.7 MB
/// each): out[x K + k] = support of sample k along dirs[x], each product Eigen's 6-D dot as
/// in support_pm() (the same values as sample_support(), test_search_directions).
void sample_support_many(const Shared& sh, const Wrench* dirs, int count, double* out);

/// Base directions: the 12 signed axes, then kSphere pure-force and kSphere pure-torque
/// directions on a Fibonacci lattice (they cut candidates whose force or torque parts cannot
/// positively span R^3); fills base_support.
void init_base_directions(Shared& sh);
/// Appends the novel weakest directions of the first 16 GGL rows (power) to the base
/// directions and refills base_support.
void add_ggl_directions(Shared& sh, const std::vector<GraspRecord>& ggl);
/// Recomputes base_support for base_dirs.
void fill_base_support(Shared& sh);

/// The key of an evaluated grasp idx[0..n).
Key exact_key(const Shared& sh, const GraspQuality& q, const int* idx);

/// A direction u with small (ideally negative) support h_W(u) for a wrench set W (6 x N)
/// that is not force closure: u = -x / |x| for x the point of conv(W) nearest the origin,
/// by Gilbert's algorithm (a few hundred cheap steps; any u gives a valid bound, a good one
/// cuts more). Returns false when x is (numerically) the origin. `dots` is scratch (N
/// entries, W^T x), reused between calls: the search calls this for every evaluated grasp
/// that is not force closure, and a temporary there was a heap allocation per Gilbert step.
bool separating_direction(const Eigen::Ref<const WrenchMatrix>& W, Wrench& u, Eigen::VectorXd& dots);
/// The same with its own scratch (allocates).
inline bool separating_direction(const Eigen::Ref<const WrenchMatrix>& W, Wrench& u) {
  Eigen::VectorXd dots;
  return separating_direction(W, u, dots);
}

/// Support of sample k along v and along -v (one pass over its cone edges).
void support_pm(const Shared& sh, int k, const Wrench& v, double& plus, double& minus);

/// Unit wrench direction of the moment about the line through samples a and b: neither
/// contact can resist it (v . w = 0 for all their wrenches), so a third must. Zero when the
/// samples coincide.
Wrench line_moment(const GraspProblem& gp, int a, int b);

/// The 26 unit moments about the point of sample `fixed` (Fibonacci lattice of axes):
/// that contact has zero support along them, so the other contacts must cover them.
void moment_directions(const GraspProblem& gp, int fixed, std::vector<Wrench>& out);

/// A candidate of a move: its bound (a.b key), the moving contacts' samples and the largest
/// direction id its bound includes (bounds are tightened lazily by newer directions).
struct Candidate {
  double bound;
  double bound_b;
  int k;
  int k2;             // second moving contact's sample, -1 for a one-contact move
  std::int64_t seen;  // largest direction id included in the bound
};

/// Heap order: smaller bound first out of a max-heap's top; ties by the lower indices.
inline bool candidate_less(const Candidate& x, const Candidate& y) {
  if (x.bound != y.bound) return x.bound < y.bound;
  if (x.bound_b != y.bound_b) return x.bound_b < y.bound_b;
  if (x.k != y.k) return x.k > y.k;  // ties: the lower indices first
  return x.k2 > y.k2;
}

/// Direction slots with the support of every sample along each: the base directions of
/// Shared, then up to kLearned learned ones (the oldest learned replaced first). Every
/// direction gets an increasing id, so a bound can record which directions it includes.
struct DirectionTable {
  std::vector<Wrench> dirs;
  std::vector<std::int64_t> ids;  // id of the direction in each slot (increasing)
  std::vector<double> support;    // K x max_dirs, column-major
  std::int64_t next_id = 0;
  int next_replace = 0;
  int max_dirs = 0;
  Eigen::RowVectorXd buf;
  std::vector<double> fixed;      // per slot: combined support of the fixed contacts

  /// Back to the base directions of sh.
  void reset(const Shared& sh, int learned = kLearned);
  const double* column(int s, int K) const { return support.data() + static_cast<std::ptrdiff_t>(s) * K; }
  /// Adds u when no slot is within kNovelDirection of it; returns the slot or -1.
  int add_direction(const Shared& sh, const Wrench& u);
};

}  // namespace grasp_tool::detail
