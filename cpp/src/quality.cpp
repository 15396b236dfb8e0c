// Force closure and quality measures (DESIGN.md section 2). The evaluation functions land
// with the rest of issue 3 once the hull (issue 2) is on main.
#include "grasp_tool/quality.hpp"

#include "check.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>

#include <cmath>
#include <stdexcept>

namespace grasp_tool {

FastPathStats& FastPathStats::operator+=(const FastPathStats& o) {
  evaluated += o.evaluated;
  degenerate += o.degenerate;
  rejected_force += o.rejected_force;
  rejected_torque += o.rejected_torque;
  rejected_exact += o.rejected_exact;
  full_hull += o.full_hull;
  force_closure += o.force_closure;
  return *this;
}

struct GraspWorkspace::Impl {
  WrenchMatrix wrenches;
  HullResult hull;
};

GraspWorkspace::GraspWorkspace() : impl_(new Impl) {}
GraspWorkspace::~GraspWorkspace() = default;
GraspWorkspace::GraspWorkspace(GraspWorkspace&&) noexcept = default;
GraspWorkspace& GraspWorkspace::operator=(GraspWorkspace&&) noexcept = default;
const WrenchMatrix& GraspWorkspace::wrenches() const { return impl_->wrenches; }
const HullResult& GraspWorkspace::hull() const { return impl_->hull; }

namespace {
[[noreturn]] void not_yet(const char* what) {
  throw std::logic_error(std::string(what) + ": not implemented yet (issue 3, waits for the hull)");
}
}  // namespace

GraspQuality evaluate_grasp(const GraspProblem&, const Eigen::Ref<const Eigen::VectorXi>&,
                            GraspWorkspace&, EvalMethod) {
  not_yet("evaluate_grasp");
}
GraspQuality evaluate_grasp(const GraspProblem&, const int*, int, GraspWorkspace&, EvalMethod) {
  not_yet("evaluate_grasp");
}
void evaluate_grasps(const GraspProblem&, const Eigen::Ref<const GraspIndexMatrix>&, int,
                     std::vector<GraspQuality>&, std::vector<GraspWorkspace>&, EvalMethod) {
  not_yet("evaluate_grasps");
}
std::vector<GraspQuality> evaluate_grasps(const GraspProblem&,
                                          const Eigen::Ref<const GraspIndexMatrix>&, int,
                                          EvalMethod) {
  not_yet("evaluate_grasps");
}
ContactQuality evaluate_contacts(const Contacts&, const WrenchSpaceOptions&, GraspWorkspace&,
                                 EvalMethod) {
  not_yet("evaluate_contacts");
}
GraspQuality quality_from_hull(const Eigen::Ref<const WrenchMatrix>&, const HullResult&,
                               const WrenchSpaceOptions&) {
  not_yet("quality_from_hull");
}

int wrench_rank(const Eigen::Ref<const WrenchMatrix>& wrenches, double relative_tolerance) {
  if (wrenches.cols() == 0) return 0;
  // Singular values of W from the 6 x 6 triangular factor of W^T = Q R (no squaring of the
  // condition number as W W^T would).
  Eigen::Matrix<double, 6, 6> R = Eigen::Matrix<double, 6, 6>::Zero();
  if (wrenches.cols() >= 6) {
    Eigen::HouseholderQR<Eigen::Matrix<double, Eigen::Dynamic, 6>> qr(wrenches.transpose());
    R = qr.matrixQR().topRows<6>().triangularView<Eigen::Upper>();
  } else {
    R.leftCols(wrenches.cols()) = wrenches;
  }
  Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(R);
  const auto& s = svd.singularValues();  // descending
  if (!(s[0] > 0)) return 0;
  int rank = 0;
  for (int k = 0; k < 6; ++k)
    if (s[k] > relative_tolerance * s[0]) ++rank;
  return rank;
}

double value_function(double q_operator, double q_optimum, QualityType type) {
  if (!(std::isfinite(q_optimum) && q_optimum > 0))
    detail::fail("q_optimum", "a finite value > 0", q_optimum);
  if (std::isnan(q_operator)) detail::fail("q_operator", "a number", "NaN");
  if (type == QualityType::Power) return q_operator > 0 ? q_operator / q_optimum : 0.0;
  return (std::isfinite(q_operator) && q_operator > 0) ? q_optimum / q_operator : 0.0;
}

}  // namespace grasp_tool
