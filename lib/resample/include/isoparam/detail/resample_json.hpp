#pragma once
// The resample report's keys that depend only on the grid (the CLI's `resample --report`
// and the Python module's report both start from it; each adds its own run details).
// Internal: nlohmann::ordered_json stays out of the public headers.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <optional>

#include "isoparam/distance.hpp"
#include "isoparam/resample.hpp"

namespace isoparam::detail {

/// vertices, triangles (of the input mesh), grid {rows, cols, domain, box}, inside,
/// outside, quads, orientation, degenerate_uv_triangles, multiply_covered, hausdorff, rms
/// (null without a distance), and with one bbox_diagonal and distance, in this order.
nlohmann::ordered_json resample_json(const TriMesh& input, const ResampledGrid& grid,
                                     const ResampleOptions& options, std::size_t quads,
                                     const std::optional<DistanceReport>& distance);

}  // namespace isoparam::detail
