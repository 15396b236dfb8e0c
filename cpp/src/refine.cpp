// Surface refinement of grasps (refine.hpp): a pattern search on the mesh. Per round every
// contact in turn tries, from its current point, the weakest facet's first-order direction
// (L1) and the 8 directions of its tangent plane (the basis and its diagonals) at the
// current step, each projected back to the mesh; the first move that improves is kept and
// repeated in the same direction while it improves. When no single contact improves, moves
// of all contacts at once (the joint facet direction, then a Householder basis of the joint
// tangent coordinates from a fixed-seed stream: orthogonal mesh-adaptive direct search, for
// the kinks of epsilon = min over facets). A round without a kept move halves the step. The
// stream restarts for every grasp, so the result is deterministic.
#include "grasp_tool/refine.hpp"

#include "check.hpp"
#include "facet_weights.hpp"
#include "quality_hints.hpp"
#include "thread_count.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <chrono>
#include <cmath>
#include <limits>

namespace grasp_tool {

namespace {

constexpr int kRepeats = 8;  // repeats of a kept move in its direction, at the same step
constexpr std::uint64_t kSeed = 0x5EED17ull;  // of the joint directions' stream
// A restart turns the 8 tangent directions (45 degrees apart) by 0.618 (the golden ratio's
// fraction) of their spacing, so successive restarts do not repeat a pattern.
constexpr double kRestartTurn = 0.6180339887498949 * 0.7853981633974483;

void check_options(const RefineOptions& o, bool need_size) {
  if (need_size && !(std::isfinite(o.object_size) && o.object_size > 0))
    detail::fail("options.object_size", "a finite length > 0 (m)", o.object_size);
  if (!need_size && !(std::isfinite(o.object_size) && o.object_size >= 0))
    detail::fail("options.object_size", "a finite length >= 0 (m; 0: the sample's diagonal)",
                 o.object_size);
  if (!(std::isfinite(o.initial_step) && o.initial_step > 0))
    detail::fail("options.initial_step", "a finite fraction > 0", o.initial_step);
  if (!(std::isfinite(o.tolerance) && o.tolerance > 0 && o.tolerance <= o.initial_step))
    detail::fail("options.tolerance", "a fraction in (0, initial_step]", o.tolerance);
  if (o.max_evaluations < 1) detail::fail("options.max_evaluations", "an integer >= 1", o.max_evaluations);
  if (o.grasps < 1) detail::fail("options.grasps", "an integer >= 1", o.grasps);
  if (o.restarts < 0) detail::fail("options.restarts", "an integer >= 0", o.restarts);
}

/// True when `cand` is better than `cur` for the grasp type (and qualifies).
bool better(const GraspQuality& cand, const GraspQuality& cur, GraspType type) {
  if (!qualifies(cand)) return false;
  if (type == GraspType::Power) return cand.epsilon > cur.epsilon * (1.0 + 1e-12);
  return cand.precision < cur.precision * (1.0 - 1e-12);
}

/// Aperture, spacing and excluded boxes at positions P (the mask is refused earlier).
bool feasible(const Eigen::Matrix3Xd& P, const GraspConstraints& c) {
  const Eigen::Index n = P.cols();
  for (Eigen::Index i = 0; i < n; ++i) {
    for (const Eigen::AlignedBox3d& box : c.exclude)
      if (box.contains(P.col(i))) return false;
    for (Eigen::Index j = i + 1; j < n; ++j) {
      const double d = (P.col(i) - P.col(j)).norm();
      if (d > c.max_aperture || d < c.min_spacing || d == 0.0) return false;
    }
  }
  return true;
}

/// The refinement of one grasp with its own workspace.
class Refiner {
 public:
  Refiner(const SurfaceIndex& surface, double mu, const WrenchSpaceOptions& wrench, GraspType type,
          const GraspConstraints& constraints, const RefineOptions& options)
      : surface_(surface), wrench_(wrench), type_(type), constraints_(constraints), options_(options) {
    contacts_.mu = Eigen::VectorXd::Constant(1, mu);
  }

  RefinedGrasp run(const Eigen::Matrix3Xd& points, const Eigen::Matrix3Xd& normals) {
    rng_ = kSeed;  // every grasp draws the same stream, whichever thread refines it
    angle_ = 0.0;
    RefinedGrasp g;
    g.points = points;
    g.normals = normals;
    const int n = static_cast<int>(points.cols());
    g.faces.assign(static_cast<std::size_t>(n), -1);
    g.start_quality = evaluate(g.points, g.normals);
    g.quality = g.start_quality;
    g.evaluations = 1;
    const double L = options_.object_size;
    double step = options_.initial_step * L;
    const double tol = options_.tolerance * L;
    g.final_step = step;
    if (!qualifies(g.quality)) return g;  // nothing to improve on: returned unchanged

    Eigen::Matrix3Xd trial_p, trial_n;
    int restart = 0;
    int moves_at_start = 0;
    for (;;) {
      if (step < tol) {
        // Converged at this pattern: restart from a full step with a turned pattern while
        // the last start moved the grasp.
        if (restart >= options_.restarts || g.moves == moves_at_start) break;
        ++restart;
        moves_at_start = g.moves;
        step = options_.initial_step * L;
        angle_ = restart * kRestartTurn;
      }
      if (g.evaluations >= options_.max_evaluations) break;
      bool moved = false;
      for (int c = 0; c < n && g.evaluations < options_.max_evaluations; ++c) {
        directions(g, c);
        for (int d = 0; d < num_dirs_ && g.evaluations < options_.max_evaluations; ++d) {
          const Eigen::Vector3d dir = dirs_.col(d);
          bool kept = false;
          for (int rep = 0; rep <= kRepeats && g.evaluations < options_.max_evaluations; ++rep) {
            const SurfacePoint sp = surface_.nearest(g.points.col(c) + step * dir);
            if ((sp.point - g.points.col(c)).norm() <= 1e-3 * step) break;  // the projection did not move
            trial_p = g.points;
            trial_n = g.normals;
            trial_p.col(c) = sp.point;
            trial_n.col(c) = sp.normal;
            if (!feasible(trial_p, constraints_)) break;
            const GraspQuality q = evaluate(trial_p, trial_n, true);
            ++g.evaluations;
            if (!better(q, g.quality, type_)) break;
            g.points.col(c) = sp.point;
            g.normals.col(c) = sp.normal;
            g.faces[static_cast<std::size_t>(c)] = sp.face;
            g.quality = q;
            ++g.moves;
            kept = true;
          }
          if (kept) {
            moved = true;
            break;  // next contact, from the new grasp
          }
        }
      }
      if (!moved && g.evaluations < options_.max_evaluations) moved = joint_moves(g, step, trial_p, trial_n);
      if (!moved) step *= 0.5;
    }
    g.final_step = step;
    g.improved = g.moves > 0;
    return g;
  }

 private:
  GraspQuality evaluate(const Eigen::Matrix3Xd& P, const Eigen::Matrix3Xd& N, bool near_fc = false) {
    contacts_.positions = P;
    contacts_.normals = N;
    // A small move of a force-closure grasp: the cheap 3-D rejections cannot reject it
    // (the answers are the same either way, quality_hints.hpp).
    const detail::ScopedHints hints(ws_, near_fc, detail::SimplexHint::None);
    evaluate_contacts(contacts_, wrench_, ws_, out_);
    return out_.quality;
  }

  /// Moves of every contact at once, tried when no single-contact move improves (at a kink
  /// of epsilon = min over facets, where one contact alone cannot raise two tied facets):
  /// the joint facet direction (each contact along its first-order gradient, L1), then the
  /// 2 * (2n) directions +-columns of a Householder basis of the 2n tangent coordinates
  /// drawn from the refiner's own seeded stream (orthogonal mesh-adaptive direct search).
  /// Returns true when a move was kept.
  bool joint_moves(RefinedGrasp& g, double step, Eigen::Matrix3Xd& trial_p, Eigen::Matrix3Xd& trial_n) {
    const int n = static_cast<int>(g.points.cols());
    Eigen::Matrix3Xd t1(3, n), t2(3, n);
    for (int c = 0; c < n; ++c) {
      Eigen::Vector3d a, b;
      tangent_basis(g.normals.col(c), a, b);
      t1.col(c) = a;
      t2.col(c) = b;
    }
    const int dim = 2 * n;
    Eigen::MatrixXd D(dim, 2 * dim + 1);
    int count = 0;
    if (options_.facet_direction && wrench_.gws == GwsType::L1 && type_ == GraspType::Power) {
      Eigen::VectorXd d(dim);
      for (int c = 0; c < n; ++c) {
        const Eigen::Vector3d gc = facet_gradient(g, c);
        d[2 * c] = gc.dot(t1.col(c));
        d[2 * c + 1] = gc.dot(t2.col(c));
      }
      if (d.allFinite() && d.norm() > 1e-12) D.col(count++) = d / d.norm();
    }
    Eigen::VectorXd v(dim);
    for (int i = 0; i < dim; ++i) v[i] = gaussian();
    v /= v.norm();
    const Eigen::MatrixXd H = Eigen::MatrixXd::Identity(dim, dim) - 2.0 * v * v.transpose();
    for (int i = 0; i < dim; ++i) {
      D.col(count++) = H.col(i);
      D.col(count++) = -H.col(i);
    }
    for (int k = 0; k < count && g.evaluations < options_.max_evaluations; ++k) {
      bool kept = false;
      for (int rep = 0; rep <= kRepeats && g.evaluations < options_.max_evaluations; ++rep) {
        trial_p = g.points;
        trial_n = g.normals;
        std::array<int, 8> faces{};
        bool stuck = true;
        for (int c = 0; c < n; ++c) {
          const Eigen::Vector3d dir = D(2 * c, k) * t1.col(c) + D(2 * c + 1, k) * t2.col(c);
          if (dir.norm() * step < 1e-3 * step) continue;
          const SurfacePoint sp = surface_.nearest(g.points.col(c) + step * dir);
          trial_p.col(c) = sp.point;
          trial_n.col(c) = sp.normal;
          faces[static_cast<std::size_t>(c)] = sp.face;
          if ((sp.point - g.points.col(c)).norm() > 1e-3 * step * dir.norm()) stuck = false;
        }
        if (stuck || !feasible(trial_p, constraints_)) break;
        const GraspQuality q = evaluate(trial_p, trial_n, true);
        ++g.evaluations;
        if (!better(q, g.quality, type_)) break;
        for (int c = 0; c < n; ++c)
          if (trial_p.col(c) != g.points.col(c)) g.faces[static_cast<std::size_t>(c)] = faces[static_cast<std::size_t>(c)];
        g.points = trial_p;
        g.normals = trial_n;
        g.quality = q;
        ++g.moves;
        kept = true;
      }
      if (kept) return true;
    }
    return false;
  }

  /// A standard normal draw from the refiner's stream (SplitMix64, Box-Muller: the same
  /// numbers on every platform).
  double gaussian() {
    auto next = [this]() {
      std::uint64_t z = (rng_ += 0x9E3779B97F4A7C15ull);
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      z ^= z >> 31;
      return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;  // in (0, 1)
    };
    const double u1 = next(), u2 = next();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

  /// dirs_: the facet direction of contact c (when asked and defined), then the tangent
  /// basis of its normal and the diagonals, both signs.
  void directions(const RefinedGrasp& g, int c) {
    num_dirs_ = 0;
    const Eigen::Vector3d nrm = g.normals.col(c);
    if (options_.facet_direction && wrench_.gws == GwsType::L1) {
      const Eigen::Vector3d d = facet_direction(g, c);
      if (d.allFinite() && d.norm() > 0.5) dirs_.col(num_dirs_++) = d;
    }
    Eigen::Vector3d t1, t2;
    tangent_basis(nrm, t1, t2);
    if (angle_ != 0.0) {
      const double c = std::cos(angle_), sn = std::sin(angle_);
      const Eigen::Vector3d r1 = c * t1 + sn * t2;
      t2 = -sn * t1 + c * t2;
      t1 = r1;
    }
    const double s = std::sqrt(0.5);
    const Eigen::Vector3d base[8] = {t1, -t1, t2, -t2, s * (t1 + t2), -s * (t1 + t2), s * (t1 - t2), -s * (t1 - t2)};
    for (const Eigen::Vector3d& b : base) dirs_.col(num_dirs_++) = b;
  }

  /// Unit tangential direction in which contact c raises the quality at first order
  /// (facet_weights.hpp; the same derivative as the live assistance's suggestions), or zero.
  Eigen::Vector3d facet_direction(const RefinedGrasp& g, int c) {
    const Eigen::Vector3d grad = facet_gradient(g, c);
    const double r = grad.norm();
    if (!(r > 1e-12)) return Eigen::Vector3d::Zero();
    return grad / r;
  }

  /// The first-order gradient of the quality (power: epsilon; precision: minus the measure)
  /// in contact c's position, projected on its tangent plane; zero when not defined.
  Eigen::Vector3d facet_gradient(const RefinedGrasp& g, int c) {
    const int n = static_cast<int>(g.points.cols());
    const int m = wrench_.cone_edges;
    const double rho = wrench_.torque_scale;
    primitive_wrenches(g.points, g.normals, contacts_.mu, Eigen::VectorXd::Constant(n, wrench_.f_max), m,
                       rho, wrench_.center, W_);
    Eigen::Vector3d grad = Eigen::Vector3d::Zero();
    const GraspQuality& q = g.quality;
    if (type_ == GraspType::Power) {
      if (!detail::facet_weights(W_, q.weakest_direction, q.epsilon, 1e-9 * q.precision, active_, weights_))
        return Eigen::Vector3d::Zero();
      const Eigen::Vector3d at = q.weakest_direction.tail<3>();
      for (int j : active_)
        if (j / m == c) grad += weights_[static_cast<std::size_t>(j)] * W_.col(j).head<3>().cross(at) / rho;
    } else {
      Eigen::Index arg = 0;
      const double wmax = std::sqrt(W_.colwise().squaredNorm().maxCoeff(&arg));
      if (!(wmax > 0) || arg / m != c) return Eigen::Vector3d::Zero();
      grad = -W_.col(arg).head<3>().cross(W_.col(arg).tail<3>()) / (rho * wmax);
    }
    const Eigen::Vector3d nrm = g.normals.col(c);
    grad -= grad.dot(nrm) * nrm;
    return grad;
  }

  const SurfaceIndex& surface_;
  const WrenchSpaceOptions& wrench_;
  GraspType type_;
  const GraspConstraints& constraints_;
  const RefineOptions& options_;
  Contacts contacts_;
  GraspWorkspace ws_;
  ContactQuality out_;
  WrenchMatrix W_;
  std::vector<int> active_;
  std::vector<double> weights_;
  Eigen::Matrix<double, 3, 9> dirs_;
  int num_dirs_ = 0;
  double angle_ = 0.0;  // of the single-contact pattern (restarts turn it)
  std::uint64_t rng_ = kSeed;  // the joint directions' stream
};

void check_inputs(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                  const Eigen::Ref<const Eigen::Matrix3Xd>& normals, double mu,
                  const WrenchSpaceOptions& wrench, const GraspConstraints& constraints,
                  const RefineOptions& options) {
  check_options(options, true);
  validate(wrench);
  if (!(std::isfinite(mu) && mu >= 0)) detail::fail("mu", "a finite friction coefficient >= 0", mu);
  if (points.cols() < 1) detail::fail("points", "3 x n with n >= 1", "n = 0");
  detail::check_points_normals(points, normals, "points", "normals");
  if (!constraints.allowed.empty())
    detail::fail("constraints.allowed",
                 "no sample mask (a refined contact is not a sample, so the mask cannot be checked)",
                 std::to_string(constraints.allowed.size()) + " entries");
}

}  // namespace

RefinedGrasp refine_grasp(const SurfaceIndex& surface, const Eigen::Ref<const Eigen::Matrix3Xd>& points,
                          const Eigen::Ref<const Eigen::Matrix3Xd>& normals, double mu,
                          const WrenchSpaceOptions& wrench, GraspType type,
                          const GraspConstraints& constraints, const RefineOptions& options) {
  check_inputs(points, normals, mu, wrench, constraints, options);
  Refiner r(surface, mu, wrench, type, constraints, options);
  return r.run(points, normals);
}

std::vector<RefinedGrasp> refine_grasps(const SurfaceIndex& surface,
                                        const std::vector<Eigen::Matrix3Xd>& starts_points,
                                        const std::vector<Eigen::Matrix3Xd>& starts_normals,
                                        double mu, const WrenchSpaceOptions& wrench, GraspType type,
                                        const GraspConstraints& constraints,
                                        const RefineOptions& options) {
  if (starts_points.size() != starts_normals.size())
    detail::fail("starts_normals", std::to_string(starts_points.size()) + " grasps (as starts_points)",
                 starts_normals.size());
  for (std::size_t i = 0; i < starts_points.size(); ++i)
    check_inputs(starts_points[i], starts_normals[i], mu, wrench, constraints, options);
  const int count = static_cast<int>(starts_points.size());
  std::vector<RefinedGrasp> out(static_cast<std::size_t>(count));
  const int threads = std::max(1, std::min(detail::thread_count(options.threads, "options.threads"), count));
#pragma omp parallel num_threads(threads)
  {
    Refiner r(surface, mu, wrench, type, constraints, options);
#pragma omp for schedule(dynamic, 1)
    for (int i = 0; i < count; ++i)
      out[static_cast<std::size_t>(i)] = r.run(starts_points[static_cast<std::size_t>(i)],
                                                starts_normals[static_cast<std::size_t>(i)]);
  }
  return out;
}

RefineResult refine_result(const SurfaceIndex& surface, const SearchProblem& problem,
                           const SearchResult& result, const RefineOptions& options) {
  check_options(options, false);
  const auto t0 = std::chrono::steady_clock::now();
  RefineResult rr;
  if (!result.found) {
    rr.skipped = true;
    rr.reason = "no grasp found";
    return rr;
  }
  if (!problem.constraints().allowed.empty()) {
    rr.skipped = true;
    rr.reason = "a sample mask constraint cannot be checked off the sample";
    return rr;
  }
  const GraspProblem& gp = problem.grasp_problem();
  RefineOptions o = options;
  if (o.object_size == 0.0) {
    const Eigen::Vector3d lo = gp.points().rowwise().minCoeff(), hi = gp.points().rowwise().maxCoeff();
    o.object_size = (hi - lo).norm();
    if (!(o.object_size > 0)) {
      rr.skipped = true;
      rr.reason = "the sample has no extent";
      return rr;
    }
  }
  std::vector<const GraspRecord*> rows;
  for (const GraspRecord& g : result.ggl) {
    if (static_cast<int>(rows.size()) >= o.grasps) break;
    if (qualifies(g.quality)) rows.push_back(&g);
  }
  if (rows.empty()) rows.push_back(&result.best);
  std::vector<Eigen::Matrix3Xd> P, N;
  for (const GraspRecord* g : rows) {
    const int n = static_cast<int>(g->indices.size());
    Eigen::Matrix3Xd p(3, n), q(3, n);
    for (int i = 0; i < n; ++i) {
      p.col(i) = gp.points().col(g->indices[static_cast<std::size_t>(i)]);
      q.col(i) = gp.normals().col(g->indices[static_cast<std::size_t>(i)]);
    }
    P.push_back(std::move(p));
    N.push_back(std::move(q));
  }
  rr.grasps = refine_grasps(surface, P, N, gp.mu(), gp.options(), problem.type(), problem.constraints(), o);
  GraspQuality best = result.best.quality;
  for (std::size_t i = 0; i < rr.grasps.size(); ++i) {
    rr.evaluations += rr.grasps[i].evaluations;
    if (rr.grasps[i].improved && better(rr.grasps[i].quality, best, problem.type())) {
      best = rr.grasps[i].quality;
      rr.best = rr.grasps[i];
      rr.row = static_cast<int>(i);
      rr.refined = true;
    }
  }
  rr.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rr;
}

}  // namespace grasp_tool
