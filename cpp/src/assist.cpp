// The live-assistance session (assist.hpp, docs/assist.md). Per frame: validate, bring the
// fingertips into the object frame, project them onto the mesh, assign fingers to target
// contacts (Hungarian), score placement (every force f_max) and measured forces with
// evaluate_contacts, then derive per-finger directions from the placement's weakest facet
// (checked by re-evaluation) and force changes from the measured one. Buffers are kept per
// number of fingers in contact, so a frame reuses what the last frame with that count sized.
#include "grasp_tool/assist.hpp"

#include "check.hpp"
#include "facet_weights.hpp"
#include "quality_hints.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>

namespace grasp_tool {

struct AssistSession::Buffers {
  Contacts placement, measured, measured_vectors, trial;
  ContactQuality placement_q, measured_q, trial_q;
  GraspWorkspace ws;
};

namespace {

constexpr std::size_t kMessageCapacity = 512;
constexpr double kMinRateShare = 0.05;

bool is_power(const AssistOptions& o) { return o.grasp == QualityType::Power; }

double quality_of(const GraspQuality& q, QualityType type) {
  return type == QualityType::Power ? q.epsilon : q.precision;
}

/// Improvement from `before` to `after` (positive = better) for the session's measure;
/// -inf when `after` loses force closure.
double improvement(const GraspQuality& before, const GraspQuality& after, QualityType type) {
  if (!after.force_closure) return -std::numeric_limits<double>::infinity();
  return type == QualityType::Power ? after.epsilon - before.epsilon : before.precision - after.precision;
}

void size_contacts(Contacts& c, int k) {
  c.positions.setZero(3, k);
  c.normals.setZero(3, k);
  c.mu.resize(1);
}

Eigen::Matrix3d rotation(const AssistPose& p) {
  const Eigen::Vector4d q = p.quaternion.normalized();
  return Eigen::Quaterniond(q[3], q[0], q[1], q[2]).toRotationMatrix();
}

}  // namespace

AssistSession::~AssistSession() = default;
AssistSession::AssistSession(AssistSession&&) noexcept = default;
AssistSession& AssistSession::operator=(AssistSession&&) noexcept = default;

AssistSession::AssistSession(const Mesh& mesh, const Eigen::Ref<const Eigen::Matrix3Xd>& target,
                             const AssistOptions& options)
    : options_(options), index_(mesh) {
  const AssistOptions& o = options_;
  if (!(std::isfinite(o.mu) && o.mu >= 0)) detail::fail("mu", "a finite value >= 0", o.mu);
  if (!(std::isfinite(o.contact_tolerance) && o.contact_tolerance > 0))
    detail::fail("contact_tolerance", "a finite distance > 0 (m)", o.contact_tolerance);
  if (!(std::isfinite(o.step) && o.step > 0)) detail::fail("step", "a finite distance > 0 (m)", o.step);
  if (o.step_halvings < 0 || o.step_halvings > 10) detail::fail("step_halvings", "0 .. 10", o.step_halvings);
  if (!o.frame_origin.allFinite()) detail::fail("frame_origin", "finite coordinates", "NaN or Inf");
  const int nt = static_cast<int>(target.cols());
  if (nt < 1 || nt > kMaxFingers)
    detail::fail("target", "1 .. " + std::to_string(kMaxFingers) + " contacts", nt);
  if (!target.allFinite()) detail::fail("target", "finite coordinates", "NaN or Inf");
  fingers_ = o.fingers == 0 ? nt : o.fingers;
  if (fingers_ < 1 || fingers_ > kMaxFingers)
    detail::fail("fingers", "0 (the target's count) or 1 .. " + std::to_string(kMaxFingers), o.fingers);

  wrench_options_.cone_edges = o.cone_edges;
  wrench_options_.f_max = o.f_max;
  wrench_options_.torque_scale = o.torque_scale == 0.0 ? object_radius(mesh.V, Eigen::Vector3d::Zero()) : o.torque_scale;
  wrench_options_.has_external_wrench = o.has_external_wrench;
  wrench_options_.external_wrench = o.external_wrench;
  validate(wrench_options_);
  options_.torque_scale = wrench_options_.torque_scale;

  // The target: projected onto the mesh (normals) and scored once.
  target_points_.resize(3, nt);
  target_normals_.resize(3, nt);
  for (int j = 0; j < nt; ++j) {
    const SurfacePoint sp = index_.nearest(target.col(j));
    if (sp.distance > o.contact_tolerance) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "a point within contact_tolerance %g m of the mesh", o.contact_tolerance);
      detail::fail("target contact " + std::to_string(j), buf, std::to_string(sp.distance) + " m away");
    }
    target_points_.col(j) = sp.point;
    target_normals_.col(j) = sp.normal;
  }
  {
    Contacts c;
    c.positions = target_points_;
    c.normals = target_normals_;
    c.mu = Eigen::VectorXd::Constant(1, o.mu);
    GraspWorkspace ws;
    target_eval_ = evaluate_contacts(c, wrench_options_, ws).quality;
  }
  if (!target_eval_.force_closure)
    detail::fail("target", "a force-closure grasp (the reference of the value function) with mu " +
                               std::to_string(o.mu), "a grasp that is not force closure");
  if (!target_eval_.external_ok)
    detail::fail("target", "a grasp that resists the external load", "one that does not (condition 2)");
  target_quality_ = quality_of(target_eval_, o.grasp);

  // Every buffer a frame needs, sized now; one set per number of fingers in contact.
  const int m = o.cone_edges;
  buffers_.resize(static_cast<std::size_t>(fingers_) + 1);
  for (int k = 1; k <= fingers_; ++k) {
    Buffers& b = buffers_[static_cast<std::size_t>(k)];
    for (Contacts* c : {&b.placement, &b.measured, &b.measured_vectors, &b.trial}) {
      size_contacts(*c, k);
      c->mu[0] = o.mu;
      for (int i = 0; i < k; ++i) {  // warm-up on target contacts (repeated if needed)
        c->positions.col(i) = target_points_.col(i % nt);
        c->normals.col(i) = target_normals_.col(i % nt);
      }
    }
    b.measured.normal_forces.setConstant(k, o.f_max);
    b.measured_vectors.force_vectors = b.measured_vectors.normals * o.f_max;
    evaluate_contacts(b.placement, wrench_options_, b.ws, b.placement_q);
    evaluate_contacts(b.measured, wrench_options_, b.ws, b.measured_q);
    evaluate_contacts(b.measured_vectors, wrench_options_, b.ws, b.measured_q);
    evaluate_contacts(b.trial, wrench_options_, b.ws, b.trial_q);
  }
  cost_.resize(fingers_, nt);
  assignment_.resize(fingers_);
  local_points_.resize(3, fingers_);
  local_forces_.resize(3, fingers_);
  contact_fingers_.reserve(static_cast<std::size_t>(fingers_));
  pushing_.reserve(static_cast<std::size_t>(fingers_));
  active_.reserve(static_cast<std::size_t>(fingers_ * m));
  weights_.reserve(static_cast<std::size_t>(fingers_ * m));
  gradient_.resize(3, fingers_);
  force_weight_.resize(fingers_);

  AssistFrame& f = frame_;
  f.error.reserve(kMessageCapacity);
  f.reason.reserve(kMessageCapacity);
  f.fingers = fingers_;
  f.in_contact.assign(static_cast<std::size_t>(fingers_), 0);
  f.slipping.assign(static_cast<std::size_t>(fingers_), 0);
  f.distance.setZero(fingers_);
  f.points.setZero(3, fingers_);
  f.normals.setZero(3, fingers_);
  f.normal_forces.setZero(fingers_);
  f.suggestions.assign(static_cast<std::size_t>(fingers_), FingerSuggestion{});
  f.target_quality = target_quality_;
}

void AssistSession::set_pose(const AssistPose* pose) {
  if (pose == nullptr) {
    has_pose_ = false;
    return;
  }
  if (!pose->position.allFinite()) detail::fail("pose position", "finite coordinates (m)", "NaN or Inf");
  const double qn = pose->quaternion.norm();
  if (!(std::isfinite(qn) && qn > 1e-12))
    detail::fail("pose quaternion", "a finite non-zero quaternion (x, y, z, w)", qn);
  pose_ = *pose;
  has_pose_ = true;
}

const AssistFrame& AssistSession::reject_frame(const char* error, double t) {
  frame_.t = t;
  frame_.error.clear();
  frame_.error.append(error == nullptr || !*error ? "rejected" : error);
  reject();
  return frame_;
}

void AssistSession::reject() {
  AssistFrame& f = frame_;
  f.reason.clear();
  f.contacts = 0;
  f.force_closure = f.external_ok = f.placement_force_closure = f.placement_external_ok = false;
  f.epsilon = f.precision = f.quality = f.value = 0.0;
  f.placement_epsilon = f.placement_precision = f.placement_quality = f.placement_value = 0.0;
  f.weakest_direction.setZero();
  f.placement_weakest_direction.setZero();
  std::fill(f.in_contact.begin(), f.in_contact.end(), 0);
  std::fill(f.slipping.begin(), f.slipping.end(), 0);
  f.distance.setZero();
  f.points.setZero();
  f.normals.setZero();
  f.normal_forces.setZero();
  std::fill(f.suggestions.begin(), f.suggestions.end(), FingerSuggestion{});
}

const AssistFrame& AssistSession::update(const Eigen::Ref<const Eigen::MatrixXd>& points,
                                         const Eigen::Ref<const Eigen::MatrixXd>& forces,
                                         const AssistPose* pose, double t) {
  AssistFrame& f = frame_;
  f.t = t;
  f.error.clear();
  char msg[kMessageCapacity];
  msg[0] = '\0';
  // Input checks: the messages use the fingers x 3 layout of the Python and JSON interfaces.
  const long n = static_cast<long>(points.cols());
  if (points.rows() != 3 || n != fingers_) {
    std::snprintf(msg, sizeof msg, "points: expected %d x 3 (fingers x xyz, m), got %ld x %ld",
                  fingers_, n, static_cast<long>(points.rows()));
  } else if (!(forces.cols() == n && (forces.rows() == 1 || forces.rows() == 3))) {
    std::snprintf(msg, sizeof msg, "forces: expected %d normal forces or %d x 3 force vectors (N), got %ld x %ld",
                  fingers_, fingers_, static_cast<long>(forces.cols()), static_cast<long>(forces.rows()));
  } else if (pose != nullptr && !(pose->position.allFinite() && pose->quaternion.allFinite() &&
                                  pose->quaternion.norm() > 1e-12)) {
    std::snprintf(msg, sizeof msg, "pose: expected a finite position and a finite non-zero quaternion (x, y, z, w)");
  } else {
    for (long i = 0; i < n && !msg[0]; ++i) {
      if (!points.col(i).allFinite())
        std::snprintf(msg, sizeof msg, "points: expected finite coordinates, got a NaN or Inf at finger %ld", i);
      else if (!forces.col(i).allFinite())
        std::snprintf(msg, sizeof msg, "forces: expected finite values, got a NaN or Inf at finger %ld", i);
      else if (forces.rows() == 1 && forces(0, i) < 0)
        std::snprintf(msg, sizeof msg, "forces: expected normal forces >= 0 (N), got %g at finger %ld", forces(0, i), i);
    }
  }
  if (msg[0]) {
    f.error = msg;
    reject();
    return f;
  }
  try {
    const AssistPose* p = pose != nullptr ? pose : (has_pose_ ? &pose_ : nullptr);
    const bool vectors = forces.rows() == 3;
    if (p != nullptr) {
      // world = R (object + frame_origin) + t  =>  object = R^T (world - t) - frame_origin.
      const Eigen::Matrix3d R = rotation(*p);
      for (int i = 0; i < fingers_; ++i) {
        local_points_.col(i) = R.transpose() * (points.col(i) - p->position) - options_.frame_origin;
        if (vectors) local_forces_.col(i) = R.transpose() * forces.col(i);
      }
    } else {
      local_points_ = points;
      if (vectors) local_forces_ = forces;
    }
    score(forces, vectors);
  } catch (const std::exception& e) {  // not expected: inputs are checked above
    std::snprintf(msg, sizeof msg, "internal error: %s", e.what());
    f.error = msg;
    reject();
  }
  return f;
}

void AssistSession::score(const Eigen::Ref<const Eigen::MatrixXd>& forces, bool vectors) {
  AssistFrame& f = frame_;
  const AssistOptions& o = options_;
  const int nt = static_cast<int>(target_points_.cols());
  // Projection onto the mesh.
  contact_fingers_.clear();
  for (int i = 0; i < fingers_; ++i) {
    const SurfacePoint sp = index_.nearest(local_points_.col(i));
    f.points.col(i) = sp.point;
    f.normals.col(i) = sp.normal;
    f.distance[i] = sp.distance;
    const bool touching = sp.distance <= o.contact_tolerance;
    f.in_contact[static_cast<std::size_t>(i)] = touching;
    f.slipping[static_cast<std::size_t>(i)] = 0;
    f.normal_forces[i] = 0.0;
    if (touching) contact_fingers_.push_back(i);
  }
  const int k = static_cast<int>(contact_fingers_.size());
  f.contacts = k;

  // Fingers to target contacts, minimising the summed distance.
  for (int i = 0; i < fingers_; ++i)
    for (int j = 0; j < nt; ++j) cost_(i, j) = (f.points.col(i) - target_points_.col(j)).norm();
  min_cost_assignment(cost_, assignment_);
  for (int i = 0; i < fingers_; ++i) {
    FingerSuggestion& s = f.suggestions[static_cast<std::size_t>(i)];
    s = FingerSuggestion{};
    s.target_index = assignment_[i];
    if (s.target_index < 0) continue;
    s.displacement = target_points_.col(s.target_index) - f.points.col(i);
    const Eigen::Vector3d nrm = f.normals.col(i);
    const Eigen::Vector3d tangential = s.displacement - s.displacement.dot(nrm) * nrm;
    const double tl = tangential.norm();
    if (tl > 1e-12) s.surface_displacement = tangential * (s.displacement.norm() / tl);
  }

  // Placement: every finger in contact at f_max.
  GraspQuality placement, measured;
  if (k >= 1) {
    Buffers& b = buffers_[static_cast<std::size_t>(k)];
    for (int c = 0; c < k; ++c) {
      b.placement.positions.col(c) = f.points.col(contact_fingers_[static_cast<std::size_t>(c)]);
      b.placement.normals.col(c) = f.normals.col(contact_fingers_[static_cast<std::size_t>(c)]);
    }
    {
      const detail::ScopedHints hints(b.ws, false, detail::SimplexHint::Remember);  // for the trials and measured
      evaluate_contacts(b.placement, wrench_options_, b.ws, b.placement_q);
    }
    placement = b.placement_q.quality;
    suggest_directions(k);  // uses b.ws's wrenches before anything else overwrites them
  }
  // Measured forces: the fingers in contact that push.
  pushing_.clear();
  for (int i : contact_fingers_) {
    double fn = 0.0;
    if (vectors) {
      fn = local_forces_.col(i).dot(f.normals.col(i));
      if (!(fn > 0)) f.slipping[static_cast<std::size_t>(i)] = 1;  // pulling or nothing
    } else {
      fn = forces(0, i);
    }
    f.normal_forces[i] = std::max(fn, 0.0);
    if (fn > 0) pushing_.push_back(i);
  }
  const int kp = static_cast<int>(pushing_.size());
  if (kp >= 1) {
    Buffers& b = buffers_[static_cast<std::size_t>(kp)];
    Contacts& c = vectors ? b.measured_vectors : b.measured;
    for (int q = 0; q < kp; ++q) {
      const int i = pushing_[static_cast<std::size_t>(q)];
      c.positions.col(q) = f.points.col(i);
      c.normals.col(q) = f.normals.col(i);
      if (vectors)
        c.force_vectors.col(q) = local_forces_.col(i);
      else
        c.normal_forces[q] = forces(0, i);
    }
    // The placement's contacts with other positive forces: the same force closure, so the
    // cheap rejection tests could not reject.
    {
      const bool same = kp == k && placement.force_closure;
      const detail::ScopedHints hints(b.ws, same, same ? detail::SimplexHint::Reuse : detail::SimplexHint::None);
      evaluate_contacts(c, wrench_options_, b.ws, b.measured_q);
    }
    measured = b.measured_q.quality;
    for (int q = 0; q < kp; ++q)
      if (b.measured_q.slipping[static_cast<std::size_t>(q)]) f.slipping[static_cast<std::size_t>(pushing_[static_cast<std::size_t>(q)])] = 1;
  }

  if (k == 0) placement.external_ok = !o.has_external_wrench;
  if (kp == 0) measured.external_ok = !o.has_external_wrench;
  f.force_closure = measured.force_closure;
  f.external_ok = measured.external_ok;
  f.epsilon = measured.epsilon;
  f.precision = measured.precision;
  f.quality = quality_of(measured, o.grasp);
  f.weakest_direction = measured.weakest_direction;
  f.value = f.force_closure && f.external_ok ? value_function(f.quality, target_quality_, o.grasp) : 0.0;
  f.placement_force_closure = placement.force_closure;
  f.placement_external_ok = placement.external_ok;
  f.placement_epsilon = placement.epsilon;
  f.placement_precision = placement.precision;
  f.placement_quality = quality_of(placement, o.grasp);
  f.placement_weakest_direction = placement.weakest_direction;
  f.placement_value = f.placement_force_closure && f.placement_external_ok ? value_function(f.placement_quality, target_quality_, o.grasp) : 0.0;

  suggest_forces(kp);

  char msg[kMessageCapacity];
  msg[0] = '\0';
  if (k < min_contacts())
    std::snprintf(msg, sizeof msg, "%d finger%s in contact, force closure needs at least %d", k,
                  k == 1 ? "" : "s", min_contacts());
  else if (!placement.force_closure)
    std::snprintf(msg, sizeof msg, "the %d contact positions do not give force closure, even at f_max", k);
  else if (!measured.force_closure)
    std::snprintf(msg, sizeof msg, "the measured forces do not give force closure (%d of %d fingers in contact push); "
                  "the placement does", kp, k);
  else if (!f.external_ok)
    std::snprintf(msg, sizeof msg, "the grasp does not resist the external load (condition 2)");
  f.reason = msg;
}

void AssistSession::suggest_directions(int k) {
  AssistFrame& f = frame_;
  const AssistOptions& o = options_;
  Buffers& b = buffers_[static_cast<std::size_t>(k)];
  const GraspQuality q = b.placement_q.quality;
  if (!q.force_closure) return;
  const int m = o.cone_edges;
  const double rho = wrench_options_.torque_scale;
  const WrenchMatrix& W = b.ws.wrenches();  // 6 x (k m), contact c in columns c m .. c m + m - 1
  gradient_.leftCols(k).setZero();
  if (is_power(o)) {
    if (!detail::facet_weights(W, q.weakest_direction, q.epsilon, 1e-9 * q.precision, active_, weights_)) return;
    const Eigen::Vector3d at = q.weakest_direction.tail<3>();
    // d(a.w_j)/dp = f_j x a_t / rho on a flat face (the normal, hence f_j, does not change).
    for (int j : active_)
      gradient_.col(j / m) += weights_[static_cast<std::size_t>(j)] * W.col(j).head<3>().cross(at) / rho;
  } else {
    // Precision = max_j |w_j|: only the contact owning the largest wrench moves it, and
    // d|w|/dp = f x w_t / (rho |w|); lower is better.
    Eigen::Index arg = 0;
    const double wmax = std::sqrt(W.colwise().squaredNorm().maxCoeff(&arg));
    if (!(wmax > 0)) return;
    gradient_.col(arg / m) = -W.col(arg).head<3>().cross(W.col(arg).tail<3>()) / (rho * wmax);
  }
  // Tangential parts; fingers whose first-order rate is below kMinRateShare of the best
  // finger's are left where they are (no useful advice, and each check costs an evaluation).
  double best_rate = 0.0;
  for (int c = 0; c < k; ++c) {
    const Eigen::Vector3d nrm = f.normals.col(contact_fingers_[static_cast<std::size_t>(c)]);
    gradient_.col(c) -= gradient_.col(c).dot(nrm) * nrm;
    best_rate = std::max(best_rate, gradient_.col(c).norm());
  }
  // Then a checked step per finger (the others where they are).
  for (int c = 0; c < k; ++c) {
    const int i = contact_fingers_[static_cast<std::size_t>(c)];
    FingerSuggestion& s = f.suggestions[static_cast<std::size_t>(i)];
    const Eigen::Vector3d g = gradient_.col(c);
    const double rate = g.norm();  // quality gain per metre at first order
    if (!(rate > 1e-12 * q.precision && rate >= kMinRateShare * best_rate)) continue;
    const Eigen::Vector3d dir = g / rate;
    b.trial.positions.leftCols(k) = b.placement.positions;
    b.trial.normals.leftCols(k) = b.placement.normals;
    double step = o.step;
    for (int attempt = 0; attempt <= o.step_halvings; ++attempt, step *= 0.5) {
      const SurfacePoint sp = index_.nearest(f.points.col(i) + step * dir);
      b.trial.positions.col(c) = sp.point;
      b.trial.normals.col(c) = sp.normal;
      {
        // A small move of a force-closure grasp.
        const detail::ScopedHints hints(b.ws, true, detail::SimplexHint::Reuse);
        evaluate_contacts(b.trial, wrench_options_, b.ws, b.trial_q);
      }
      const double gain = improvement(q, b.trial_q.quality, o.grasp);
      if (gain > 0) {
        s.direction = dir;
        s.step = step;
        s.predicted_gain = rate * step;
        s.checked_gain = gain;
        break;
      }
    }
  }
}

void AssistSession::suggest_forces(int kp) {
  AssistFrame& f = frame_;
  const AssistOptions& o = options_;
  const double f_max = o.f_max;
  // Fingers on the measured facet gain d eps / dF_i = eps Lambda_i / F_i (epsilon is
  // positively homogeneous in each contact's force; Lambda_i: its share of the foot point).
  force_weight_.setZero();
  if (kp >= 1 && f.force_closure) {
    Buffers& b = buffers_[static_cast<std::size_t>(kp)];
    const GraspQuality& q = b.measured_q.quality;
    const int m = o.cone_edges;
    if (detail::facet_weights(b.ws.wrenches(), q.weakest_direction, q.epsilon, 1e-9 * q.precision, active_, weights_))
      for (int j : active_) force_weight_[j / m] += weights_[static_cast<std::size_t>(j)];
  }
  std::vector<double>::size_type q = 0;
  for (int i : contact_fingers_) {
    FingerSuggestion& s = f.suggestions[static_cast<std::size_t>(i)];
    const double F = f.normal_forces[i];
    const bool pushing = q < pushing_.size() && pushing_[q] == i;
    const double lambda = pushing ? force_weight_[static_cast<Eigen::Index>(q)] : 0.0;
    if (pushing) ++q;
    const bool helps = f.force_closure ? (lambda > 1e-9 || !pushing) : f.placement_force_closure;
    if (helps && F < f_max) {
      s.force_change = f_max - F;
      if (f.force_closure && pushing) s.force_gain = f.epsilon * lambda / F * s.force_change;
    }
    if (f.slipping[static_cast<std::size_t>(i)] && o.mu > 0) {
      // The normal force that brings the measured force back into its (circular) cone.
      const Eigen::Vector3d v = local_forces_.col(i), nrm = f.normals.col(i);
      const double fn = v.dot(nrm), ft = (v - fn * nrm).norm();
      s.force_change = std::max(s.force_change, ft / o.mu - fn);
    }
  }
}

}  // namespace grasp_tool
