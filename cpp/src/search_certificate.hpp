#pragma once
// The certificate (SearchOptions::certify): an exhaustive branch and bound over the sample for
// 3-contact power grasps under L1, from the search's best grasp as incumbent. It shares the
// direction table and the pair-enumeration kernel with the default search.
#include "search_detail.hpp"

namespace grasp_tool::detail {

/// Runs the branch and bound to its end (or to options.certify_seconds, or a cancel) and
/// fills result.certificate; a better grasp it finds becomes result.best (and enters the GGL).
/// Progress is reported in anchors. Requires 3 contacts, power, L1 (checked by the caller).
void run_certificate(const SearchProblem& problem, const SearchOptions& options, RunControl& control,
                     SearchResult& result);

}  // namespace grasp_tool::detail
