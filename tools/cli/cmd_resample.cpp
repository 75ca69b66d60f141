// `isoparam resample IN.obj --grid NxM -o GRID.obj [--image GI.tiff] [--preview GI.png]
// [--points P.txt] [--report R.json]`: resamples a flattened surface (one uv per vertex) on
// a regular grid of its parameter domain and writes the grid mesh (grid point (r, c) is
// vertex r*M + c, its (u, v) in vt), optionally a geometry image, its preview, a point grid,
// pictures, and a JSON report with the distance between the grid and the input surface
// (`hausdorff`, `rms`, in world units).
#include <algorithm>
#include <cctype>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>

#include "common.hpp"
#include "isoparam/detail/resample_json.hpp"
#include "isoparam/distance.hpp"
#include "isoparam/atomic_file.hpp"
#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/config.hpp"
#if ISOPARAM_WITH_VIZ
#include "isoparam/render3d.hpp"
#endif
#include "isoparam/resample.hpp"

namespace isoparam::cli {

namespace {

struct ResampleArgs {
  std::string input;
  std::string grid = "100x100";
  std::string output;
  std::string domain = "bounds";
  std::string image, preview, points, report;
  std::string render, render_grid, domain_picture;
  std::uint32_t checks = 12;
  std::uint32_t samples = 2;
  bool no_distance = false;
  bool triangles = false;
  bool ascii = false;
  bool json = false;
  int threads = 0;
};

using Json = nlohmann::ordered_json;

int run_resample(const ResampleArgs& a) {
  if (a.output.empty()) throw UsageError("resample: -o GRID.obj|GRID.ply is required");
  check_extension(a.output, {".obj", ".ply"}, "resample: output");
  if (!a.image.empty()) check_extension(a.image, {".tif", ".tiff"}, "resample: --image");
  if (!a.preview.empty()) check_extension(a.preview, {".png"}, "resample: --preview");
  for (const std::string* p : {&a.render, &a.render_grid, &a.domain_picture})
    if (!p->empty()) check_extension(*p, {".png"}, "resample: picture");
  require_pictures("resample", "--render", a.render);
  require_pictures("resample", "--render-grid", a.render_grid);
  require_pictures("resample", "--domain-picture", a.domain_picture);
  if (!a.report.empty()) check_extension(a.report, {".json"}, "resample: --report");
  const auto [rows, cols] = parse_grid_size(a.grid, "resample: --grid", true);
  ResampleOptions ro;
  ro.rows = rows;
  ro.cols = cols;
  ro.domain = parse_grid_domain(a.domain);
  DistanceOptions dopt;
  dopt.triangle_samples = a.samples;
  dopt.validate();
  std::error_code ec;
  if (!std::filesystem::exists(a.input, ec))
    throw UsageError("resample: input '" + a.input + "' does not exist");

  const Stopwatch total;
  const ThreadLimit limit(a.threads);
  const Stopwatch t_read;
  const MeshWithUv in = read_mesh(a.input);
  const double read_seconds = t_read.seconds();
  if (in.uv.size() != in.mesh.num_vertices())
    throw InvalidInput("resample: '" + a.input + "' has no texture coordinate per vertex (" +
                       std::to_string(in.uv.size()) + " uv for " +
                       std::to_string(in.mesh.num_vertices()) +
                       " vertices); it must be a flattened mesh with one vt per v (isoparam "
                       "flatten ... -o OUT.obj)");
  if (in.mesh.num_triangles() == 0)
    throw InvalidInput("resample: '" + a.input + "' has no triangle");

  const ResampledGrid grid = resample(in.mesh, in.uv, ro);
  const std::size_t quads = grid_quads(grid).size();

  Json outputs = Json::object();
  const Stopwatch t_write;
  write_grid_mesh(grid, a.output, {.quads = !a.triangles, .binary = !a.ascii});
  outputs["grid"] = a.output;
  if (!a.image.empty()) {
    write_geometry_image_tiff(grid, a.image);
    outputs["image"] = a.image;
  }
  if (!a.preview.empty()) {
    write_geometry_image_png(grid, a.preview);
    outputs["preview"] = a.preview;
  }
  if (!a.points.empty()) {
    write_point_grid(grid, a.points);
    outputs["points"] = a.points;
  }
  const double write_seconds = t_write.seconds();

  const TriMesh gm = quads > 0 ? grid_mesh(grid) : TriMesh{};
  const Stopwatch t_pictures;
#if ISOPARAM_WITH_VIZ
  CheckerStyle style;
  style.checks = a.checks;
  style.validate();
  if (!a.render.empty()) {
    SurfaceRenderOptions so;
    so.checker = style;
    write_surface_png(in.mesh, in.uv, a.render, so);
    outputs["render"] = a.render;
  }
  if (!a.render_grid.empty()) {
    if (quads == 0)
      throw InvalidInput("resample: --render-grid: no grid cell lies inside the domain");
    SurfaceRenderOptions so;
    so.checker = style;
    write_surface_png(gm, grid_uv(grid), a.render_grid, so);
    outputs["render_grid"] = a.render_grid;
  }
  if (!a.domain_picture.empty()) {
    DomainCheckerOptions dc;
    dc.checker = style;
    write_domain_checker_png(in.mesh, in.uv, a.domain_picture, dc);
    outputs["domain_picture"] = a.domain_picture;
  }
#endif
  const double picture_seconds = t_pictures.seconds();

  std::optional<DistanceReport> dist;
  if (!a.no_distance) {
    if (quads == 0)
      throw InvalidInput(
          "resample: no cell of the " + std::to_string(rows) + " x " + std::to_string(cols) +
          " grid has four corners inside the parameter domain, so there is no surface to "
          "measure; use a finer --grid, another --domain, or --no-distance");
    dist = surface_distance(gm, in.mesh, dopt);
  }

  const Json grid_keys = detail::resample_json(in.mesh, grid, ro, quads, dist);
  Json j;
  j["input"] = a.input;
  for (auto it = grid_keys.begin(); it != grid_keys.end(); ++it)
    j[it.key()] = *it;  // after "input", in the library's order
  j["outputs"] = outputs;
  j["threads"] = limit.threads();
  j["timings"] = {{"read", read_seconds},
                  {"index", grid.stats.index_seconds},
                  {"query", grid.stats.query_seconds},
                  {"distance", dist ? dist->build_seconds + dist->query_seconds : 0.0},
                  {"write", write_seconds},
                  {"pictures", picture_seconds},
                  {"total", total.seconds()}};
  if (!a.report.empty()) {
    write_file_atomically(a.report, j.dump(2) + "\n", "resample: report");
  }
  if (a.json) {
    std::cout << j.dump(2) << std::endl;
    return kExitOk;
  }
  std::ostringstream o;
  o << "isoparam resample: " << a.input << " -> " << a.output << "\n";
  o << "  input     " << in.mesh.num_vertices() << " vertices, " << in.mesh.num_triangles()
    << " triangles with uv"
    << " (read in " << num(read_seconds) << " s)\n";
  o << "  grid      " << rows << " x " << cols << " over u in [" << num(grid.box.u0) << ", "
    << num(grid.box.u1) << "], v in [" << num(grid.box.v0) << ", " << num(grid.box.v1) << "] ("
    << to_string(ro.domain) << ")\n";
  o << "  points    " << grid.inside_count << " inside, " << grid.outside_count
    << " outside the domain; " << quads << " quads (index " << num(grid.stats.index_seconds)
    << " s, queries " << num(grid.stats.query_seconds) << " s)\n";
  if (grid.stats.multiply_covered > 0)
    o << "  note      " << grid.stats.multiply_covered
      << " grid points are covered by more than one uv triangle (the map folds over)\n";
  if (dist)
    o << "  distance  hausdorff " << num(dist->hausdorff) << ", rms " << num(dist->rms)
      << " (world units; grid -> input max " << num(dist->a_to_b.max) << ", input -> grid max "
      << num(dist->b_to_a.max) << "; bbox diagonal " << num(dist->bbox_diagonal) << ")\n";
  for (const auto& [key, value] : outputs.items())
    o << "  wrote     " << value.get<std::string>() << " (" << key << ")\n";
  if (!a.report.empty()) o << "  wrote     " << a.report << " (report)\n";
  std::cout << o.str() << std::flush;
  return kExitOk;
}

}  // namespace

Subcommand add_resample_command(CLI::App& root) {
  auto args = std::make_shared<ResampleArgs>();
  CLI::App* sub =
      root.add_subcommand("resample",
                          "Resample a flattened surface (OBJ or PLY with one uv per vertex) on a "
                          "regular N x M grid of its "
                          "parameter domain: grid point (r, c) at u = u0 + c (u1 - u0) / (M - 1), "
                          "v = v0 + r (v1 - v0) / (N - 1) "
                          "becomes vertex r*M + c of the output, with (u, v) in its vt. Points "
                          "outside the domain keep their "
                          "number but are in no face and are counted in the report. The report "
                          "gives the distance between "
                          "the grid and the input surface (hausdorff, rms, world units).");
  sub->add_option("IN", args->input, "Flattened mesh: OBJ with one vt per v, or PLY with u, v")
      ->required();
  sub->add_option("--grid", args->grid,
                  "Grid size NxM: N rows (along v) x M columns (along u); default 100x100");
  sub->add_option("-o,--output", args->output, "Grid mesh GRID.obj or GRID.ply (quads)")
      ->required();
  sub->add_option("--domain", args->domain,
                  "Box the grid covers: bounds (the uv bounding box, default), square ([0,1]^2), "
                  "disk ([-1,1]^2)");
  sub->add_option(
      "--image", args->image,
      "Geometry image GI.tiff: 32-bit float x y z per pixel, NaN outside, top row v = v1");
  sub->add_option("--preview", args->preview,
                  "16-bit RGBA PNG of the geometry image: x y z normalized, alpha 0 outside");
  sub->add_option("--points", args->points,
                  "Point grid P.txt: 'N M', then N*M lines 'x y z valid'");
  sub->add_option("--report", args->report, "Write the report (JSON) to R.json");
  sub->add_option("--render", args->render,
                  "Picture of the input surface with a checkerboard from its uv (PNG)");
  sub->add_option("--render-grid", args->render_grid,
                  "Picture of the grid mesh with the checkerboard (PNG)");
  sub->add_option(
      "--domain-picture", args->domain_picture,
      "Picture of the parameter domain with the checkerboard, shaded by the surface normal (PNG)");
  sub->add_option("--checks", args->checks,
                  "Checks along each side of the checkerboard (default 12)")
      ->check(CLI::Range(1, 4096));
  sub->add_option("--samples", args->samples,
                  "Distance samples inside each triangle: the k^2 sub-triangle centroids (default "
                  "2; 0: vertices "
                  "only)")
      ->check(CLI::Range(0, 64));
  sub->add_flag("--no-distance", args->no_distance, "Skip the distance computation");
  sub->add_flag("--triangles", args->triangles,
                "Write each quad as the two triangles the distance uses");
  sub->add_flag("--ascii", args->ascii, "Write ascii PLY instead of binary");
  add_threads_option(*sub, args->threads);
  sub->add_flag("--json", args->json, "Print the report as JSON instead of text");
  return {sub, [args] { return run_resample(*args); }};
}

}  // namespace isoparam::cli
