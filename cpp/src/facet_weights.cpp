#include "facet_weights.hpp"

#include "min_norm_point.hpp"

#include <cmath>
#include <limits>

namespace grasp_tool::detail {

namespace {

/// Linear minimisation over the facet's points, shifted so that the foot point is 0.
struct FacetOracle {
  const WrenchMatrix& W;
  const std::vector<int>& cols;
  Wrench shift;
  double operator()(const Wrench& x, Wrench& p) const {
    double best = std::numeric_limits<double>::infinity();
    int arg = 0;
    for (int t = 0; t < static_cast<int>(cols.size()); ++t) {
      const double v = x.dot(W.col(cols[static_cast<std::size_t>(t)]) + shift);
      if (v < best) {
        best = v;
        arg = t;
      }
    }
    p = W.col(cols[static_cast<std::size_t>(arg)]) + shift;
    return best;
  }
};

}  // namespace

bool facet_weights(const WrenchMatrix& W, const Wrench& a, double b, double tol,
                   std::vector<int>& active, std::vector<double>& weights) {
  const int n = static_cast<int>(W.cols());
  weights.assign(static_cast<std::size_t>(n), 0.0);
  active.clear();
  double scale2 = 0.0;
  for (int j = 0; j < n; ++j) {
    scale2 = std::max(scale2, W.col(j).squaredNorm());
    if (a.dot(W.col(j)) >= b - tol) active.push_back(j);
  }
  if (active.empty()) return false;
  FacetOracle oracle{W, active, -b * a};
  MinNormPoint<6> mnp;
  // Whatever it ends with (converged on ~0, or a numerical stop) is a convex combination of
  // facet points; the caller checks the resulting direction by re-evaluation anyway.
  mnp.separated(oracle, W.col(active[0]) + oracle.shift, 1e-12 * std::sqrt(scale2), scale2, 200);
  for (int c = 0; c < mnp.size; ++c) {
    // The corral holds copies of shifted columns: find which.
    int arg = active[0];
    double best = std::numeric_limits<double>::infinity();
    for (int j : active) {
      const double d = (W.col(j) + oracle.shift - mnp.corral.col(c)).squaredNorm();
      if (d < best) {
        best = d;
        arg = j;
      }
    }
    weights[static_cast<std::size_t>(arg)] += mnp.lambda[c];
  }
  return true;
}

}  // namespace grasp_tool::detail
