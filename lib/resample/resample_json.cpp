#include "isoparam/detail/resample_json.hpp"

namespace isoparam::detail {

nlohmann::ordered_json resample_json(const TriMesh& input, const ResampledGrid& grid,
                                     const ResampleOptions& ro, std::size_t quads,
                                     const std::optional<DistanceReport>& dist) {
  using Json = nlohmann::ordered_json;
  Json j;
  j["vertices"] = input.num_vertices();
  j["triangles"] = input.num_triangles();
  j["grid"] = {{"rows", ro.rows},
               {"cols", ro.cols},
               {"domain", to_string(ro.domain)},
               {"box", Json::array({grid.box.u0, grid.box.v0, grid.box.u1, grid.box.v1})}};
  j["inside"] = grid.inside_count;
  j["outside"] = grid.outside_count;
  j["quads"] = quads;
  j["orientation"] = grid.orientation;
  j["degenerate_uv_triangles"] = grid.stats.degenerate_uv_triangles;
  j["multiply_covered"] = grid.stats.multiply_covered;
  if (dist) {
    j["hausdorff"] = dist->hausdorff;
    j["rms"] = dist->rms;
    j["bbox_diagonal"] = dist->bbox_diagonal;
    j["distance"] = Json::parse(to_json(*dist));
    j["distance"]["a"] = "grid";
    j["distance"]["b"] = "input";
  } else {
    j["hausdorff"] = nullptr;
    j["rms"] = nullptr;
  }
  return j;
}

}  // namespace isoparam::detail
