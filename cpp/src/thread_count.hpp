#pragma once
// Private: the thread count of a parallel call, checked at the API boundary. OpenMP starts
// as many threads as asked and each gets a workspace: a million threads (a typo, a hostile
// option) crashed the process before this bound.
#include "check.hpp"

#include <omp.h>

namespace grasp_tool::detail {

/// Most threads any call accepts (far above any core count this library runs on).
inline constexpr int kMaxThreads = 1024;

/// `requested` when in [1, kMaxThreads], omp_get_max_threads() for <= 0 (the default: all
/// cores); throws std::invalid_argument naming `argument` above kMaxThreads.
inline int thread_count(int requested, const char* argument) {
  if (requested > kMaxThreads)
    fail(argument, "at most " + std::to_string(kMaxThreads) + " threads (<= 0: all cores)", requested);
  return requested > 0 ? requested : omp_get_max_threads();
}

}  // namespace grasp_tool::detail
