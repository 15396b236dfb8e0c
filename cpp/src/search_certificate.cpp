// The certificate (search_certificate.hpp). Every triple {a < b < c} of allowed samples belongs
// to its smallest sample a, the anchor. For each anchor the kernel lists every feasible pair
// (b, c) of larger samples whose support-function bound exceeds the incumbent epsilon t (no
// caps); the pairs are evaluated by decreasing bound until the largest bound left is at most
// t. A bound is min over directions u of h_W(u) >= epsilon, so a pair left out or left over
// cannot beat t. When every anchor is finished the incumbent is the optimum over the sample.
#include "search_certificate.hpp"

#include "search_directions.hpp"
#include "search_pairs.hpp"
#include "thread_count.hpp"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <functional>
#include <mutex>

namespace grasp_tool::detail {
namespace {

/// Per-thread state, kept across the anchors a thread takes (its learned directions too).
struct CertificateWorkspace {
  DirectionTable table;
  PairBuffers pairs;
  GraspWorkspace ws;
  std::vector<Candidate> heap;
  std::vector<int> cand;
  std::vector<Wrench> moments;
  Eigen::VectorXd gilbert_dots;  // separating_direction() scratch
  std::int64_t evaluations = 0, listed = 0;
};

/// The incumbent shared by the threads: its epsilon is read without the lock (a stale,
/// smaller value only prunes less).
struct Incumbent {
  std::atomic<double> eps{0.0};
  std::mutex lock;
  GraspRecord best;
  bool found = false;

  void offer(const int* idx, const GraspQuality& q) {
    std::lock_guard<std::mutex> guard(lock);
    if (found && !(q.epsilon > best.quality.epsilon)) return;
    best.indices.assign(idx, idx + 3);
    best.quality = q;
    found = true;
    eps.store(q.epsilon);
  }
};

/// Upper bound of epsilon over the triples whose smallest sample is a, from the base
/// directions alone: min_u max(h_u(a), max of h_u over the allowed samples above a).
double anchor_bound(const Shared& sh, const std::vector<double>& suffix_max, int a) {
  double b = std::numeric_limits<double>::infinity();
  const std::size_t K = static_cast<std::size_t>(sh.K);
  for (std::size_t s = 0; s < sh.base_dirs.size(); ++s) {
    const double own = sh.base_support[s * K + static_cast<std::size_t>(a)];
    b = std::min(b, std::max(own, suffix_max[s * (K + 1) + static_cast<std::size_t>(a) + 1]));
  }
  return std::max(b, 0.0);
}

/// Finishes anchor a; false when stopped before (then the anchor is not finished).
bool run_anchor(const Shared& sh, int a, CertificateWorkspace& cw, Incumbent& inc,
                const std::function<bool()>& stop) {
  const SearchProblem& p = *sh.problem;
  const GraspProblem& gp = p.grasp_problem();
  DirectionTable& tab = cw.table;
  const int K = sh.K;
  for (std::size_t s = 0; s < tab.dirs.size(); ++s) tab.fixed[s] = tab.column(static_cast<int>(s), K)[a];
  cw.moments.clear();
  moment_directions(gp, a, cw.moments);
  cw.cand.clear();
  for (int k : p.allowed_samples())
    if (k > a && p.pair_ok(a, k)) cw.cand.push_back(k);
  PairQuery q;
  q.table = &tab;
  q.extra = &cw.moments;
  q.fixed = &a;
  q.num_fixed = 1;
  q.fixed3 = a;
  q.t = inc.eps.load();
  q.cand = &cw.cand;
  q.seen = tab.next_id - 1;
  q.stop = &stop;
  cw.heap.clear();
  if (!enumerate_pairs(sh, q, cw.pairs, cw.heap)) return false;
  cw.listed += static_cast<std::int64_t>(cw.heap.size());
  auto& heap = cw.heap;
  std::make_heap(heap.begin(), heap.end(), candidate_less);
  int idx[3] = {a, -1, -1};
  std::int64_t since_poll = 0;
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), candidate_less);
    Candidate c = heap.back();
    heap.pop_back();
    const double t = inc.eps.load();
    if (!(c.bound > t)) break;  // the largest bound left: nothing beats the incumbent
    if (c.seen < tab.next_id - 1) {  // directions learned since: tighten and requeue
      double b = c.bound;
      for (std::size_t s = 0; s < tab.dirs.size() && b > t; ++s) {
        if (tab.ids[s] <= c.seen) continue;
        const double* col = tab.column(static_cast<int>(s), K);
        b = std::min(b, std::max(tab.fixed[s], std::max(col[c.k], col[c.k2])));
      }
      c.bound = b;
      c.seen = tab.next_id - 1;
      if (b > t) {
        heap.push_back(c);
        std::push_heap(heap.begin(), heap.end(), candidate_less);
      }
      continue;
    }
    if (++since_poll >= 64) {
      since_poll = 0;
      if (stop()) return false;
    }
    idx[1] = c.k;
    idx[2] = c.k2;
    const GraspQuality g = evaluate_grasp(gp, idx, 3, cw.ws);
    ++cw.evaluations;
    if (qualifies(g) && g.epsilon > t) inc.offer(idx, g);
    // Learn the direction that bounds this grasp (its weakest facet, or a separating
    // direction when it is not force closure): it bounds the pairs near it.
    Wrench u;
    int slot = -1;
    if (g.force_closure) {
      slot = tab.add_direction(sh, g.weakest_direction);
    } else if (separating_direction(cw.ws.wrenches(), u, cw.gilbert_dots)) {
      slot = tab.add_direction(sh, u);
    }
    if (slot >= 0) tab.fixed[static_cast<std::size_t>(slot)] = tab.column(slot, K)[a];
  }
  return true;
}

}  // namespace

void run_certificate(const SearchProblem& problem, const SearchOptions& options, RunControl& control,
                     SearchResult& result) {
  SearchCertificate& cert = result.certificate;
  cert = SearchCertificate{};
  cert.requested = true;
  const double t0 = control.elapsed();
  Shared sh = make_shared_state(problem);
  init_base_directions(sh);
  add_ggl_directions(sh, result.ggl);

  Incumbent inc;
  if (!result.ggl.empty() && qualifies(result.ggl.front().quality)) {
    const GraspRecord& r = result.ggl.front();
    inc.best = r;
    inc.found = true;
    inc.eps.store(r.quality.epsilon);
  }
  const double start_eps = inc.eps.load();

  const std::vector<int>& anchors = problem.allowed_samples();
  const int A = static_cast<int>(anchors.size());
  cert.anchors = A;
  std::vector<std::uint8_t> done(static_cast<std::size_t>(A), 0);
  const int threads = detail::thread_count(options.threads, "threads");
  std::vector<CertificateWorkspace> cws(static_cast<std::size_t>(threads));

  // Progress in anchors, a deadline from the certificate's start, a cancel stops it.
  control.progress_in_evaluations = false;
  control.progress_in_time = false;
  control.progress_total = A;
  control.progress_done = 0;
  const bool cancelled = control.cancelled.load();
  control.stop = cancelled;
  control.max_seconds = options.certify_seconds > 0 ? t0 + options.certify_seconds : 0.0;
  std::exception_ptr error;
  std::mutex error_lock;
#pragma omp parallel num_threads(threads)
  {
    const int thread = omp_get_thread_num();
    CertificateWorkspace& cw = cws[static_cast<std::size_t>(thread)];
    cw.table.reset(sh);
    const std::function<bool()> stop = [&control, thread] { return control.poll(thread == 0); };
#pragma omp for schedule(dynamic, 1)
    for (int x = 0; x < A; ++x) {
      if (control.stop.load(std::memory_order_relaxed)) continue;
      try {
        if (run_anchor(sh, anchors[static_cast<std::size_t>(x)], cw, inc, stop)) {
          done[static_cast<std::size_t>(x)] = 1;
          control.progress_done.fetch_add(1, std::memory_order_relaxed);
        }
      } catch (...) {
        std::lock_guard<std::mutex> guard(error_lock);
        if (!error) error = std::current_exception();
        control.stop = true;
      }
      if (thread == 0) control.poll(true);
    }
  }
  if (error) std::rethrow_exception(error);

  for (const auto& cw : cws) {
    cert.evaluations += cw.evaluations;
    cert.pairs += cw.listed;
  }
  cert.anchors_done = std::count(done.begin(), done.end(), std::uint8_t{1});
  cert.complete = cert.anchors_done == A;
  const double best = inc.found ? inc.best.quality.epsilon : 0.0;
  double ub = best;
  if (!cert.complete) {
    // The anchors left: a bound over the triples they own from the base directions.
    const std::size_t K = static_cast<std::size_t>(sh.K);
    std::vector<double> suffix((K + 1) * sh.base_dirs.size(), -std::numeric_limits<double>::infinity());
    std::vector<std::uint8_t> allowed(K, 0);
    for (int k : anchors) allowed[static_cast<std::size_t>(k)] = 1;
    for (std::size_t s = 0; s < sh.base_dirs.size(); ++s)
      for (std::size_t k = K; k-- > 0;)
        suffix[s * (K + 1) + k] = std::max(suffix[s * (K + 1) + k + 1],
                                           allowed[k] ? sh.base_support[s * K + k] : -std::numeric_limits<double>::infinity());
    for (int x = 0; x < A; ++x)
      if (!done[static_cast<std::size_t>(x)]) ub = std::max(ub, anchor_bound(sh, suffix, anchors[static_cast<std::size_t>(x)]));
  }
  cert.upper_bound = ub;
  cert.gap = ub > 0 ? (ub - best) / ub : 0.0;
  cert.improved = inc.found && inc.best.quality.epsilon > start_eps;
  if (cert.improved) {
    const std::size_t size = std::max<std::size_t>(result.ggl.size(), 1);
    result.ggl.push_back(inc.best);
    normalise_ggl(result.ggl, GraspType::Power, size);
  }
  cert.seconds = control.elapsed() - t0;
}

}  // namespace grasp_tool::detail
