#pragma once
// The pair-enumeration kernel (docs/search.md, "Pair-move enumeration"): the pairs of samples
// (k, k2) that, with the fixed contacts, may beat an incumbent epsilon t under L1. Along
// every direction where the fixed contacts' support is at most t, one of the two samples
// must have support above t; a first sample's possible partners are the AND of the masks of
// the directions it leaves uncovered. With 3 contacts the moments about the lines through
// two of the three contacts (which those two cannot resist) cut further. Every cut is a
// support-function bound, a true upper bound of epsilon: no pair left out can beat t.
// Shared by the local search's pair move, the anchor sweep and the certificate.
#include "search_directions.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace grasp_tool::detail {

/// Scratch of the kernel, reused between calls (one per thread).
struct PairBuffers {
  std::vector<double> ext_support, ext_fixed;  // K x extra directions, per extra direction
  // Per required direction the mask of the samples covering it, the candidates' mask, the
  // partner mask, the required directions (most constrained first) and their cover counts.
  std::vector<std::uint64_t> masks, cand_mask, acc;
  std::vector<int> acc_words;         // the words of acc that are not zero, ascending
  std::vector<int> required, cover_count;
  std::vector<Wrench> line_moments;  // per candidate k: the moment about the line fixed3-k
  Eigen::RowVectorXd row;            // sample_support() scratch
};

/// What to enumerate.
struct PairQuery {
  /// Direction slots with table.fixed[s] set to the fixed contacts' combined support.
  const DirectionTable* table = nullptr;
  /// Further directions (e.g. moment_directions() of the fixed contact) and the fixed
  /// contacts' samples, whose support along them the kernel computes.
  const std::vector<Wrench>* extra = nullptr;
  const int* fixed = nullptr;
  int num_fixed = 0;
  /// The fixed contact when there is exactly one (3 contacts): enables the line moments.
  int fixed3 = -1;
  double t = 0.0;                         ///< incumbent epsilon: keep bounds > t
  const std::vector<int>* cand = nullptr; ///< samples either moving contact may take, ascending
  int skip_a = -1, skip_b = -1;           ///< a pair not to list (the current one), either order
  std::size_t max_pairs = static_cast<std::size_t>(-1);  ///< stop listing after this many
  std::int64_t max_visits = -1;           ///< stop after this many partner tests (< 0: none)
  /// First sample visited: candidate number offset, then with a stride coprime to the count
  /// (a scattered order, so that a capped enumeration still covers the whole surface).
  int offset = 0;
  std::int64_t seen = 0;                  ///< direction id recorded in every candidate
  /// Checked every 256 first samples; true stops the enumeration.
  const std::function<bool()>* stop = nullptr;
};

/// Appends to `out` every pair (k < k2, both in cand, pair_ok) not cut by a bound, with its
/// bound (min over the directions of the grasp's support), in visiting order. Returns false
/// when a cap or the stop callback cut the enumeration short.
bool enumerate_pairs(const Shared& sh, const PairQuery& q, PairBuffers& buf, std::vector<Candidate>& out);

}  // namespace grasp_tool::detail
