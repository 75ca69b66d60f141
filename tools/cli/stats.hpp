#pragma once
// Value statistics of a scalar field for `isoparam info`: range, a 16-bin histogram, exact
// percentiles and the count of points inside an isovalue. Read in parallel, chunk by chunk,
// in the field's native voxel type (a volume is never copied or widened as a whole).
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "isoparam/volume.hpp"

namespace isoparam::cli {

struct Percentile {
  double p = 0.0;      ///< in percent
  double value = 0.0;  ///< nearest rank: the smallest value v with at least p% of points <= v
};

struct ValueStats {
  std::uint64_t points = 0;
  double min = 0.0, max = 0.0;
  static constexpr int kBins = 16;
  /// Equal-width bins over [min, max]; bin b holds min + b w <= F < min + (b + 1) w, the last
  /// one closed at max.
  std::array<std::uint64_t, kBins> bins{};
  std::vector<Percentile> percentiles;
  std::optional<std::uint64_t> inside;  ///< points with F > iso, when an iso was given
};

/// Percentiles are exact for every voxel type (a two-level radix select on the values'
/// order-preserving 32-bit keys); the result does not depend on the number of threads.
ValueStats compute_value_stats(const ScalarField& field, const std::vector<double>& percents,
                               std::optional<double> iso);

}  // namespace isoparam::cli
