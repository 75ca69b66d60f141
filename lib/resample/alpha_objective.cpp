// Objectives for the alpha search built from the library's stages: parameterize, then either
// resample and measure the distance to the surface, or measure the map's distortion.
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "isoparam/alpha_search.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"

namespace isoparam {

std::string to_string(AlphaCriterion c) {
  switch (c) {
    case AlphaCriterion::ResampleHausdorff:
      return "hausdorff";
    case AlphaCriterion::ResampleRms:
      return "rms";
    case AlphaCriterion::StretchL2:
      return "stretch";
    case AlphaCriterion::AngleDistortion:
      return "angle";
    case AlphaCriterion::AreaDistortion:
      return "area";
  }
  return "unknown";
}

AlphaCriterion parse_alpha_criterion(const std::string& name) {
  if (name == "hausdorff") return AlphaCriterion::ResampleHausdorff;
  if (name == "rms") return AlphaCriterion::ResampleRms;
  if (name == "stretch") return AlphaCriterion::StretchL2;
  if (name == "angle") return AlphaCriterion::AngleDistortion;
  if (name == "area") return AlphaCriterion::AreaDistortion;
  throw InvalidInput("alpha criterion '" + name +
                     "' is not one of: hausdorff, rms (resampling error), stretch (L2 stretch), "
                     "angle (area-weighted sigma1/sigma2), area (RMS log area ratio)");
}

AlphaObjective make_alpha_objective(const IsoSurface& surface,
                                    const AlphaObjectiveOptions& options) {
  options.param.validate();
  options.resample.validate();
  options.distance.validate();
  options.quality.validate();
  // The topology check and the 4*-network once, for every alpha (PreparedSurface).
  auto prep = std::make_shared<const PreparedSurface>(surface, options.param);
  const TriMesh& mesh = prep->surface().mesh;
  const AlphaObjectiveOptions o = options;
  double diagonal = 0.0;
  if (!mesh.positions.empty()) {
    Vec3 lo = mesh.positions[0], hi = lo;
    for (const Vec3& p : mesh.positions)
      for (std::size_t a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], p[a]);
        hi[a] = std::max(hi[a], p[a]);
      }
    diagonal = std::hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
  }
  return [prep, o, diagonal](double alpha) -> double {
    ParamOptions p = o.param;
    p.alpha = alpha;
    const Parameterization par = prep->parameterize(p);
    const TriMesh& surface_mesh = prep->surface().mesh;
    if (o.require_converged && !par.solve.converged)
      throw AlphaEvaluationFailed("alpha " + format_double(alpha) + ": the " + par.solve.solver +
                                  " solve stopped with status " + to_string(par.solve.status) +
                                  " at relative residual " +
                                  format_double(par.solve.relative_residual));
    double value = std::numeric_limits<double>::quiet_NaN();
    switch (o.criterion) {
      case AlphaCriterion::ResampleHausdorff:
      case AlphaCriterion::ResampleRms: {
        const ResampledGrid grid = resample(surface_mesh, par.uv, o.resample);
        const TriMesh gm = grid_mesh(grid);
        if (gm.triangles.empty())
          throw AlphaEvaluationFailed(
              "alpha " + format_double(alpha) + ": no cell of the " + std::to_string(grid.rows) +
              " x " + std::to_string(grid.cols) + " grid lies inside the parameter domain");
        const DistanceReport d = surface_distance(gm, surface_mesh, o.distance);
        value = o.criterion == AlphaCriterion::ResampleHausdorff ? d.hausdorff : d.rms;
        if (o.relative)
          value = diagonal > 0.0 ? value / diagonal : std::numeric_limits<double>::quiet_NaN();
        break;
      }
      case AlphaCriterion::StretchL2:
      case AlphaCriterion::AngleDistortion:
      case AlphaCriterion::AreaDistortion: {
        const QualityReport q = quality(surface_mesh, par.uv, o.quality);
        value = o.criterion == AlphaCriterion::StretchL2         ? q.stretch_l2
                : o.criterion == AlphaCriterion::AngleDistortion ? q.conformal_area_mean
                                                                 : q.area_log_rms;
        break;
      }
    }
    if (std::isnan(value))
      throw AlphaEvaluationFailed("alpha " + format_double(alpha) + ": the " +
                                  to_string(o.criterion) +
                                  " criterion is undefined (no valid triangle?)");
    return value;
  };
}

}  // namespace isoparam
