#pragma once
/// @file assist.hpp
/// Live assistance of a tele-operated gripper (docs/assist.md): an AssistSession is built
/// once from the object's mesh and a target grasp; each update() takes the tracked
/// fingertips and the measured contact forces and scores the live grasp against the target
/// with the offline search's wrench space (quality.hpp), twice: with the measured forces
/// and with every force at f_max (placement only). It suggests, per finger, the target
/// contact under the optimal finger-to-target assignment, the displacement towards it, a
/// local improvement direction on the surface (from the weakest facet, checked by
/// re-evaluation) and the normal-force change that helps most.
///
/// Frames: everything reported is in the object frame (origin at the centre of mass, axes of
/// the mesh file, metres, inward normals). Input may be given in a world frame with the
/// pose of the mesh file's frame (see AssistPose). update() never throws: a bad frame gives
/// a result whose `error` names the problem, and the session goes on. After warm-up (a few
/// frames of each finger count in contact) update() allocates nothing.

#include "grasp_tool/assignment.hpp"
#include "grasp_tool/mesh.hpp"
#include "grasp_tool/quality.hpp"
#include "grasp_tool/surface_index.hpp"
#include "grasp_tool/wrench_space.hpp"

#include <Eigen/Core>

#include <limits>
#include <string>
#include <vector>

namespace grasp_tool {

/// Largest number of fingers a session accepts.
constexpr int kMaxFingers = kMaxAssignment;

/// Parameters of a session (the target's parameters: use those it was planned with).
struct AssistOptions {
  QualityType grasp = QualityType::Power;  ///< which quality the value and directions use
  double mu = 0.5;                ///< friction coefficient >= 0
  int cone_edges = 8;             ///< m >= 3
  double f_max = 1.0;             ///< planning normal force per contact (N), > 0
  double torque_scale = 0.0;      ///< rho (m), > 0; 0: the object radius
  /// Condition 2: the load the grasp must resist, [N; N m / rho] (e.g. gravity_wrench()).
  bool has_external_wrench = false;
  Wrench external_wrench = Wrench::Zero();
  /// A fingertip farther than this from the mesh is not in contact (m), > 0.
  double contact_tolerance = 0.003;
  /// Length of the step along the improvement direction that is checked by re-evaluation
  /// (m), > 0. Only fingers whose first-order gain rate is at least 5% of the best finger's
  /// are checked (one evaluation each, per attempt).
  double step = 0.002;
  /// How often a step that does not improve the quality is halved and re-checked (0..10).
  int step_halvings = 0;
  /// Number of fingers every frame carries, 1..kMaxFingers; 0: the target's contact count.
  int fingers = 0;
  /// Where the object frame's origin lies in the mesh file's frame (GraspObject::frame_origin):
  /// a pose refers to the file frame, world = R (object point + frame_origin) + t.
  Eigen::Vector3d frame_origin = Eigen::Vector3d::Zero();
};

/// Pose of the mesh file's frame in the world: world = R(quaternion) file_point + position.
struct AssistPose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< m
  /// Unit quaternion (x, y, z, w), scalar last (ROS, scipy); normalised on use.
  Eigen::Vector4d quaternion = Eigen::Vector4d(0, 0, 0, 1);
};

/// Suggestion for one finger (object frame).
struct FingerSuggestion {
  /// Target contact of this finger under the assignment minimising the summed distance;
  /// -1 when there are more fingers than target contacts and this one has none.
  int target_index = -1;
  /// target contact - this finger's nearest surface point (m); zero without a target.
  Eigen::Vector3d displacement = Eigen::Vector3d::Zero();
  /// The displacement's direction projected on the tangent plane at the finger's surface
  /// point, scaled to the displacement's length: which way to slide along the surface (m).
  Eigen::Vector3d surface_displacement = Eigen::Vector3d::Zero();
  /// Unit tangent direction along which sliding raises the placement quality (power:
  /// epsilon, from the weakest facet; precision: lowers the precision measure); zero when
  /// no direction helps at first order or the re-evaluation rejected every step.
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  double step = 0.0;            ///< length of the checked step along `direction` (m)
  double predicted_gain = 0.0;  ///< first-order quality improvement for that step (N)
  double checked_gain = 0.0;    ///< improvement measured by re-evaluating after the step (N)
  /// Normal force change (N) that helps most: raise to f_max the fingers on the weakest
  /// facet of the measured wrench space (all fingers in contact when the measured forces do
  /// not give force closure but the placement does), plus what brings a slipping force back
  /// into its cone.
  double force_change = 0.0;
  /// First-order epsilon gain of that force change (N); 0 for a slip correction alone.
  double force_gain = 0.0;
};

/// Result of one frame. `error` non-empty: the frame was rejected, every other field is
/// reset (qualities 0, flags false, vectors NaN-free zeros) except `t`.
struct AssistFrame {
  std::string error;    ///< why the frame was rejected (shape, NaN, negative force, pose)
  std::string reason;   ///< why the live grasp is not force closure (empty when it is)
  double t = std::numeric_limits<double>::quiet_NaN();  ///< the frame's timestamp, echoed
  int fingers = 0;      ///< fingers in the frame
  int contacts = 0;     ///< fingers in contact
  // Measured forces.
  bool force_closure = false;  ///< condition 1
  bool external_ok = false;    ///< condition 2 (true when no external load is set)
  double epsilon = 0.0;        ///< power quality (N)
  double precision = 0.0;      ///< precision measure (N)
  double quality = 0.0;        ///< epsilon (power) or precision (precision session)
  /// value_function(quality, target_quality); 0 unless force_closure and external_ok.
  double value = 0.0;
  Wrench weakest_direction = Wrench::Zero();  ///< unit facet normal giving epsilon
  // Every force at f_max (placement only).
  bool placement_force_closure = false;
  bool placement_external_ok = false;
  double placement_epsilon = 0.0;
  double placement_precision = 0.0;
  double placement_quality = 0.0;
  double placement_value = 0.0;
  Wrench placement_weakest_direction = Wrench::Zero();
  double target_quality = 0.0;  ///< the target's quality (f_max), the value's reference
  // Per finger, size `fingers` (columns for 3 x n).
  std::vector<char> in_contact;   ///< distance <= contact_tolerance
  std::vector<char> slipping;     ///< 3-D force outside its cone or pulling (in contact only)
  Eigen::VectorXd distance;       ///< fingertip to mesh (m)
  Eigen::Matrix3Xd points;        ///< nearest surface points (m)
  Eigen::Matrix3Xd normals;       ///< inward unit normals there
  Eigen::VectorXd normal_forces;  ///< measured normal force used (N; 0 when not in contact)
  std::vector<FingerSuggestion> suggestions;
};

/// The target: contact positions (object frame, m) on the object's surface.
/// The session projects them onto the mesh for their normals and scores them itself.
class AssistSession {
 public:
  /// @param mesh     the object's mesh in the object frame (GraspObject::mesh).
  /// @param target   3 x n target contact positions (m), n >= 1, each within
  ///                 contact_tolerance of the mesh.
  /// @param options  see AssistOptions; torque_scale 0 takes the object radius.
  /// @throws std::invalid_argument for bad options, a target off the surface, or a target
  ///         that is not force closure (there would be no value to compare with).
  AssistSession(const Mesh& mesh, const Eigen::Ref<const Eigen::Matrix3Xd>& target,
                const AssistOptions& options = {});
  ~AssistSession();
  AssistSession(AssistSession&&) noexcept;
  AssistSession& operator=(AssistSession&&) noexcept;
  AssistSession(const AssistSession&) = delete;
  AssistSession& operator=(const AssistSession&) = delete;

  /// Scores one frame. Never throws; see AssistFrame::error.
  /// @param points  3 x fingers fingertip positions (m): object frame, or world frame
  ///                when a pose is given here or set with set_pose().
  /// @param forces  1 x fingers normal forces (N, >= 0, pressure sensors) or 3 x fingers
  ///                force vectors applied by the fingers on the object (N, same frame as
  ///                points).
  /// @param pose    the pose of this frame (overrides set_pose()), or nullptr.
  /// @param t       timestamp, echoed (any unit).
  /// @return the session's frame result (reused: valid until the next update()).
  const AssistFrame& update(const Eigen::Ref<const Eigen::MatrixXd>& points,
                            const Eigen::Ref<const Eigen::MatrixXd>& forces,
                            const AssistPose* pose = nullptr,
                            double t = std::numeric_limits<double>::quiet_NaN());

  /// A frame rejected by the caller (e.g. a binding that could not read the input): the
  /// result of update() for a bad frame, with `error` as given. Never throws.
  const AssistFrame& reject_frame(const char* error, double t = std::numeric_limits<double>::quiet_NaN());

  /// Sets (or clears, with nullptr) the pose used by frames without their own.
  /// @throws std::invalid_argument for a non-finite or zero quaternion or position.
  void set_pose(const AssistPose* pose);

  const AssistOptions& options() const { return options_; }
  const WrenchSpaceOptions& wrench_options() const { return wrench_options_; }
  /// 3 x n target contacts projected onto the mesh, and their inward normals.
  const Eigen::Matrix3Xd& target_points() const { return target_points_; }
  const Eigen::Matrix3Xd& target_normals() const { return target_normals_; }
  /// The target's quality at f_max (epsilon or precision) and its full evaluation.
  double target_quality() const { return target_quality_; }
  const GraspQuality& target_evaluation() const { return target_eval_; }
  const SurfaceIndex& surface() const { return index_; }
  int fingers() const { return fingers_; }
  /// Fewest contacts that can give force closure: 3 with friction, 7 without.
  int min_contacts() const { return options_.mu > 0 ? 3 : 7; }

  struct Buffers;  // per-contact-count buffers (assist.cpp)

 private:
  void score(const Eigen::Ref<const Eigen::MatrixXd>& forces, bool vectors);
  void suggest_directions(int k);
  void suggest_forces(int kp);
  void reject();

  AssistOptions options_;
  WrenchSpaceOptions wrench_options_;
  SurfaceIndex index_;
  int fingers_ = 0;
  Eigen::Matrix3Xd target_points_, target_normals_;
  double target_quality_ = 0.0;
  GraspQuality target_eval_;
  bool has_pose_ = false;
  AssistPose pose_;
  AssistFrame frame_;
  std::vector<Buffers> buffers_;  // index k: k fingers in contact
  Eigen::MatrixXd cost_;          // fingers x targets
  Eigen::VectorXi assignment_;
  Eigen::Matrix3Xd local_points_, local_forces_;  // the frame in the object frame
  std::vector<int> contact_fingers_;  // fingers in contact, in order
  std::vector<int> pushing_;          // of those, with a positive normal force
  std::vector<int> active_;           // columns on the weakest facet
  std::vector<double> weights_;       // per column: weight of the facet's foot point
  Eigen::Matrix3Xd gradient_;         // per finger in contact: d quality / d position
  Eigen::VectorXd force_weight_;      // per pushing finger: weight on the measured facet
};

}  // namespace grasp_tool
