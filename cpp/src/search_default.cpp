// The default strategy: a random seeding GGL, then independent iterated local searches
// from its best distinct rows. Each local search moves one contact at a time to the best
// allowed sample of the whole surface for the other contacts fixed (an exact best
// response), and escapes a local optimum by kicking one or two contacts (to a random
// sample, or a few steps along the kNN graph) from the best grasp it knows. For 3-contact
// power grasps (L1) an anchor sweep follows: for each anchor sample, the best pair with the
// anchor fixed against the best grasp known, which restarts the climb in other basins (the
// local optima of the pair move share no contact with each other, so no move joins them).
//
// The best response is cheap because most candidates are decided without an evaluation
// by a support-function bound (docs/conventions.md, branch and bound): a ball of radius
// eps around the origin inside W means h_W(u) >= eps for every unit u, and
// h_W(u) = max_i max_j u . w_ij (L1) or sum_i max(0, max_j u . w_ij) (L-infinity). Each task keeps
// a set of directions (the 12 coordinate axes, then the weakest-facet normals of grasps it
// evaluates) with the support of every sample along each, so the bound of a candidate is
// |directions| max operations. For precision under L1 the measure itself is the largest
// per-sample wrench norm of the contacts, so candidates are ranked exactly and only their
// force closure needs an evaluation.
//
// Determinism: tasks (seeding and local) are fixed in number and budget, each uses its own
// random stream (seed, phase, task) and its own workspace, and results are reduced in task
// order, so the result does not depend on the thread count or scheduling.
#include "search_detail.hpp"

#include <omp.h>

#include <Eigen/Eigenvalues>

#include <exception>
#include <numeric>

namespace grasp_tool::detail {
namespace {

constexpr int kSeedTasks = 32;
constexpr int kSweepTasks = 16;    // anchor-sweep tasks per round (phase 3)
constexpr int kSweepRounds = 8;    // sweep rounds (the incumbent is shared between rounds)
// Share of the evaluation budget for the sweep (the seeding takes 10%, the local searches the
// rest). 0.6 starved the local searches on the screwdrivers, whose anchors mostly end at the
// evaluation cap: docs/search.md, "Budget split".
constexpr double kSweepShare = 0.3;
constexpr std::int64_t kEvaluationsPerAnchor = 32;  // anchors swept = budget / this
constexpr std::int64_t kMinAnchors = 256;
constexpr std::size_t kPairCap = 20000;       // candidate pairs kept by one pair move
constexpr std::size_t kAnchorPairCap = 4000;  // the same for a sweep anchor
// Pairs one pair move may test after the masks: every pair of a 2000-sample set (so no cap
// below that), but a 20000-sample set with a weak incumbent would otherwise test all 2e8
// pairs against the line-moment bounds, for minutes per move.
constexpr std::int64_t kPairVisits = 2'000'000;
constexpr std::int64_t kMoveEvals = 100;     // evaluations a move spends without improving
constexpr std::int64_t kAnchorEvals = 24;    // the same for a sweep anchor
constexpr int kSeedKeep = 16;       // rows kept per seeding task
constexpr int kLearned = 64;       // learned direction slots per local-search task
constexpr int kHarvest = 4;        // facets taken from an evaluation that built a hull
constexpr int kHullFacets = 24;    // facets taken from the full hull of a new incumbent
constexpr int kSinglePatience = 4; // evaluations a one-contact move goes on after improving
constexpr int kPairPatience = 8;   // the same for a pair move
constexpr int kSphere = 32;        // pure-force and pure-torque base directions each
constexpr int kKeptOptima = 8;      // local optima per task offered to the GGL
constexpr double kNovelDirection = 0.999;

/// Lexicographic objective, larger is better. Power: (eps, 0). Precision L1:
/// (-precision, -sum of the contacts' wrench norms), the second term breaking the plateaus
/// where only the worst contact matters.
struct Key {
  double a = -std::numeric_limits<double>::infinity();
  double b = 0.0;
};
inline bool better(const Key& x, const Key& y) { return x.a > y.a || (x.a == y.a && x.b > y.b); }

/// The state shared read-only by all tasks.
struct Shared {
  const SearchProblem* problem = nullptr;
  GraspType type = GraspType::Power;
  bool linf = false;
  bool exact_precision = false;  // precision under L1: ranked exactly from wrench norms
  int K = 0, n = 0, m = 0;
  std::vector<Wrench> base_dirs;
  std::vector<double> base_support;  // K x base_dirs, column-major
};

/// The anchor sweep needs the pair move with one fixed contact: 3 contacts, power, L1.
inline bool sweep_applies(const Shared& sh) {
  return sh.n == 3 && sh.type == GraspType::Power && !sh.linf;
}

/// Support of every sample along u: out[k] = max_j u . w_kj (L1), or under L-infinity the
/// support of the contact's conv({0} U {w_kj}), max(0, max_j u . w_kj), whose sum over the
/// contacts is the support of the Minkowski sum.
void sample_support(const Shared& sh, const Wrench& u, Eigen::RowVectorXd& buf, double* out) {
  const WrenchMatrix& W = sh.problem->grasp_problem().sample_wrenches();
  buf.noalias() = u.transpose() * W;
  const Eigen::Map<const Eigen::MatrixXd> M(buf.data(), sh.m, sh.K);
  if (sh.linf)
    Eigen::Map<Eigen::RowVectorXd>(out, sh.K) = M.colwise().maxCoeff().cwiseMax(0.0);
  else
    Eigen::Map<Eigen::RowVectorXd>(out, sh.K) = M.colwise().maxCoeff();
}

Key exact_key(const Shared& sh, const GraspQuality& q, const int* idx) {
  Key k;
  if (!qualifies(q)) return k;
  if (sh.type == GraspType::Power) {
    k.a = q.epsilon;
  } else if (sh.exact_precision) {
    double mx = 0, sum = 0;
    for (int i = 0; i < sh.n; ++i) {
      const double p = sh.problem->sample_wrench_norm(idx[i]);
      mx = std::max(mx, p);
      sum += p;
    }
    k.a = -mx;
    k.b = -sum;
  } else {
    k.a = -q.precision;
  }
  return k;
}

/// A direction u with small (ideally negative) support h_W(u) for a wrench set that is not
/// force closure: u = -x / |x| for x the point of conv(W) nearest the origin, by Gilbert's
/// algorithm (a few hundred cheap steps; any u gives a valid bound, a good one cuts more).
/// Returns false when x is (numerically) the origin.
bool separating_direction(const Eigen::Ref<const WrenchMatrix>& W, Wrench& u) {
  const Eigen::Index N = W.cols();
  if (N == 0) return false;
  Wrench x = W.col(0);
  const double scale = W.colwise().norm().maxCoeff();
  for (int it = 0; it < 200; ++it) {
    Eigen::Index j = 0;
    (W.transpose() * x).minCoeff(&j);
    const Wrench d = W.col(j) - x;
    const double gap = -x.dot(d);  // x.x - w_j.x >= |x| * (|x| - dist) / ...
    if (gap <= 1e-12 * scale * scale) break;
    const double t = std::min(1.0, gap / d.squaredNorm());
    x += t * d;
  }
  const double len = x.norm();
  if (!(len > 1e-9 * scale)) return false;
  u = -x / len;
  return true;
}

/// Per-thread buffers of a local search: evaluation workspace, direction slots with the
/// support of every sample, candidate heap.
struct LocalWorkspace {
  GraspWorkspace ws;
  std::vector<Wrench> dirs;
  std::vector<std::int64_t> ids;  // id of the direction in each slot (increasing)
  std::vector<double> support;    // K x kMaxDirections, column-major
  std::int64_t next_id = 0;
  int next_replace = 0;
  int max_dirs = 0;
  Eigen::RowVectorXd buf;
  std::vector<double> fixed;      // per slot: combined support of the fixed contacts
  struct Candidate {
    double bound;
    double bound_b;
    int k;
    int k2;             // second moving contact's sample, -1 for a one-contact move
    std::int64_t seen;  // largest direction id included in the bound
  };
  std::vector<Candidate> heap;
  std::vector<int> grasp;
  std::vector<int> order;
  std::vector<int> list_a, list_b;
  WrenchMatrix hull_points;
  HullWorkspace hull_ws;
  HullResult hull;
  std::vector<Wrench> pair_dirs;
  std::vector<double> ext_support, ext_fixed;
  // Pair-move enumeration: per required direction the mask of the samples covering it, the
  // candidates' mask, the required directions and their cover counts, the partner mask.
  std::vector<std::uint64_t> masks, cand_mask, acc;
  std::vector<int> required, cover_count;
  std::vector<Wrench> line_moments;
  // Directions specific to one best response: +-the weakest singular directions of the
  // fixed contacts' wrenches (for n = 3 their null space: the moment about the line through
  // the two fixed contacts, which they cannot resist, so the moving contact must).
  static constexpr int kExtra = 4;
  int num_extra = 0;
  Wrench extra[kExtra];
  double extra_fixed[kExtra];
  std::vector<double> extra_support;  // K x kExtra
  WrenchMatrix fixed_wrenches;

  void reset(const Shared& sh) {
    dirs = sh.base_dirs;
    ids.resize(dirs.size());
    for (std::size_t s = 0; s < ids.size(); ++s) ids[s] = static_cast<std::int64_t>(s);
    next_id = static_cast<std::int64_t>(dirs.size());
    next_replace = static_cast<int>(dirs.size());
    max_dirs = static_cast<int>(dirs.size()) + kLearned;
    support.resize(static_cast<std::size_t>(sh.K) * static_cast<std::size_t>(max_dirs));
    std::copy(sh.base_support.begin(), sh.base_support.end(), support.begin());
    fixed.resize(static_cast<std::size_t>(max_dirs));
    grasp.resize(static_cast<std::size_t>(sh.n));
    extra_support.resize(static_cast<std::size_t>(sh.K) * kExtra);
    num_extra = 0;
  }
  const double* column(int s, int K) const { return support.data() + static_cast<std::ptrdiff_t>(s) * K; }

  /// Adds u when no slot is within kNovelDirection of it; returns the slot or -1.
  int add_direction(const Shared& sh, const Wrench& u) {
    if (!(u.squaredNorm() > 0.5)) return -1;
    for (const Wrench& d : dirs)
      if (d.dot(u) > kNovelDirection) return -1;
    int slot;
    if (static_cast<int>(dirs.size()) < max_dirs) {
      slot = static_cast<int>(dirs.size());
      dirs.push_back(u);
      ids.push_back(next_id);
    } else {  // replace the oldest learned direction, keep the base ones
      const int base = static_cast<int>(sh.base_dirs.size());
      slot = next_replace;
      next_replace = base + (next_replace + 1 - base) % (max_dirs - base);
      dirs[static_cast<std::size_t>(slot)] = u;
      ids[static_cast<std::size_t>(slot)] = next_id;
    }
    ++next_id;
    sample_support(sh, u, buf, support.data() + static_cast<std::ptrdiff_t>(slot) * sh.K);
    return slot;
  }
};

/// Outcome of a task.
struct TaskResult {
  std::vector<GraspRecord> optima;  // qualifying local optima, best first (<= kKeptOptima)
  std::int64_t evaluations = 0, force_closure = 0, pruned = 0;
  std::exception_ptr error;
};

class LocalSearch {
 public:
  LocalSearch(const Shared& sh, LocalWorkspace& lw, RunControl& control, Rng& rng,
              std::int64_t budget, bool master, TaskResult& out)
      : sh_(sh), p_(*sh.problem), lw_(lw), control_(control), rng_(rng), budget_(budget),
        master_(master), out_(out) {}

  void run(std::vector<int> start, const GraspQuality* start_quality) {
    begin(std::move(start), start_quality);
    while (!exhausted()) {
      climb();
      if (exhausted()) break;
      keep_optimum();
      if (!perturb()) break;
    }
    keep_optimum();
  }

  /// 3 contacts, power, L1: for each anchor sample c (in order), looks for a grasp that
  /// contains c and beats the best grasp known (the pair best response of the two other
  /// contacts with c fixed, whose branch and bound is cheap against a good incumbent);
  /// on success climbs from it. Against a fixed incumbent this is exhaustive over the
  /// anchors: no grasp containing a swept anchor beats the result (up to move patience).
  void sweep(std::vector<int> start, const GraspQuality& start_quality, const int* anchors, int count) {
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

  void begin(std::vector<int> start, const GraspQuality* start_quality) {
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

  /// Moves to a local optimum of the one-contact, pair and ridge moves (or until the budget).
  void climb() {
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

 private:
  bool exhausted() {
    return out_.evaluations >= budget_ || control_.poll(master_) || control_.stop.load();
  }

  GraspQuality evaluate(const int* idx) {
    GraspQuality q = evaluate_grasp(p_.grasp_problem(), idx, sh_.n, lw_.ws);
    ++out_.evaluations;
    control_.evaluations.fetch_add(1, std::memory_order_relaxed);
    if (qualifies(q)) ++out_.force_closure;
    return q;
  }

  /// Adds the normals of the facets nearest the origin of the last hull (the directions
  /// that bound grasps sharing most contacts with this one). Calls on_slot(slot) for each.
  template <class OnSlot>
  void learn(const GraspQuality& q, OnSlot&& on_slot) {
    if (sh_.type != GraspType::Power) return;
    if (!q.force_closure) {
      Wrench u;
      if (separating_direction(lw_.ws.wrenches(), u)) {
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

  /// Combined support, along slot s, of the contacts that stay (all but i and j).
  void fixed_support(int i, int j, int s) {
    double v = sh_.linf ? 0.0 : -std::numeric_limits<double>::infinity();
    const double* col = lw_.column(s, sh_.K);
    for (int l = 0; l < sh_.n; ++l) {
      if (l == i || l == j) continue;
      const double h = col[cur_[static_cast<std::size_t>(l)]];
      v = sh_.linf ? v + h : std::max(v, h);
    }
    lw_.fixed[static_cast<std::size_t>(s)] = v;
  }

  /// Upper bound of the key of the grasp with contact i moved to sample k (and contact j
  /// to k2 when j >= 0), over the direction slots with ids > seen, combined with c.bound.
  void bound(int i, int j, int k, int k2, std::int64_t seen, LocalWorkspace::Candidate& c,
             double floor = -std::numeric_limits<double>::infinity()) {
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

  /// The weak directions of the fixed contacts (all but i) for the power bound.
  void weak_directions(int i) {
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

  /// Moves contact i to the best allowed sample of the whole surface for the others fixed.
  bool best_response(int i) {
    weak_directions(i);
    const std::vector<int>& all = p_.allowed_samples();
    return improve(i, -1, all.data(), static_cast<int>(all.size()), nullptr, 0);
  }

  /// Moves contacts i and j together to the best pair among their kNN neighbourhoods (the
  /// ridge moves a one-contact move cannot make).
  bool pair_move(int i, int j) {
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

  /// Support of sample k along v and along -v (one pass over its cone edges).
  void support_pm(int k, const Wrench& v, double& plus, double& minus) const {
    const WrenchMatrix& W = p_.grasp_problem().sample_wrenches();
    double hi = -std::numeric_limits<double>::infinity(), lo = std::numeric_limits<double>::infinity();
    for (int e = 0; e < sh_.m; ++e) {
      const double d = v.dot(W.col(static_cast<Eigen::Index>(k) * sh_.m + e));
      hi = std::max(hi, d);
      lo = std::min(lo, d);
    }
    plus = hi;
    minus = -lo;
  }

  /// Unit wrench direction of the moment about the line through samples a and b: neither
  /// contact can resist it (v . w = 0 for all their wrenches), so a third must.
  Wrench line_moment(int a, int b) const {
    const GraspProblem& gp = p_.grasp_problem();
    const Eigen::Vector3d ra = gp.points().col(a) - gp.options().center;
    Eigen::Vector3d d = gp.points().col(b) - gp.points().col(a);
    Wrench v;
    if (!(d.norm() > 0)) return Wrench::Zero();
    d.normalize();
    v << -d.cross(ra), gp.options().torque_scale * d;
    return v.normalized();
  }

  /// Moves contacts i and j together to the best pair of the whole surface for the others
  /// fixed, by branch and bound: a candidate pair must, along every direction where the
  /// fixed contacts' support is at most t (the incumbent epsilon), have a contact with
  /// support above t. A first sample's partners are the AND of the masks of the directions it
  /// leaves uncovered (partners above it only: each pair once). For n = 3 the directions include the moments about the fixed contact
  /// (26 axes) and, per pair, the moments about the lines through two of the three contacts.
  bool pair_best_response(int i, int j) {
    const int n = sh_.n, K = sh_.K;
    const GraspProblem& gp = p_.grasp_problem();
    for (std::size_t s = 0; s < lw_.dirs.size(); ++s) fixed_support(i, j, static_cast<int>(s));
    const Key start = cur_key_;
    const double t = std::max(0.0, start.a);
    int fixed3 = -1;  // the fixed contact's sample when n == 3
    auto& ext = lw_.pair_dirs;
    ext.clear();
    if (n == 3) {
      fixed3 = cur_[static_cast<std::size_t>(3 - i - j)];
      const Eigen::Vector3d ra = gp.points().col(fixed3) - gp.options().center;
      const double rho = gp.options().torque_scale;
      const int count = 26;
      const double golden = M_PI * (3.0 - std::sqrt(5.0));
      for (int q = 0; q < count; ++q) {
        const double z = 1.0 - (2.0 * q + 1.0) / count;
        const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
        const Eigen::Vector3d b(r * std::cos(golden * q), r * std::sin(golden * q), z);
        Wrench u;
        u << ra.cross(b) / rho, b;
        ext.push_back(u.normalized());
      }
    }
    const int S = static_cast<int>(lw_.dirs.size());
    const int E = static_cast<int>(ext.size());
    const int D = S + E;
    lw_.ext_support.resize(static_cast<std::size_t>(K) * static_cast<std::size_t>(std::max(E, 1)));
    lw_.ext_fixed.resize(static_cast<std::size_t>(std::max(E, 1)));
    for (int x = 0; x < E; ++x) {
      double* col = lw_.ext_support.data() + static_cast<std::ptrdiff_t>(x) * K;
      sample_support(sh_, ext[static_cast<std::size_t>(x)], lw_.buf, col);
      double f = -std::numeric_limits<double>::infinity();
      for (int l = 0; l < n; ++l)
        if (l != i && l != j) f = std::max(f, col[cur_[static_cast<std::size_t>(l)]]);
      lw_.ext_fixed[static_cast<std::size_t>(x)] = f;
    }
    auto h = [&](int d, int k) {
      return d < S ? lw_.column(d, K)[k] : lw_.ext_support[static_cast<std::size_t>(d - S) * K + k];
    };
    auto fixed_h = [&](int d) {
      return d < S ? lw_.fixed[static_cast<std::size_t>(d)] : lw_.ext_fixed[static_cast<std::size_t>(d - S)];
    };
    // Candidates for either moving contact, their direction bitsets and the covers.
    auto& cand = lw_.list_a;
    cand.clear();
    for (int k : p_.allowed_samples()) {
      bool ok = true;
      for (int l = 0; l < n && ok; ++l)
        if (l != i && l != j) ok = p_.pair_ok(k, cur_[static_cast<std::size_t>(l)]);
      if (ok) cand.push_back(k);
    }
    // Per direction the fixed contacts do not cover (support <= t): the mask of the
    // candidates that do (one bit per sample). A pair qualifies only if every such
    // direction is covered by one of its two samples, so for a first sample k the possible
    // partners are the AND of the masks of the directions k leaves uncovered, taken from
    // the most constrained direction on (usually empty after a few words of work).
    const int kw = (K + 63) / 64;
    auto& req = lw_.required;  // most constrained first
    req.clear();
    auto& masks = lw_.masks;
    masks.assign(static_cast<std::size_t>(D) * kw, 0);
    auto& counts = lw_.cover_count;
    counts.assign(static_cast<std::size_t>(D), 0);
    for (int d = 0; d < D; ++d) {
      if (fixed_h(d) > t) continue;  // the fixed contacts cover it
      std::uint64_t* md = masks.data() + static_cast<std::size_t>(d) * kw;
      int c = 0;
      for (int k : cand)
        if (h(d, k) > t) {
          md[k >> 6] |= 1ULL << (k & 63);
          ++c;
        }
      counts[static_cast<std::size_t>(d)] = c;
      req.push_back(d);
    }
    std::sort(req.begin(), req.end(), [&](int x, int y) {
      const int cx = counts[static_cast<std::size_t>(x)], cy = counts[static_cast<std::size_t>(y)];
      return cx != cy ? cx < cy : x < y;
    });
    auto& cmask = lw_.cand_mask;
    cmask.assign(static_cast<std::size_t>(kw), 0);
    for (int k : cand) cmask[static_cast<std::size_t>(k >> 6)] |= 1ULL << (k & 63);
    const int cur_i = cur_[static_cast<std::size_t>(i)], cur_j = cur_[static_cast<std::size_t>(j)];
    auto& heap = lw_.heap;
    heap.clear();
    const std::int64_t seen = lw_.next_id - 1;
    auto& lm = lw_.line_moments;
    if (fixed3 >= 0) lm.resize(static_cast<std::size_t>(K));
    auto& acc = lw_.acc;
    acc.resize(static_cast<std::size_t>(kw));
    // With a weak incumbent almost every pair passes the bounds: the enumeration is capped,
    // visiting the first contact in a scattered order so that a capped move still samples
    // the whole surface.
    const int nc = static_cast<int>(cand.size());
    int stride = 7919 % std::max(nc, 1);
    while (nc > 1 && std::gcd(stride, nc) != 1) ++stride;
    const int offset = nc > 0 ? rng_.below(nc) : 0;
    if (fixed3 >= 0)
      for (int k : cand) lm[static_cast<std::size_t>(k)] = line_moment(fixed3, k);
    const std::size_t cap = anchor_mode_ ? kAnchorPairCap : kPairCap;
    std::int64_t visits = 0;
    for (int v = 0; v < nc && heap.size() < cap && visits < kPairVisits; ++v) {
      // A time limit or a cancel is noticed within a move too (the evaluations cannot change here).
      if ((v & 255) == 255 && exhausted()) break;
      const int k = cand[static_cast<std::size_t>((offset + static_cast<std::int64_t>(v) * stride) % nc)];
      // Partners k2 > k only: each unordered pair once.
      const int w0 = (k + 1) >> 6;
      if (w0 >= kw) continue;
      for (int w = w0; w < kw; ++w) acc[static_cast<std::size_t>(w)] = cmask[static_cast<std::size_t>(w)];
      if (((k + 1) & 63) != 0) acc[static_cast<std::size_t>(w0)] &= ~0ULL << ((k + 1) & 63);
      bool any = true;
      for (int d : req) {
        const std::uint64_t* md = masks.data() + static_cast<std::size_t>(d) * kw;
        if ((md[k >> 6] >> (k & 63)) & 1ULL) continue;  // k covers d
        std::uint64_t o = 0;
        for (int w = w0; w < kw; ++w) o |= (acc[static_cast<std::size_t>(w)] &= md[w]);
        if (!o) {
          any = false;
          break;
        }
      }
      if (!any) continue;
      for (int w = w0; w < kw; ++w)
        for (std::uint64_t x = acc[static_cast<std::size_t>(w)]; x; x &= x - 1) {
          const int k2 = w * 64 + __builtin_ctzll(x);
          ++visits;
          if (!p_.pair_ok(k, k2)) continue;
          if ((k == cur_i && k2 == cur_j) || (k == cur_j && k2 == cur_i)) continue;
          double b = std::numeric_limits<double>::infinity();
          if (fixed3 >= 0) {
            double pl, mi;
            support_pm(k2, lm[static_cast<std::size_t>(k)], pl, mi);
            b = std::min(pl, mi);
            if (b <= t) continue;
            support_pm(k, lm[static_cast<std::size_t>(k2)], pl, mi);
            b = std::min(b, std::min(pl, mi));
            if (b <= t) continue;
            support_pm(fixed3, line_moment(k, k2), pl, mi);
            b = std::min(b, std::min(pl, mi));
            if (b <= t) continue;
          }
          for (int d = 0; d < D && b > t; ++d) b = std::min(b, std::max(fixed_h(d), std::max(h(d, k), h(d, k2))));
          if (b <= t) continue;
          heap.push_back(LocalWorkspace::Candidate{b, 0.0, k, k2, seen});
        }
    }
    // Each pair is listed once, with k < k2 (contact i takes the smaller sample); the heap's
    // order is total, so the order they were listed in does not matter.
    return run_candidates(i, j, start);
  }

  static bool candidate_less(const LocalWorkspace::Candidate& x, const LocalWorkspace::Candidate& y) {
    if (x.bound != y.bound) return x.bound < y.bound;
    if (x.bound_b != y.bound_b) return x.bound_b < y.bound_b;
    if (x.k != y.k) return x.k > y.k;  // ties: the lower indices first
    return x.k2 > y.k2;
  }

  /// Exact best move of contact i over list_i (and j over list_j when j >= 0) by branch and
  /// bound: candidates by decreasing bound, evaluated until no bound beats the best found.
  bool improve(int i, int j, const int* list_i, int ni, const int* list_j, int nj) {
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
        LocalWorkspace::Candidate c{std::numeric_limits<double>::infinity(), 0.0, k, k2, seen};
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

  /// Evaluates the candidates of lw_.heap by decreasing bound until no bound beats the best
  /// found (bounds are tightened lazily by the directions learned meanwhile); moves to the
  /// best when it beats `start`.
  bool run_candidates(int i, int j, const Key& start) {
    auto& heap = lw_.heap;
    auto less = candidate_less;
    std::make_heap(heap.begin(), heap.end(), less);
    const std::int64_t first_eval = out_.evaluations;
    // Once an improvement is found, the move stops after this many evaluations (the best
    // candidates come first; proving that nothing improves needs the whole list).
    const std::int64_t patience = j >= 0 ? kPairPatience : kSinglePatience;
    LocalWorkspace::Candidate best_c{0, 0, -1, -1, 0};
    Key best_key = start;
    GraspQuality best_q;
    std::vector<int>& g = lw_.grasp;
    g = cur_;
    while (!heap.empty() && !exhausted()) {
      std::pop_heap(heap.begin(), heap.end(), less);
      LocalWorkspace::Candidate c = heap.back();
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

  /// The facets nearest the origin of the current grasp's full hull become directions: they
  /// bound the grasps near it, which are the ones that compete (the evaluator's fast path
  /// computes epsilon without building these facets).
  void learn_hull() {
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

  void keep_optimum() {
    if (better(cur_key_, best_key_)) {
      best_ = cur_;
      best_q_ = cur_q_;
      best_key_ = cur_key_;
    }
    if (!qualifies(cur_q_)) return;
    for (const auto& r : out_.optima) {
      std::vector<int> a = r.indices, b = cur_;
      std::sort(a.begin(), a.end());
      std::sort(b.begin(), b.end());
      if (a == b) return;
    }
    out_.optima.push_back({cur_, cur_q_});
    std::sort(out_.optima.begin(), out_.optima.end(), [this](const GraspRecord& x, const GraspRecord& y) {
      return ggl_before(x, y, sh_.type);
    });
    if (out_.optima.size() > kKeptOptima) out_.optima.resize(kKeptOptima);
  }

  /// Kicks one or two contacts of the task's best grasp; false when no feasible kick exists.
  bool perturb() {
    const int n = sh_.n;
    const std::vector<int>& allowed = p_.allowed_samples();
    for (int attempt = 0; attempt < 32; ++attempt) {
      std::vector<int> g = best_;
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

/// One seeding task: random feasible grasps, the best kSeedKeep qualifying kept. Grasps whose
/// bound over the coordinate directions cannot enter the full table are not evaluated.
void seed_task(const Shared& sh, RunControl& control, std::uint64_t seed, int task,
               std::int64_t budget, bool master, GraspWorkspace& ws, TaskResult& out) {
  Rng rng(seed, kSeeding, static_cast<std::uint64_t>(task));
  const int n = sh.n;
  std::vector<int> g(static_cast<std::size_t>(n));
  const std::int64_t max_draws = 20 * budget + 100;
  int failed = 0;
  for (std::int64_t d = 0; d < max_draws && out.evaluations < budget; ++d) {
    if (control.poll(master)) break;
    if (!random_grasp(*sh.problem, rng, g.data())) {
      if (++failed > 100) break;
      continue;
    }
    const bool full = static_cast<int>(out.optima.size()) >= kSeedKeep;
    if (full && sh.type == GraspType::Power) {
      double b = std::numeric_limits<double>::infinity();
      for (std::size_t s = 0; s < sh.base_dirs.size(); ++s) {
        const double* col = sh.base_support.data() + static_cast<std::ptrdiff_t>(s) * sh.K;
        double v = sh.linf ? 0.0 : -std::numeric_limits<double>::infinity();
        for (int i = 0; i < n; ++i) v = sh.linf ? v + col[g[static_cast<std::size_t>(i)]]
                                                : std::max(v, col[g[static_cast<std::size_t>(i)]]);
        b = std::min(b, v);
      }
      if (b <= out.optima.back().quality.epsilon) {
        ++out.pruned;
        continue;
      }
    }
    const GraspQuality q = evaluate_grasp(sh.problem->grasp_problem(), g.data(), n, ws);
    ++out.evaluations;
    control.evaluations.fetch_add(1, std::memory_order_relaxed);
    if (!qualifies(q)) continue;
    ++out.force_closure;
    GraspRecord r{g, q};
    if (full && !ggl_before(r, out.optima.back(), sh.type)) continue;
    out.optima.push_back(std::move(r));
    normalise_ggl(out.optima, sh.type, kSeedKeep);
  }
}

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

}  // namespace

SearchResult run_default(const SearchProblem& problem, const SearchOptions& options,
                         RunControl& control) {
  Shared sh;
  sh.problem = &problem;
  sh.type = problem.type();
  sh.n = problem.contacts();
  sh.K = problem.num_samples();
  sh.m = problem.grasp_problem().cone_edges();
  sh.linf = problem.grasp_problem().options().gws == GwsType::LInfinity;
  sh.exact_precision = sh.type == GraspType::Precision && !sh.linf;

  const bool timed_only = options.max_evaluations == 0 && options.max_seconds > 0;
  const std::int64_t budget = options.max_evaluations > 0 ? options.max_evaluations
                                                         : (sweep_applies(sh) ? 16000 : 4000);
  control.budget = budget;
  control.progress_in_time = timed_only;
  const int threads = options.threads > 0 ? options.threads : omp_get_max_threads();
  const std::size_t ggl_size = options.ggl_size > 0 ? static_cast<std::size_t>(options.ggl_size) : 64;

  for (int a = 0; a < 6; ++a)
    for (double s : {1.0, -1.0}) {
      Wrench u = Wrench::Zero();
      u[a] = s;
      sh.base_dirs.push_back(u);
    }
  auto fill_base_support = [&]() {
    sh.base_support.resize(static_cast<std::size_t>(sh.K) * sh.base_dirs.size());
    Eigen::RowVectorXd buf;
    for (std::size_t s = 0; s < sh.base_dirs.size(); ++s)
      sample_support(sh, sh.base_dirs[s], buf, sh.base_support.data() + static_cast<std::ptrdiff_t>(s) * sh.K);
  };
  // Pure force and pure torque directions spread over the sphere (a Fibonacci lattice):
  // they cut candidates whose force (or torque) parts cannot positively span R^3.
  {
    const int count = kSphere;
    const double golden = M_PI * (3.0 - std::sqrt(5.0));
    for (int part = 0; part < 2; ++part)
      for (int j = 0; j < count; ++j) {
        const double z = 1.0 - (2.0 * j + 1.0) / count;
        const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
        Wrench u = Wrench::Zero();
        u.segment<3>(3 * part) << r * std::cos(golden * j), r * std::sin(golden * j), z;
        sh.base_dirs.push_back(u);
      }
  }
  fill_base_support();

  SearchResult result;
  result.stats.threads = threads;
  // Adds a task's counters to the result and its grasps to the GGL (in task order).
  auto absorb = [&](TaskResult& t) {
    result.stats.force_closure += t.force_closure;
    result.stats.pruned += t.pruned;
    for (auto& r : t.optima) result.ggl.push_back(std::move(r));
  };
  auto rethrow = [&](std::vector<TaskResult>& tasks) {
    for (auto& t : tasks)
      if (t.error) std::rethrow_exception(t.error);
  };

  // Phase 1: the seeding GGL.
  const std::int64_t seed_budget = std::max<std::int64_t>(
      kSeedTasks, static_cast<std::int64_t>(static_cast<double>(budget) * options.seed_fraction));
  std::vector<TaskResult> seeds(kSeedTasks);
  {
    std::vector<GraspWorkspace> ws(static_cast<std::size_t>(threads));
    parallel_tasks(seeds, threads, control, [&](int t, int thread) {
      const std::int64_t b = seed_budget / kSeedTasks + (t < seed_budget % kSeedTasks ? 1 : 0);
      seed_task(sh, control, options.seed, t, b, thread == 0, ws[static_cast<std::size_t>(thread)],
                seeds[static_cast<std::size_t>(t)]);
    });
  }
  rethrow(seeds);
  std::vector<GraspRecord>& ggl = result.ggl;
  std::int64_t used = 0;
  for (auto& t : seeds) {
    used += t.evaluations;
    absorb(t);
  }
  result.stats.seed_evaluations = used;
  normalise_ggl(ggl, sh.type, std::max<std::size_t>(ggl_size, static_cast<std::size_t>(options.starts)));
  auto best_value = [&]() {
    return ggl.empty() ? std::numeric_limits<double>::quiet_NaN() : objective_value(ggl.front().quality, sh.type);
  };
  result.history.push_back(best_value());
  control.report();

  // Directions every local search starts with: the axes and the weakest-facet normals of
  // the best GGL rows (deterministic: the GGL is).
  if (sh.type == GraspType::Power) {
    for (std::size_t r = 0; r < ggl.size() && r < 16; ++r) {
      const Wrench& u = ggl[r].quality.weakest_direction;
      bool novel = u.squaredNorm() > 0.5;
      for (const Wrench& d : sh.base_dirs) novel = novel && d.dot(u) <= kNovelDirection;
      if (novel) sh.base_dirs.push_back(u);
    }
    fill_base_support();
  }

  // Phase 3 (3 contacts, power, L1): the anchor sweep from the best grasp found, in rounds:
  // every round's tasks start from the best grasp of the rounds before (reduced in task
  // order), so the threshold rises and later anchors are cheap to rule out. It gets
  // kSweepShare of the budget and budget / kEvaluationsPerAnchor anchors (a seeded
  // permutation of the allowed samples); a time budget alone sweeps every sample.
  const int M = options.starts;
  const bool sweep_on = sweep_applies(sh);
  const std::int64_t sweep_budget =
      !sweep_on ? 0
                : (timed_only ? std::numeric_limits<std::int64_t>::max() / 4
                              : static_cast<std::int64_t>(kSweepShare * static_cast<double>(budget)));
  std::vector<LocalWorkspace> lws(static_cast<std::size_t>(threads));
  int tasks_done = 0;
  auto run_sweep = [&]() {
    const int T = kSweepTasks;
    std::vector<int> order(problem.allowed_samples());
    {
      Rng rng(options.seed, kSweep, std::uint64_t{1} << 40);
      for (std::size_t a = order.size(); a > 1; --a)
        std::swap(order[a - 1], order[static_cast<std::size_t>(rng.below(static_cast<int>(a)))]);
      // At most one anchor per sweep evaluation: an anchor's pair move costs its enumeration
      // even when it evaluates nothing (256 anchors on a 20000-sample set took 40 s with
      // budget=50).
      if (!timed_only)
        order.resize(std::min<std::size_t>(
            order.size(), static_cast<std::size_t>(std::min<std::int64_t>(
                              sweep_budget, std::max<std::int64_t>(kMinAnchors, budget / kEvaluationsPerAnchor)))));
    }
    std::int64_t sweep_used = 0;
    const int rounds = kSweepRounds;
    const std::size_t per_round = (order.size() + rounds - 1) / rounds;
    for (int round = 0; round < rounds && !control.stop && !ggl.empty(); ++round) {
      const std::size_t lo = std::min(order.size(), per_round * static_cast<std::size_t>(round));
      const std::size_t hi = std::min(order.size(), per_round * static_cast<std::size_t>(round + 1));
      if (lo >= hi) break;
      const GraspRecord inc = ggl.front();
      const std::int64_t share = std::max<std::int64_t>(1, (sweep_budget - sweep_used) / ((rounds - round) * T));
      std::vector<TaskResult> sw(static_cast<std::size_t>(T));
      parallel_tasks(sw, threads, control, [&](int s, int thread) {
        std::vector<int> anchors;
        for (std::size_t a = lo + static_cast<std::size_t>(s); a < hi; a += static_cast<std::size_t>(T))
          anchors.push_back(order[a]);
        if (anchors.empty()) return;
        Rng rng(options.seed, kSweep, static_cast<std::uint64_t>(round * T + s));
        LocalWorkspace& lw = lws[static_cast<std::size_t>(thread)];
        lw.reset(sh);
        LocalSearch ls(sh, lw, control, rng, share, thread == 0, sw[static_cast<std::size_t>(s)]);
        ls.sweep(inc.indices, inc.quality, anchors.data(), static_cast<int>(anchors.size()));
      });
      rethrow(sw);
      tasks_done += T;
      for (auto& t : sw) {
        sweep_used += t.evaluations;
        absorb(t);
      }
      normalise_ggl(ggl, sh.type, std::max<std::size_t>(ggl_size, static_cast<std::size_t>(M)));
      result.history.push_back(best_value());
      control.report();
    }
  };

  // Phase 2: local searches, in rounds of `starts` tasks (one round for an evaluation
  // budget; rounds repeat until the deadline for a time budget alone, after the sweep).
  const std::int64_t local_budget =
      std::max<std::int64_t>(budget - used - (timed_only ? 0 : sweep_budget), M);
  for (int round = 0; !control.stop; ++round) {
    std::vector<TaskResult> local(static_cast<std::size_t>(M));
    parallel_tasks(local, threads, control, [&](int s, int thread) {
      const int task = round * M + s;
      Rng rng(options.seed, kLocal, static_cast<std::uint64_t>(task));
      LocalWorkspace& lw = lws[static_cast<std::size_t>(thread)];
      lw.reset(sh);
      const std::int64_t b = local_budget / M + (s < local_budget % M ? 1 : 0);
      LocalSearch ls(sh, lw, control, rng, b, thread == 0, local[static_cast<std::size_t>(s)]);
      if (round == 0 && static_cast<std::size_t>(s) < ggl.size()) {
        ls.run(ggl[static_cast<std::size_t>(s)].indices, &ggl[static_cast<std::size_t>(s)].quality);
      } else {
        std::vector<int> g(static_cast<std::size_t>(sh.n));
        if (random_grasp(problem, rng, g.data())) ls.run(g, nullptr);
      }
    });
    rethrow(local);
    tasks_done += M;
    for (auto& t : local) {
      absorb(t);
      normalise_ggl(ggl, sh.type, std::max<std::size_t>(ggl_size, static_cast<std::size_t>(M)));
      result.history.push_back(best_value());
    }
    ++result.stats.generations;
    control.report();
    if (round == 0 && sweep_on) run_sweep();
    if (!timed_only) break;
  }
  result.stats.tasks = kSeedTasks + tasks_done;
  normalise_ggl(ggl, sh.type, ggl_size);
  return result;
}

}  // namespace grasp_tool::detail
