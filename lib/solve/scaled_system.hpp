// The matrix the multigrid works on: (6) with row r times scale[r] (symmetric_scale,
// system.hpp), as MultigridSolver builds it; shared with the diagnostics in bench/.
#pragma once

#include <vector>

#include "isoparam/system.hpp"
#include "amg.hpp"

namespace isoparam::detail {

/// Rows of system's matrix, row r times scale[r] (scale: one per unknown, checked by the
/// caller). Rows in parallel; the result does not depend on the thread count.
SparseRowMatrix scaled_copy(const ConvexSystem& system, const std::vector<double>& scale);

}  // namespace isoparam::detail
