#pragma once
// Small fixed-size vector types shared by every stage.
#include <array>
#include <cstdint>

namespace isoparam {

using Vec2 = std::array<double, 2>;           ///< a point of the parameter domain (u, v)
using Vec3 = std::array<double, 3>;           ///< a point in world coordinates
using Index3 = std::array<std::int64_t, 3>;  ///< lattice indices (i, j, k)

}  // namespace isoparam
