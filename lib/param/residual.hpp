#pragma once
// Internal: the residual of (6) with caller-owned scratch, so that iterative solvers
// allocate nothing per iteration. relative_residual() (system.hpp) is this with its own
// scratch.
#include <span>

#include "isoparam/system.hpp"

namespace isoparam::detail {

/// Rows are summed in fixed blocks of this size; partial.size() must be >= residual_blocks.
inline constexpr std::size_t kResidualBlock = 4096;
inline std::size_t residual_blocks(const ConvexSystem& s) {
  return (s.unknowns() + kResidualBlock - 1) / kResidualBlock;
}
double relative_residual(const ConvexSystem& system, std::span<const Vec2> x,
                         std::span<double> partial);

}  // namespace isoparam::detail
