// The local search of the default strategy (search_local.hpp).
#include "search_local.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <functional>

namespace grasp_tool::detail {

void LocalSearch::run(std::vector<int> start, const GraspQuality* start_quality) {
  begin(std::move(start), start_quality);
  while (!exhausted()) {
    climb();
    if (exhausted()) break;
    keep_optimum();
    if (!perturb()) break;
  }
  keep_optimum();
}

void LocalSearch::sweep(std::vector<int> start, const GraspQuality& start_quality, const int* anchors, int count) {
  begin(std::move(start), &start_quality);
  for (int a = 0; a < count && !exhausted(); ++a) {
    const int c = anchors[a];
    if (std::find(best_.begin(), best_.end(), c) != best_.end()) continue;
    cur_ = {c, -1, -1};
    cur_key_ = best_key_;
    cur_q_ = best_q_;
    anchor_mode_ = true;
    const bool found = pair_best_response(1, 2);
    anchor_mode_ = false;
    if (!found) continue;
    ++version_;
    climb();
    keep_optimum();
  }
  cur_ = best_;
  cur_q_ = best_q_;
  cur_key_ = best_key_;
  keep_optimum();
}

void LocalSearch::begin(std::vector<int> start, const GraspQuality* start_quality) {
  cur_ = std::move(start);
  failed_single_.assign(static_cast<std::size_t>(sh_.n), -1);
  failed_pair_.assign(static_cast<std::size_t>(sh_.n * sh_.n), -1);
  if (start_quality) {
    // Not evaluated here, so the workspace holds another grasp's wrenches and hull (of the
    // task that ran last on this thread: scheduling-dependent); only the quality's own
    // weakest direction is learned, which keeps the result independent of the threads.
    cur_q_ = *start_quality;
    if (sh_.type == GraspType::Power && qualifies(cur_q_)) lw_.add_direction(sh_, cur_q_.weakest_direction);
  } else {
    cur_q_ = evaluate(cur_.data());
    learn(cur_q_, [](int) {});
  }
  cur_key_ = exact_key(sh_, cur_q_, cur_.data());
  best_ = cur_;
  best_q_ = cur_q_;
  best_key_ = cur_key_;
}

void LocalSearch::climb() {
  while (!exhausted()) {
    // A move is retried only when the grasp changed since it last failed.
    bool improved = false;
    const int first = rng_.below(sh_.n);
    for (int t = 0; t < sh_.n && !exhausted(); ++t) {
      const int i = (first + t) % sh_.n;
      if (failed_single_[static_cast<std::size_t>(i)] == version_) continue;
      if (best_response(i)) {
        ++version_;
        improved = true;
      } else {
        failed_single_[static_cast<std::size_t>(i)] = version_;
      }
    }
    if (improved) continue;
    if (sh_.type == GraspType::Power && !sh_.linf) {
      for (int a = 0; a < sh_.n && !exhausted() && !improved; ++a)
        for (int b = a + 1; b < sh_.n && !exhausted() && !improved; ++b) {
          if (failed_pair_[static_cast<std::size_t>(a * sh_.n + b)] == version_) continue;
          if (pair_best_response(a, b)) {
            ++version_;
            improved = true;
          } else {
            failed_pair_[static_cast<std::size_t>(a * sh_.n + b)] = version_;
          }
        }
      if (improved) continue;
    }
    for (int a = 0; a < sh_.n && !exhausted() && !improved; ++a)
      for (int b = a + 1; b < sh_.n && !exhausted() && !improved; ++b)
        if (pair_move(a, b)) {
          ++version_;
          improved = true;
        }
    if (!improved) return;
  }
}

bool LocalSearch::exhausted() {
  return out_.evaluations >= budget_ || control_.poll(master_) || control_.stop.load();
}

GraspQuality LocalSearch::evaluate(const int* idx) {
  GraspQuality q = evaluate_grasp(p_.grasp_problem(), idx, sh_.n, lw_.ws);
  ++out_.evaluations;
  control_.evaluations.fetch_add(1, std::memory_order_relaxed);
  if (qualifies(q)) ++out_.force_closure;
  return q;
}

template <class OnSlot>
void LocalSearch::learn(const GraspQuality& q, OnSlot&& on_slot) {
  if (sh_.type != GraspType::Power) return;
  if (!q.force_closure) {
    Wrench u;
    if (separating_direction(lw_.ws.wrenches(), u, lw_.gilbert_dots)) {
      const int slot = lw_.add_direction(sh_, u);
      if (slot >= 0) on_slot(slot);
    }
    return;
  }
  if (!qualifies(q)) return;
  const HullResult& h = lw_.ws.hull();
  const int F = h.num_facets();
  if (F == 0 || F != q.num_facets || h.dim != 6) {
    const int slot = lw_.add_direction(sh_, q.weakest_direction);
    if (slot >= 0) on_slot(slot);
    return;
  }
  auto& order = lw_.order;
  order.resize(static_cast<std::size_t>(F));
  for (int f = 0; f < F; ++f) order[static_cast<std::size_t>(f)] = f;
  const int r = std::min(F, kHarvest);
  std::partial_sort(order.begin(), order.begin() + r, order.end(), [&](int x, int y) {
    return h.offsets[static_cast<std::size_t>(x)] < h.offsets[static_cast<std::size_t>(y)] ||
           (h.offsets[static_cast<std::size_t>(x)] == h.offsets[static_cast<std::size_t>(y)] && x < y);
  });
  for (int t = 0; t < r; ++t) {
    const Wrench u = Eigen::Map<const Wrench>(h.normals.data() + 6 * order[static_cast<std::size_t>(t)]);
    const int slot = lw_.add_direction(sh_, u);
    if (slot >= 0) on_slot(slot);
  }
}

void LocalSearch::fixed_support(int i, int j, int s) {
  double v = sh_.linf ? 0.0 : -std::numeric_limits<double>::infinity();
  const double* col = lw_.column(s, sh_.K);
  for (int l = 0; l < sh_.n; ++l) {
    if (l == i || l == j) continue;
    const double h = col[cur_[static_cast<std::size_t>(l)]];
    v = sh_.linf ? v + h : std::max(v, h);
  }
  lw_.fixed[static_cast<std::size_t>(s)] = v;
}

void LocalSearch::bound(int i, int j, int k, int k2, std::int64_t seen, Candidate& c,
           double floor) {
  if (sh_.exact_precision) {
    double mx = p_.sample_wrench_norm(k), sum = mx;
    if (j >= 0) {
      mx = std::max(mx, p_.sample_wrench_norm(k2));
      sum += p_.sample_wrench_norm(k2);
    }
    for (int l = 0; l < sh_.n; ++l) {
      if (l == i || l == j) continue;
      const double p = p_.sample_wrench_norm(cur_[static_cast<std::size_t>(l)]);
      mx = std::max(mx, p);
      sum += p;
    }
    c.bound = -mx;
    c.bound_b = -sum;
    return;
  }
  double b = c.bound;
  for (std::size_t s = 0; s < lw_.dirs.size() && b > floor; ++s) {
    if (lw_.ids[s] <= seen) continue;
    const double* col = lw_.column(static_cast<int>(s), sh_.K);
    double h = col[k];
    if (j >= 0) h = sh_.linf ? h + col[k2] : std::max(h, col[k2]);
    const double f = lw_.fixed[s];
    if (sh_.type == GraspType::Power) {
      b = std::min(b, sh_.linf ? f + h : std::max(f, h));
    } else {  // precision lower bound: |v| >= u . v for a point v of W (L-infinity)
      b = std::min(b, -(f + h));
    }
  }
  c.bound = b;
  c.bound_b = 0.0;
}

void LocalSearch::weak_directions(int i) {
  lw_.num_extra = 0;
  if (sh_.type != GraspType::Power || sh_.linf) return;
  const int n = sh_.n, m = sh_.m;
  const WrenchMatrix& W = p_.grasp_problem().sample_wrenches();
  lw_.fixed_wrenches.resize(6, static_cast<Eigen::Index>(n - 1) * m);
  for (int l = 0, c = 0; l < n; ++l) {
    if (l == i) continue;
    lw_.fixed_wrenches.middleCols(static_cast<Eigen::Index>(c++) * m, m) =
        W.middleCols(static_cast<Eigen::Index>(cur_[static_cast<std::size_t>(l)]) * m, m);
  }
  const Eigen::Matrix<double, 6, 6> G = lw_.fixed_wrenches * lw_.fixed_wrenches.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(G);  // ascending
  {  // the weakest direction, both signs
    const int e = 0;
    const Wrench v = eig.eigenvectors().col(e).normalized();
    for (double sign : {1.0, -1.0}) {
      const int x = lw_.num_extra++;
      lw_.extra[x] = sign * v;
      double* col = lw_.extra_support.data() + static_cast<std::ptrdiff_t>(x) * sh_.K;
      sample_support(sh_, lw_.extra[x], lw_.buf, col);
      double f = -std::numeric_limits<double>::infinity();
      for (int l = 0; l < n; ++l)
        if (l != i) f = std::max(f, col[cur_[static_cast<std::size_t>(l)]]);
      lw_.extra_fixed[x] = f;
    }
  }
}

bool LocalSearch::best_response(int i) {
  weak_directions(i);
  const std::vector<int>& all = p_.allowed_samples();
  return improve(i, -1, all.data(), static_cast<int>(all.size()), nullptr, 0);
}

bool LocalSearch::pair_move(int i, int j) {
  lw_.num_extra = 0;
  const int kn = p_.num_neighbors();
  if (kn == 0) return false;
  auto& a = lw_.list_a;
  auto& b = lw_.list_b;
  a.assign(1, cur_[static_cast<std::size_t>(i)]);
  b.assign(1, cur_[static_cast<std::size_t>(j)]);
  a.insert(a.end(), p_.neighbors(a[0]), p_.neighbors(a[0]) + kn);
  b.insert(b.end(), p_.neighbors(b[0]), p_.neighbors(b[0]) + kn);
  return improve(i, j, a.data(), static_cast<int>(a.size()), b.data(), static_cast<int>(b.size()));
}

bool LocalSearch::pair_best_response(int i, int j) {
  const int n = sh_.n;
  for (std::size_t s = 0; s < lw_.dirs.size(); ++s) fixed_support(i, j, static_cast<int>(s));
  const Key start = cur_key_;
  auto& fixed = lw_.fixed_samples;
  fixed.clear();
  for (int l = 0; l < n; ++l)
    if (l != i && l != j) fixed.push_back(cur_[static_cast<std::size_t>(l)]);
  lw_.pair_dirs.clear();
  if (n == 3) moment_directions(p_.grasp_problem(), fixed[0], lw_.pair_dirs);
  // Candidates for either moving contact.
  auto& cand = lw_.list_a;
  cand.clear();
  for (int k : p_.allowed_samples()) {
    bool ok = true;
    for (int f : fixed) ok = ok && p_.pair_ok(k, f);
    if (ok) cand.push_back(k);
  }
  const std::function<bool()> stop = [this] { return exhausted(); };
  PairQuery q;
  q.table = &lw_;
  q.extra = &lw_.pair_dirs;
  q.fixed = fixed.data();
  q.num_fixed = static_cast<int>(fixed.size());
  q.fixed3 = n == 3 ? fixed[0] : -1;
  q.t = std::max(0.0, start.a);
  q.cand = &cand;
  q.skip_a = cur_[static_cast<std::size_t>(i)];
  q.skip_b = cur_[static_cast<std::size_t>(j)];
  // With a weak incumbent almost every pair passes the bounds: the enumeration is capped.
  q.max_pairs = anchor_mode_ ? kAnchorPairCap : kPairCap;
  q.max_visits = kPairVisits;
  q.offset = cand.empty() ? 0 : rng_.below(static_cast<int>(cand.size()));
  q.seen = lw_.next_id - 1;
  q.stop = &stop;
  lw_.heap.clear();
  enumerate_pairs(sh_, q, lw_, lw_.heap);
  // Each pair is listed once, with k < k2 (contact i takes the smaller sample); the heap's
  // order is total, so the order they were listed in does not matter.
  return run_candidates(i, j, start);
}

bool LocalSearch::improve(int i, int j, const int* list_i, int ni, const int* list_j, int nj) {
  const int n = sh_.n;
  const int cur_i = cur_[static_cast<std::size_t>(i)];
  const int cur_j = j >= 0 ? cur_[static_cast<std::size_t>(j)] : -1;
  for (std::size_t s = 0; s < lw_.dirs.size(); ++s) fixed_support(i, j, static_cast<int>(s));
  const Key start = cur_key_;
  auto& heap = lw_.heap;
  heap.clear();
  auto fits = [&](int k) {
    for (int l = 0; l < n; ++l)
      if (l != i && l != j && !p_.pair_ok(k, cur_[static_cast<std::size_t>(l)])) return false;
    return true;
  };
  const std::int64_t seen = lw_.next_id - 1;
  for (int a = 0; a < ni; ++a) {
    const int k = list_i[a];
    if (!fits(k)) continue;
    for (int b = 0; b < (j >= 0 ? nj : 1); ++b) {
      const int k2 = j >= 0 ? list_j[b] : -1;
      if (k == cur_i && k2 == cur_j) continue;
      if (j >= 0 && (!fits(k2) || !p_.pair_ok(k, k2))) continue;
      Candidate c{std::numeric_limits<double>::infinity(), 0.0, k, k2, seen};
      for (int x = 0; x < lw_.num_extra; ++x)
        c.bound = std::min(c.bound, std::max(lw_.extra_fixed[x],
                                             lw_.extra_support[static_cast<std::size_t>(x) * sh_.K + k]));
      bound(i, j, k, k2, -1, c, start.a);
      if (better(Key{c.bound, c.bound_b}, start)) heap.push_back(c);
      else ++out_.pruned;
    }
  }
  return run_candidates(i, j, start);
}

bool LocalSearch::run_candidates(int i, int j, const Key& start) {
  auto& heap = lw_.heap;
  auto less = candidate_less;
  std::make_heap(heap.begin(), heap.end(), less);
  const std::int64_t first_eval = out_.evaluations;
  // Once an improvement is found, the move stops after this many evaluations (the best
  // candidates come first; proving that nothing improves needs the whole list).
  const std::int64_t patience = j >= 0 ? kPairPatience : kSinglePatience;
  Candidate best_c{0, 0, -1, -1, 0};
  Key best_key = start;
  GraspQuality best_q;
  std::vector<int>& g = lw_.grasp;
  g = cur_;
  while (!heap.empty() && !exhausted()) {
    std::pop_heap(heap.begin(), heap.end(), less);
    Candidate c = heap.back();
    heap.pop_back();
    if (!better(Key{c.bound, c.bound_b}, best_key) ||
        (patience > 0 && best_c.k >= 0 && out_.evaluations - first_eval >= patience) ||
        out_.evaluations - first_eval >= (anchor_mode_ ? kAnchorEvals : kMoveEvals)) {
      out_.pruned += static_cast<std::int64_t>(heap.size()) + 1;  // the largest bound cannot improve
      heap.clear();
      break;
    }
    if (c.seen < lw_.next_id - 1) {  // directions learned since: tighten and requeue
      bound(i, j, c.k, c.k2, c.seen, c);
      c.seen = lw_.next_id - 1;
      heap.push_back(c);
      std::push_heap(heap.begin(), heap.end(), less);
      continue;
    }
    g[static_cast<std::size_t>(i)] = c.k;
    if (j >= 0) g[static_cast<std::size_t>(j)] = c.k2;
    const GraspQuality q = evaluate(g.data());
    const Key key = exact_key(sh_, q, g.data());
    if (better(key, best_key)) {
      best_key = key;
      best_c = c;
      best_q = q;
    }
    learn(q, [&](int slot) { fixed_support(i, j, slot); });
  }
  if (best_c.k < 0) return false;
  cur_[static_cast<std::size_t>(i)] = best_c.k;
  if (j >= 0) cur_[static_cast<std::size_t>(j)] = best_c.k2;
  cur_q_ = best_q;
  cur_key_ = best_key;
  learn_hull();
  return true;
}

void LocalSearch::learn_hull() {
  const int want = kHullFacets;
  if (want <= 0 || sh_.type != GraspType::Power || !qualifies(cur_q_)) return;
  const WrenchMatrix& W = p_.grasp_problem().sample_wrenches();
  const int m = sh_.m;
  lw_.hull_points.resize(6, static_cast<Eigen::Index>(sh_.n) * m);
  for (int l = 0; l < sh_.n; ++l)
    lw_.hull_points.middleCols(static_cast<Eigen::Index>(l) * m, m) =
        W.middleCols(static_cast<Eigen::Index>(cur_[static_cast<std::size_t>(l)]) * m, m);
  if (sh_.linf) return;
  HullOptions ho;
  ho.compute_neighbors = false;
  ho.compute_volume = false;
  convex_hull(lw_.hull_points, ho, lw_.hull_ws, lw_.hull);
  const HullResult& h = lw_.hull;
  const int F = h.num_facets();
  if (F == 0 || h.rank < 6) return;
  auto& order = lw_.order;
  order.resize(static_cast<std::size_t>(F));
  for (int f = 0; f < F; ++f) order[static_cast<std::size_t>(f)] = f;
  const int r = std::min(F, want);
  std::partial_sort(order.begin(), order.begin() + r, order.end(), [&](int x, int y) {
    const double ox = h.offsets[static_cast<std::size_t>(x)], oy = h.offsets[static_cast<std::size_t>(y)];
    return ox < oy || (ox == oy && x < y);
  });
  for (int t = 0; t < r; ++t)
    lw_.add_direction(sh_, Eigen::Map<const Wrench>(h.normals.data() + 6 * order[static_cast<std::size_t>(t)]));
}

void LocalSearch::keep_optimum() {
  if (better(cur_key_, best_key_)) {
    best_ = cur_;
    best_q_ = cur_q_;
    best_key_ = cur_key_;
  }
  if (!qualifies(cur_q_)) return;
  for (const auto& r : out_.optima)
    if (same_contact_set(r.indices, cur_)) return;
  auto before = [this](const GraspRecord& x, const GraspRecord& y) { return ggl_before(x, y, sh_.type); };
  // The rows are distinct contact sets, so the order is total and the best kKeptOptima are
  // one list: a full list's last row is overwritten (no allocation) or the new one is last.
  if (out_.optima.size() < static_cast<std::size_t>(kKeptOptima)) {
    out_.optima.reserve(static_cast<std::size_t>(kKeptOptima));  // once: no regrowth
    out_.optima.push_back({cur_, cur_q_});
  } else {
    GraspRecord& last = out_.optima.back();
    if (!ggl_before(cur_q_, cur_, last.quality, last.indices, sh_.type)) return;
    last.indices = cur_;
    last.quality = cur_q_;
  }
  std::sort(out_.optima.begin(), out_.optima.end(), before);
}

bool LocalSearch::perturb() {
  const int n = sh_.n;
  const std::vector<int>& allowed = p_.allowed_samples();
  std::vector<int>& g = lw_.kick;  // reused: a kick precedes every evaluation of a perturbation
  for (int attempt = 0; attempt < 32; ++attempt) {
    g = best_;
    const int moves = (n > 2 && rng_.uniform() < 0.5) ? 2 : 1;
    const int first = rng_.below(n);
    for (int t = 0; t < moves; ++t) {
      const int i = (first + t * (1 + rng_.below(n - 1))) % n;
      int& k = g[static_cast<std::size_t>(i)];
      if (rng_.uniform() < 0.5 && p_.num_neighbors() > 0) {
        const int hops = 2 + rng_.below(5);
        for (int h = 0; h < hops; ++h) k = p_.neighbors(k)[rng_.below(p_.num_neighbors())];
      } else {
        k = allowed[static_cast<std::size_t>(rng_.below(static_cast<int>(allowed.size())))];
      }
    }
    if (!p_.grasp_ok(g.data())) continue;
    ++version_;
    cur_ = g;
    cur_q_ = evaluate(cur_.data());
    cur_key_ = exact_key(sh_, cur_q_, cur_.data());
    learn(cur_q_, [](int) {});
    return true;
  }
  return false;
}

}  // namespace grasp_tool::detail
