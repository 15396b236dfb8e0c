#pragma once
// Private helpers of the search sources: a portable random stream (the same numbers on
// every platform and standard library, unlike std::uniform_int_distribution), the GGL
// ordering, random feasible grasps, and the two strategies.
#include "grasp_tool/search.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <vector>

namespace grasp_tool::detail {

/// SplitMix64 step (Steele, Lea, Flood 2014): seeds streams and mixes (seed, phase, task).
inline std::uint64_t splitmix64(std::uint64_t& state) {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

/// xoshiro256** (Blackman, Vigna 2018) seeded through SplitMix64 from (seed, phase, task),
/// so that every task of every phase has its own stream, independent of the thread count.
class Rng {
 public:
  Rng(std::uint64_t seed, std::uint64_t phase, std::uint64_t task) {
    std::uint64_t sm = seed;
    std::uint64_t a = splitmix64(sm);
    sm = a ^ (phase * 0xD1B54A32D192ED03ULL);
    std::uint64_t b = splitmix64(sm);
    sm = b ^ (task * 0x8CB92BA72F3D8DD7ULL);
    for (auto& s : s_) s = splitmix64(sm);
  }
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  /// Uniform integer in [0, n), n >= 1 (Lemire's multiply-shift with rejection: unbiased).
  int below(int n) {
    const std::uint32_t range = static_cast<std::uint32_t>(n);
    std::uint64_t m = (next() >> 32) * range;
    std::uint32_t low = static_cast<std::uint32_t>(m);
    if (low < range) {
      const std::uint32_t threshold = (0u - range) % range;  // 2^32 mod range
      while (low < threshold) {
        m = (next() >> 32) * range;
        low = static_cast<std::uint32_t>(m);
      }
    }
    return static_cast<int>(m >> 32);
  }
  /// Uniform double in [0, 1).
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

/// Phases: every stream is keyed by one of these and a task index.
enum Phase : std::uint64_t { kPaper = 1, kSeeding = 2, kLocal = 3, kSweep = 4 };

/// Objective of a qualifying grasp as "larger is better": power epsilon, precision -precision.
inline double score_of(const GraspQuality& q, GraspType type) {
  if (!qualifies(q)) return -std::numeric_limits<double>::infinity();
  return type == GraspType::Power ? q.epsilon : -q.precision;
}

/// GGL order: better score first; ties by the sorted index tuples (deterministic).
bool ggl_before(const GraspRecord& a, const GraspRecord& b, GraspType type);
/// The same for a row given as its quality and indices (no GraspRecord to build).
bool ggl_before(const GraspQuality& qa, const std::vector<int>& a, const GraspQuality& qb,
                const std::vector<int>& b, GraspType type);
/// Sorts, removes rows with the same contact set, truncates to `size` (> 0), allocating
/// nothing; with `spare`, a dropped row with a larger index buffer is swapped into it (so a
/// caller that builds its next row in *spare reuses the buffers).
void normalise_ggl(std::vector<GraspRecord>& rows, GraspType type, std::size_t size,
                   GraspRecord* spare = nullptr);
/// True when the two index lists hold the same contact set (in any order).
bool same_contact_set(const std::vector<int>& a, const std::vector<int>& b);

/// Draws a grasp of distinct allowed samples respecting the constraints into out[0..n).
/// Returns false when none was found in a bounded number of tries (over-constrained).
bool random_grasp(const SearchProblem& problem, Rng& rng, int* out);

/// Shared run-time state: budget, deadline, cancellation, progress (thread 0 reports).
struct RunControl {
  std::int64_t budget = 0;  // evaluations
  /// Progress units: the default counts evaluations against the budget; the paper counts
  /// generations (its schedule is fixed) and sets these two itself.
  bool progress_in_evaluations = true;
  bool progress_in_time = false;  // a time budget alone: milliseconds of max_seconds
  std::int64_t progress_total = 0;
  std::atomic<std::int64_t> progress_done{0};
  double max_seconds = 0.0;
  std::chrono::steady_clock::time_point start;
  const SearchProgress* progress = nullptr;
  std::atomic<std::int64_t> evaluations{0};
  std::atomic<bool> stop{false};
  std::atomic<bool> cancelled{false};
  std::atomic<bool> time_limited{false};
  double last_report = -1.0;  // touched by the calling thread only

  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  /// Checks the deadline; on the calling thread (master) also reports progress at most
  /// every 50 ms. Returns true when the search must stop.
  bool poll(bool master);
  /// Report from the calling thread; `finished` reports done == total.
  void report(bool finished = false);
};

SearchResult run_paper(const SearchProblem& problem, const SearchOptions& options,
                       RunControl& control);
SearchResult run_default(const SearchProblem& problem, const SearchOptions& options,
                         RunControl& control);

}  // namespace grasp_tool::detail
