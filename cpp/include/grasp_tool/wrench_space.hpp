#pragma once
/// @file wrench_space.hpp
/// Contacts, linearised friction cones, primitive wrenches and the grasp wrench space (GWS)
/// of docs/conventions.md, and the const problem description a grasp search shares between
/// threads (GraspProblem, the pinocchio "Model").
///
/// Conventions (binding, docs/conventions.md):
/// - SI units: positions in metres, forces in newtons; torques are divided by the torque
///   scale `rho` (metres), so every wrench coordinate is in newtons.
/// - Normals are **inward** unit normals (pointing into the object).
/// - Tangent basis: `e` = the coordinate axis with the smallest `|n . e|` (ties: the lowest
///   index), `t1 = normalize(e - (e.n) n)`, `t2 = n x t1`.
/// - Cone edge j of contact i (j = 0..m-1, theta_j = 2 pi j / m):
///   `f_ij = F_i (n_i + mu (cos theta_j t1 + sin theta_j t2))`.
/// - Primitive wrench: `w_ij = [ f_ij ; (p_i - c) x f_ij / rho ]`, stored as column `i*m + j`.
/// - GWS L1 (default): `conv{w_ij}` (the sum of the normal forces is at most f_max).
/// - GWS L-infinity (Ferrari and Canny; GraspIt!'s LInfGWS): each contact's normal force is
///   between 0 and f_max on its own, so W = the Minkowski sum over contacts of
///   `conv({0} U {w_i1..w_im})`, the hull of the (m + 1)^n sums in which each contact adds
///   nothing or one of its edge wrenches. Its support function is
///   `h(u) = sum_i max(0, max_j u . w_ij)`. W_L1 is inside W_Linf, which is inside n W_L1
///   (when the origin is in W_L1), and force closure is the same for both.

#include "grasp_tool/export.hpp"

#include <Eigen/Core>

#include <optional>
#include <vector>

namespace grasp_tool {

/// 6 x N matrix of wrenches, one per column: [force (N); torque / rho (N)].
using WrenchMatrix = Eigen::Matrix<double, 6, Eigen::Dynamic>;
/// A single wrench [force; torque / rho], newtons.
using Wrench = Eigen::Matrix<double, 6, 1>;

/// Which grasp wrench space.
enum class GwsType {
  L1,         ///< convex hull of the union of primitive wrenches (the paper's, default)
  /// Minkowski sum over contacts of conv({0} U {w_i1..w_im}) ((m + 1)^n points; see above)
  LInfinity,
};

/// Parameters shared by every evaluation of a problem or of explicit contacts.
struct WrenchSpaceOptions {
  /// Number m of friction cone edges, m >= 3.
  int cone_edges = 8;
  /// Normal force F_i used when planning (N), > 0.
  double f_max = 1.0;
  /// Torque scale rho (m), > 0. The default of docs/conventions.md is the object radius
  /// max_k |v_k - c| over mesh vertices (see object_radius()); it has no sensible
  /// object-independent default, so 0 here means "not set" and is rejected.
  double torque_scale = 0.0;
  /// Torque reference point c (object frame, m), normally the centre of mass.
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  /// Which GWS.
  GwsType gws = GwsType::L1;
  /// Condition 2: when true, the grasp must also resist `external_wrench` (a load on the
  /// object, [N; N m / rho], e.g. gravity_wrench()): `-external_wrench` strictly inside W.
  bool has_external_wrench = false;
  Wrench external_wrench = Wrench::Zero();
  /// The GWS condition 2 is judged on; empty: `gws`. L1 bounds the sum of the normal forces
  /// by f_max (all fingers together hold the load with one f_max); L-infinity bounds each
  /// contact's normal force by f_max (every finger can push with f_max), the physical
  /// answer to "can these fingers hold this weight".
  std::optional<GwsType> load_gws;
  /// Tolerance of the force-closure tests, relative to the wrench scale
  /// (the largest primitive wrench norm): a facet counts only when `b > tol * scale`.
  double relative_tolerance = 1e-9;
  /// Compute the 6-volume of W when a hull is built (costs a little; 0 otherwise).
  bool compute_volume = false;
};

/// Checks the options; throws std::invalid_argument naming the field, expected and got.
GRASP_TOOL_API void validate(const WrenchSpaceOptions& options);

/// Tangent basis of an inward unit normal (docs/conventions.md).
/// @param n   unit normal (3), not checked here.
/// @param t1  output, unit, orthogonal to n.
/// @param t2  output, n x t1.
GRASP_TOOL_API void tangent_basis(const Eigen::Vector3d& n, Eigen::Vector3d& t1,
                                  Eigen::Vector3d& t2);

/// Edges of the linearised friction cone for a unit normal force.
/// @param normal  inward unit normal (3).
/// @param mu      friction coefficient >= 0.
/// @param m       number of edges >= 3.
/// @return 3 x m matrix, column j = n + mu (cos theta_j t1 + sin theta_j t2) (N per N).
GRASP_TOOL_API Eigen::Matrix3Xd friction_cone_edges(const Eigen::Vector3d& normal, double mu,
                                                    int m);

/// Primitive wrenches of explicit contacts (L1 point set).
/// @param positions      3 x n contact positions (m, object frame).
/// @param normals        3 x n inward unit normals.
/// @param mu             friction coefficients, size 1 (shared) or n.
/// @param normal_forces  F_i (N), size n.
/// @param cone_edges     m >= 3.
/// @param torque_scale   rho > 0 (m).
/// @param center         torque reference c (m).
/// @param out            6 x (n m) output, column i*m + j = w_ij.
/// @throws std::invalid_argument on wrong sizes, non-unit normals, mu < 0, NaN.
GRASP_TOOL_API void primitive_wrenches(const Eigen::Ref<const Eigen::Matrix3Xd>& positions,
                                       const Eigen::Ref<const Eigen::Matrix3Xd>& normals,
                                       const Eigen::Ref<const Eigen::VectorXd>& mu,
                                       const Eigen::Ref<const Eigen::VectorXd>& normal_forces,
                                       int cone_edges, double torque_scale,
                                       const Eigen::Vector3d& center, WrenchMatrix& out);

/// L-infinity GWS point set: all sums `sum_i s_i` with s_i = 0 or one of w_i0..w_i(m-1).
/// Only the full-hull path needs them (the fast path uses the support function).
/// @param primitive  6 x (n m) primitive wrenches (column i*m + j).
/// @param n          number of contacts (n >= 1, (m + 1)^n <= 2^20).
/// @param out        6 x (m + 1)^n output: column sum_i k_i (m + 1)^i (contact 0 varies
///                   fastest), where k_i = 0 means contact i adds nothing and k_i = j + 1
///                   that it adds w_ij; column 0 is the origin.
GRASP_TOOL_API void minkowski_sum_wrenches(const Eigen::Ref<const WrenchMatrix>& primitive, int n,
                                           WrenchMatrix& out);

/// Object radius max_k |v_k - c|, the default torque scale (docs/conventions.md).
/// @param vertices  3 x V mesh vertices (m).
/// @param center    c (m).
GRASP_TOOL_API double object_radius(const Eigen::Ref<const Eigen::Matrix3Xd>& vertices,
                                    const Eigen::Vector3d& center);

/// External wrench of gravity acting at `point` (normally the centre of mass):
/// `[m g ; (point - c) x m g / rho]`.
/// @param mass          kg, >= 0.
/// @param gravity       acceleration vector (m/s^2), e.g. (0, 0, -9.81).
/// @param point         where it acts (m, object frame).
/// @param center        torque reference c (m).
/// @param torque_scale  rho > 0 (m).
GRASP_TOOL_API Wrench gravity_wrench(double mass, const Eigen::Vector3d& gravity,
                                     const Eigen::Vector3d& point, const Eigen::Vector3d& center,
                                     double torque_scale);

/// Explicit contacts, e.g. the live operator's fingertips.
struct Contacts {
  /// 3 x n contact positions (m, object frame).
  Eigen::Matrix3Xd positions;
  /// 3 x n inward unit normals.
  Eigen::Matrix3Xd normals;
  /// Friction coefficients, size 1 (shared) or n.
  Eigen::VectorXd mu;
  /// Optional measured scalar normal forces (N), size n; empty: f_max for every contact.
  Eigen::VectorXd normal_forces;
  /// Optional measured 3-D contact forces (N, object frame, applied by the finger on the
  /// object), 3 x n; empty when not measured. The GWS then uses F_i = f_i . n_i, and a
  /// force outside its friction cone (|f_t| > mu f_n) or pulling (f_n <= 0) is flagged as
  /// slipping. Contacts with f_n <= 0 apply nothing and are left out of the GWS.
  /// Give at most one of normal_forces and force_vectors.
  Eigen::Matrix3Xd force_vectors;
};

/// The const description of a grasp search: a surface sample and the wrench-space
/// parameters. Built once (precomputes the m primitive wrenches of every sample point for
/// F = f_max), then shared read-only between threads; each thread has its own
/// GraspWorkspace (quality.hpp).
class GRASP_TOOL_API GraspProblem {
 public:
  /// @param points   3 x K surface sample points (m, object frame), K >= 1.
  /// @param normals  3 x K inward unit normals (|n| within 1e-6 of 1).
  /// @param mu       friction coefficient >= 0 (same for every point).
  /// @param options  cone edges, f_max, torque scale (required), centre, GWS type,
  ///                 external wrench, tolerance.
  /// @throws std::invalid_argument naming the argument, the expected and the received value.
  GraspProblem(const Eigen::Ref<const Eigen::Matrix3Xd>& points,
               const Eigen::Ref<const Eigen::Matrix3Xd>& normals, double mu,
               const WrenchSpaceOptions& options);

  int num_samples() const { return static_cast<int>(points_.cols()); }
  int cone_edges() const { return options_.cone_edges; }
  double mu() const { return mu_; }
  const WrenchSpaceOptions& options() const { return options_; }
  const Eigen::Matrix3Xd& points() const { return points_; }
  const Eigen::Matrix3Xd& normals() const { return normals_; }
  /// 6 x (K m): column k*m + j is the primitive wrench j of sample k at F = f_max.
  const WrenchMatrix& sample_wrenches() const { return sample_wrenches_; }

 private:
  Eigen::Matrix3Xd points_;
  Eigen::Matrix3Xd normals_;
  double mu_;
  WrenchSpaceOptions options_;
  WrenchMatrix sample_wrenches_;
};

}  // namespace grasp_tool
