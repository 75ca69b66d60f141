#pragma once
// Choosing alpha, the exponent of eq. (1) and of the curve weights of system (6), for what
// the parameterization is for. The paper leaves it "a topic of future research" and
// observes (its Section 4.1) that the alpha that looks best on the triangulation is not the
// one that resamples best; this searches an interval for the alpha that minimizes a chosen
// objective and reports the whole curve it saw.
//
// The search: a scan of `scan_points` equally spaced alphas over [lo, hi] (both ends
// included), then golden-section search on the two scan intervals around the best scanned
// alpha, until that bracket is narrower than `tolerance`. The scan guards against the
// objective not being unimodal over the whole interval (the golden section then refines the
// best basin the scan found). An evaluation that returns NaN, or throws AlphaEvaluationFailed,
// InvalidInput or TopologyError, counts as +infinity (the search goes on; the curve records
// it as NaN with the reason). Ties go to the smaller alpha.
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "isoparam/distance.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/parameterize.hpp"
#include "isoparam/quality.hpp"
#include "isoparam/resample.hpp"

namespace isoparam {

/// The objective: alpha -> value to minimize.
using AlphaObjective = std::function<double(double alpha)>;

/// Thrown by an objective to mark one alpha as failed (with the reason), e.g. a solve that
/// did not converge; the search records it and goes on.
class AlphaEvaluationFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct AlphaSearchOptions {
  double lo = -0.5, hi = 2.5;           ///< the interval; finite, lo < hi
  double tolerance = 1e-3;              ///< final bracket width, > 0
  std::uint32_t scan_points = 7;        ///< in [3, 1000]
  std::uint32_t max_evaluations = 100;  ///< >= scan_points + 2
  void validate() const;
};

struct AlphaSample {
  double alpha = 0.0;
  double objective = 0.0;  ///< NaN where the evaluation failed
  std::string error;       ///< why it failed (empty otherwise)
  bool operator==(const AlphaSample&) const = default;
};

struct AlphaSearchResult {
  std::string objective;      ///< its name (as given)
  double lo = 0.0, hi = 0.0;  ///< the interval searched
  double best_alpha = 0.0;
  double best_objective = 0.0;     ///< NaN if every evaluation failed
  std::vector<AlphaSample> curve;  ///< every evaluation, sorted by alpha (repeats removed)
  std::uint32_t evaluations = 0;   ///< calls of the objective
  /// The final bracket is narrower than the tolerance (false: max_evaluations reached, or
  /// no evaluation succeeded).
  bool converged = false;
  double bracket_lo = 0.0, bracket_hi = 0.0;  ///< the final bracket around best_alpha
  double seconds = 0.0;
};

/// Searches [lo, hi] for the alpha that minimizes `objective` (see above). Throws
/// InvalidInput for invalid options; exceptions of the objective other than the three named
/// above propagate (Cancelled, IoError, std::bad_alloc, ...).
AlphaSearchResult search_alpha(const AlphaObjective& objective,
                               const AlphaSearchOptions& options = {},
                               const std::string& name = "objective");

/// {objective, interval: [lo, hi], best: {alpha, objective}, evaluations, converged,
///  bracket: [lo, hi], seconds, curve: [{alpha, objective[, error]}...]}; NaN as null.
std::string to_json(const AlphaSearchResult& result);

// ---- Objectives built from the library's stages ----------------------------------------

enum class AlphaCriterion : std::uint8_t {
  ResampleHausdorff,  ///< symmetric Hausdorff distance of the resampled grid ("hausdorff")
  ResampleRms,        ///< symmetric RMS distance of the resampled grid ("rms")
  StretchL2,          ///< QualityReport::stretch_l2 ("stretch")
  AngleDistortion,    ///< QualityReport::conformal_area_mean, area-weighted sigma1/sigma2 ("angle")
  AreaDistortion,     ///< QualityReport::area_log_rms ("area")
};
std::string to_string(AlphaCriterion);
/// "hausdorff", "rms", "stretch", "angle", "area"; throws InvalidInput listing them.
AlphaCriterion parse_alpha_criterion(const std::string& name);

struct AlphaObjectiveOptions {
  AlphaCriterion criterion = AlphaCriterion::ResampleHausdorff;
  ParamOptions param{};        ///< alpha is overwritten by each evaluation
  ResampleOptions resample{};  ///< the grid of the resampling criteria
  DistanceOptions distance{};
  QualityOptions quality{};
  /// Distances relative to the surface's bounding-box diagonal instead of world units.
  bool relative = false;
  /// A solve that does not converge makes the evaluation fail (NaN) instead of scoring the
  /// unconverged uv.
  bool require_converged = true;
};

/// The objective alpha -> criterion of parameterize(surface, param with that alpha): for the
/// resampling criteria, surface_distance(grid_mesh(resample(...)), surface mesh) with the
/// given grid and distance options; for the others, quality(). An evaluation throws
/// AlphaEvaluationFailed when the solve does not converge (with require_converged), when no
/// grid cell lies inside the domain, or when the criterion is NaN. `surface` is copied once
/// and prepared once (PreparedSurface: its disk check and 4*-network, shared by copies of
/// the returned function), so each evaluation costs the boundary map, system (6), the solve
/// and the criterion. Throws InvalidInput for invalid options or a broken network, and
/// TopologyError for a surface that is not a disk (every alpha would fail).
AlphaObjective make_alpha_objective(const IsoSurface& surface,
                                    const AlphaObjectiveOptions& options = {});

}  // namespace isoparam
