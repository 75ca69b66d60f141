#pragma once
// Quality of a parameterization: a piecewise-linear map from a triangle mesh in 3-D to the
// plane, given by one uv point per vertex.
//
// Per triangle T, with J the Jacobian of the affine map from T (in an orthonormal frame of
// its plane) to its uv image and sigma1 >= sigma2 > 0 the singular values of J:
//  - orientation: sign of the signed uv area. The parameterization's orientation is the
//    sign of the majority of non-degenerate triangles (ties: the sign of the total signed
//    area, then +1); a triangle of the other sign is flipped;
//  - degenerate: in uv, |uv area| <= degenerate_relative_area * L^2 with L the triangle's
//    longest uv edge (a needle, a cap or a point: its shape decides, not its size, so the
//    tiny but well-shaped triangles marching cubes makes near lattice points are not
//    degenerate), or |uv area| within the round-off of its own computation (its sign is
//    then unknown); likewise in 3-D (this includes zero 3-D area); or a uv coordinate that
//    is not finite. Degenerate triangles are counted and listed, and take no part in any
//    other statistic (their distortion is unbounded or meaningless);
//  - angle distortion: sigma1 / sigma2 (1 for a conformal map), and the absolute
//    differences between the triangle's three angles in 3-D and in uv, in degrees;
//  - area distortion: log((A_uv / S_uv) / (A_3d / S_3d)), natural log, with S the totals
//    over the non-degenerate triangles (0 for an area-preserving map up to scale);
//  - stretch (Sander, Snyder, Gortler, Hoppe 2001): Gamma = 1 / sigma2 and gamma =
//    1 / sigma1 are the singular values of the map uv -> 3-D;
//      L2 = sqrt(sum A_3d (Gamma^2 + gamma^2) / 2 / sum A_3d) * sqrt(S_uv / S_3d),
//      Linf = max Gamma * sqrt(S_uv / S_3d),
//    normalized so that an isometry up to a uniform scale gives 1 (both are >= 1).
// "Area-weighted" means weighted by the 3-D area. Statistics over no valid triangle are NaN
// (null in JSON).
//
// Computed in parallel over fixed blocks of triangles whose partial sums are added in block
// order: the report is bit-identical for any number of threads.
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "isoparam/progress.hpp"
#include "isoparam/mesh.hpp"
#include "isoparam/vec.hpp"  // Vec2

namespace isoparam {

struct QualityOptions {
  /// Degenerate when area <= this * (longest edge)^2 (see above); in [0, 0.1]. An
  /// equilateral triangle has area 0.43 L^2.
  double degenerate_relative_area = 1e-12;
  /// Bins of both histograms; in [1, 10000].
  std::uint32_t histogram_bins = 20;
  /// Range of the angle-distortion histogram (sigma1 / sigma2); 1 <= lo < hi.
  double angle_histogram_lo = 1.0, angle_histogram_hi = 3.0;
  /// Range of the area-distortion histogram (log area ratio); lo < hi.
  double area_histogram_lo = -2.0, area_histogram_hi = 2.0;
  /// The common hook (progress.hpp), stage "quality", called between blocks of triangles.
  ProgressHook progress_hook{};
  void validate() const;
};

/// Counts of values in `bins` equal bins over [lo, hi); values below lo or at/above hi are
/// counted in `below` / `above`, not in the bins.
struct Histogram {
  double lo = 0.0, hi = 0.0;
  std::vector<std::uint64_t> counts;
  std::uint64_t below = 0, above = 0;
};

struct QualityReport {
  std::uint64_t triangles = 0;  ///< all triangles of the mesh
  std::uint64_t valid = 0;      ///< non-degenerate triangles (the statistics below)
  int orientation = 1;          ///< +1: the majority is counter-clockwise in uv, -1: clockwise
  std::uint64_t flipped = 0;
  std::uint64_t degenerate = 0;  ///< all degenerate triangles (uv, 3-D or non-finite)
  std::uint64_t degenerate_uv = 0, degenerate_3d = 0, nonfinite = 0;
  std::vector<std::uint32_t> flipped_triangles;     ///< indices, increasing
  std::vector<std::uint32_t> degenerate_triangles;  ///< indices, increasing
  double area_3d = 0.0;                             ///< S_3d
  double area_uv = 0.0;                             ///< S_uv (absolute areas)

  // Angle distortion.
  double conformal_mean = 0.0;  ///< mean of sigma1 / sigma2
  double conformal_max = 0.0;
  double conformal_area_mean = 0.0;   ///< area-weighted mean of sigma1 / sigma2
  double angle_error_mean_deg = 0.0;  ///< mean |angle_uv - angle_3d| over all corners
  double angle_error_max_deg = 0.0;
  // Area distortion (log ratio r).
  double area_log_mean = 0.0;  ///< mean of |r|
  double area_log_max = 0.0;   ///< max of |r|
  double area_log_rms = 0.0;   ///< area-weighted RMS of r
  // Stretch.
  double stretch_l2 = 0.0;
  double stretch_linf = 0.0;

  Histogram angle_histogram;  ///< of sigma1 / sigma2
  Histogram area_histogram;   ///< of r
};

/// Quality of the map mesh -> uv. Throws InvalidInput if uv.size() != mesh vertices or a
/// triangle has a vertex index out of range.
QualityReport quality(const TriMesh& mesh, std::span<const Vec2> uv,
                      const QualityOptions& options = {});

/// Sums and maxima over the parts of a mesh held by different processes (the distributed
/// flatten's ranks, lib/distributed): adds `counts` and `sums` and takes the elementwise
/// maxima of `maxima` over all parts, in place, on every part. quality() calls it the same
/// number of times with the same sizes on every part.
using QualityReduce = std::function<void(std::span<std::uint64_t> counts,
                                         std::span<double> sums, std::span<double> maxima)>;

/// quality() of a mesh split into parts: each part passes its own triangles (with the
/// vertices they use, and their uv) and the same `reduce`, and every part gets the whole
/// mesh's report (the orientation by the whole majority, the area distortion against the
/// whole totals), its sums added part by part in the reduction's order (so equal to the
/// one-piece report up to rounding); flipped_triangles and degenerate_triangles are this
/// part's triangle indices. An invalid triangle on any part throws InvalidInput on all.
QualityReport quality(const TriMesh& mesh, std::span<const Vec2> uv,
                      const QualityOptions& options, const QualityReduce& reduce);

/// The orientation, flipped and degenerate triangles alone (as in quality(), cheaper).
struct OrientationReport {
  int orientation = 1;
  std::vector<std::uint32_t> flipped;     ///< indices, increasing
  std::vector<std::uint32_t> degenerate;  ///< indices, increasing
};
OrientationReport classify_orientation(const TriMesh& mesh, std::span<const Vec2> uv,
                                       const QualityOptions& options = {});

/// The report as a JSON object (numbers in shortest round-trip form, NaN as null; the
/// triangle index lists are left out, their counts are in). Keys: triangles, valid,
/// orientation, flipped, degenerate, degenerate_uv, degenerate_3d, nonfinite, area_3d,
/// area_uv, angle {conformal_mean, conformal_max, conformal_area_mean, error_mean_deg,
/// error_max_deg, histogram}, area {log_mean, log_max, log_rms, histogram}, stretch {l2,
/// linf}; a histogram is {lo, hi, counts, below, above}.
std::string to_json(const QualityReport& report);

}  // namespace isoparam
