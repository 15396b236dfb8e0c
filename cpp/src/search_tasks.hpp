#pragma once
// Tasks of the default search and the certificate: a fixed decomposition of the work, run on
// an OpenMP team, each task's outcome kept apart so that results are reduced in task order.
#include "search_detail.hpp"

#include <omp.h>

#include <cstdint>
#include <exception>
#include <vector>

namespace grasp_tool::detail {

/// Outcome of a task.
struct TaskResult {
  std::vector<GraspRecord> optima;  // qualifying local optima, best first
  std::int64_t evaluations = 0, force_closure = 0, pruned = 0;
  std::exception_ptr error;
};

/// Runs body(task, thread) for the tasks of `out` on `threads` threads (dynamic schedule);
/// an exception is kept in its task's result and stops the other tasks.
template <class Body>
void parallel_tasks(std::vector<TaskResult>& out, int threads, RunControl& control, Body&& body) {
  const int count = static_cast<int>(out.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
  for (int t = 0; t < count; ++t) {
    try {
      body(t, omp_get_thread_num());
    } catch (...) {
      out[static_cast<std::size_t>(t)].error = std::current_exception();
      control.stop = true;
    }
  }
}

/// Rethrows the first task error, in task order.
inline void rethrow_task_error(const std::vector<TaskResult>& tasks) {
  for (const auto& t : tasks)
    if (t.error) std::rethrow_exception(t.error);
}

}  // namespace grasp_tool::detail
