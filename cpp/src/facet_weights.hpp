#pragma once
// Private to the library: the convex weights of the nearest point of the weakest facet,
// which turn the facet into first-order derivatives of epsilon (docs/assist.md).
#include "grasp_tool/wrench_space.hpp"

#include <vector>

namespace grasp_tool::detail {

/// The weakest facet {x : a.x = b} of a GWS (unit a, b = epsilon > 0) holds the origin's
/// nearest boundary point b a. Writes to `weights` (size W.cols()) convex weights lambda_j
/// of columns on the facet (a.w_j >= b - tol) with sum_j lambda_j w_j ~ b a (Wolfe's
/// minimum-norm point of the shifted facet points), zero elsewhere. Then
/// d epsilon = sum_j lambda_j a.dw_j (envelope theorem; the facet is unique at a generic
/// grasp). `active` is scratch (capacity W.cols(); no allocation once sized). Returns false
/// when no column lies on the facet.
bool facet_weights(const WrenchMatrix& W, const Wrench& a, double b, double tol,
                   std::vector<int>& active, std::vector<double>& weights);

}  // namespace grasp_tool::detail
