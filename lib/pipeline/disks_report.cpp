// The report of flatten_disks(): the step records of the chain (their wording and figures,
// in one place) and DisksResult::report_json().
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "disks_chain.hpp"
#include "isoparam/detail/json_text.hpp"
#include "isoparam/detail/quality_json.hpp"
#include "isoparam/format.hpp"

namespace isoparam {
namespace detail {

std::string num(double x) { return format_double(x); }

std::string describe(const ComponentInfo& c) {
  std::string s = std::to_string(c.triangles) + " triangles, ";
  s += c.boundary_loops == 0 ? std::string("closed")
                             : std::to_string(c.boundary_loops) + " boundary loop" +
                                   (c.boundary_loops == 1 ? "" : "s");
  s += ", genus " + std::to_string(c.genus) + " (euler " + std::to_string(c.euler) + ")";
  return s;
}

DisksStep step(std::string action, std::string target, std::string detail,
               std::vector<std::pair<std::string, double>> numbers) {
  return DisksStep{std::move(action), std::move(target), std::move(detail), std::move(numbers)};
}

namespace {
// Appended piece by piece: "(" + num(...) + ... trips GCC 12's -Wrestrict once inlined.
std::string v3(const Vec3& v) {
  std::string s = "(";
  s += num(v[0]);
  s += ", ";
  s += num(v[1]);
  s += ", ";
  s += num(v[2]);
  s += ")";
  return s;
}
}  // namespace

DisksStep close_tunnels_step(double iso, const TunnelClosingOptions& to,
                             const TunnelClosingReport& tr) {
  return step(
      "close_tunnels", "mask F > " + num(iso),
      "closing by balls of radius up to " + std::to_string(to.max_radius) + " voxels added " +
          std::to_string(tr.changed_voxels) + " voxels (budget " + std::to_string(tr.budget) +
          "): genus of component " + std::to_string(to.component) + " " +
          std::to_string(tr.genus_before) + " -> " + std::to_string(tr.genus_after) +
          (tr.changed_voxels ? " in the box " + tr.changed_box.to_string() : std::string()) +
          "; the mask is then extracted at 0.5",
      {{"changed_voxels", static_cast<double>(tr.changed_voxels)},
       {"budget", static_cast<double>(tr.budget)},
       {"genus_before", static_cast<double>(tr.genus_before)},
       {"genus_after", static_cast<double>(tr.genus_after)},
       {"radii_tried", static_cast<double>(tr.steps.size())}});
}

DisksStep close_handles_step(double iso, const HandleClosingOptions& ho,
                             const HandleClosingReport& hr) {
  std::string what = std::string(ho.fill ? "filled " + std::to_string(hr.filled_voxels) : "") +
                     (ho.fill && ho.carve ? " and " : "") +
                     (ho.carve ? "carved " + std::to_string(hr.carved_voxels) : "");
  return step(
      "close_handles", "level set F = " + num(iso),
      "closing and opening by balls of radius up to " + std::to_string(ho.max_radius) +
          " voxels " + what + " voxels (budget " + std::to_string(hr.budget) +
          (hr.budget_exhausted ? ", exhausted" : "") + "), " + std::to_string(hr.handles_closed) +
          " handles closed (euler of the mask F > iso " + std::to_string(hr.euler_before) +
          " -> " + std::to_string(hr.euler_after) + ")" +
          (hr.changed_voxels ? " in the box " + hr.changed_box.to_string() : std::string()) +
          "; the changed volume is extracted at the same iso",
      {{"handles_closed", static_cast<double>(hr.handles_closed)},
       {"changed_voxels", static_cast<double>(hr.changed_voxels)},
       {"filled_voxels", static_cast<double>(hr.filled_voxels)},
       {"carved_voxels", static_cast<double>(hr.carved_voxels)},
       {"budget", static_cast<double>(hr.budget)},
       {"euler_before", static_cast<double>(hr.euler_before)},
       {"euler_after", static_cast<double>(hr.euler_after)},
       {"max_radius", static_cast<double>(ho.max_radius)},
       {"seconds", hr.seconds}});
}

DisksStep extract_step(bool whole, const Box& region, const IsoSurface& surface, double ext_iso) {
  return step("extract", whole ? "volume" : "crop " + region.to_string(),
              std::to_string(surface.mesh.num_vertices()) + " vertices, " +
                  std::to_string(surface.mesh.num_triangles()) + " triangles at iso " +
                  num(ext_iso),
              {{"vertices", static_cast<double>(surface.mesh.num_vertices())},
               {"triangles", static_cast<double>(surface.mesh.num_triangles())},
               {"cell_vertices", static_cast<double>(surface.stats.cell_vertices)}});
}

DisksStep smooth_step(ShroudEnergy energy, const ShroudReport& sr) {
  return step("smooth", "surface",
              std::string(energy == ShroudEnergy::Membrane ? "membrane" : "umbrella") + " energy " +
                  num(sr.energy_initial) + " -> " + num(sr.energy_final) + " in " +
                  std::to_string(sr.iterations) + " iterations (" + std::to_string(sr.colours) +
                  " colours), vertices moved along their lattice edges by at most " +
                  num(sr.max_move),
              {{"energy_initial", sr.energy_initial},
               {"energy_final", sr.energy_final},
               {"iterations", static_cast<double>(sr.iterations)},
               {"max_move", sr.max_move},
               {"clamped", static_cast<double>(sr.clamped)}});
}

DisksStep components_step(const Topology& topo, std::span<const std::uint32_t> chosen,
                          const ComponentChoice& choice) {
  double kept = 0, all = 0;
  for (std::uint32_t c = 0; c < topo.components.size(); ++c) all += topo.components[c].area;
  for (std::uint32_t c : chosen) kept += topo.components[c].area;
  std::string list;
  for (std::size_t i = 0; i < chosen.size() && i < 8; ++i)
    list += (i ? ", " : "") + std::to_string(chosen[i]);
  if (chosen.size() > 8) list += ", ...";
  return step("components", "surface",
              std::to_string(topo.components.size()) + " components; kept " +
                  std::to_string(chosen.size()) + " (" + choice.describe() + ": " + list +
                  "), dropped " + std::to_string(topo.components.size() - chosen.size()) + " (" +
                  num(all > 0 ? 100.0 * (all - kept) / all : 0.0) + "% of the area)",
              {{"components", static_cast<double>(topo.components.size())},
               {"kept", static_cast<double>(chosen.size())},
               {"dropped", static_cast<double>(topo.components.size() - chosen.size())},
               {"dropped_area", all - kept}});
}

DisksStep cut_plane_step(const std::string& target, const PlaneCut& cut, const CutSurface& cs,
                         std::size_t pieces) {
  return step("cut_plane", target,
              cut.describe() + ": " + std::to_string(cs.cut_edges) + " network edges (length " +
                  num(cs.cut_length) + ") cut, " + std::to_string(cs.duplicated_vertices) +
                  " vertices duplicated, " + std::to_string(pieces) + " pieces",
              {{"cut_edges", static_cast<double>(cs.cut_edges)},
               {"cut_length", cs.cut_length},
               {"duplicated_vertices", static_cast<double>(cs.duplicated_vertices)},
               {"pieces", static_cast<double>(pieces)}});
}

DisksStep drop_piece_step(const Piece& p, double a, double min_piece_fraction,
                          const std::string& cname, double component_area) {
  return step("drop_piece", p.name,
              "dropped: area " + num(a) + " is below " + num(min_piece_fraction * 100.0) + "% of " +
                  cname + "'s " + num(component_area),
              {{"area", a}, {"vertices", static_cast<double>(p.surface.mesh.num_vertices())}});
}

DisksStep auto_cut_step(const std::string& target, const PlaneCut& cut, const CutSurface& cs,
                        std::size_t pieces) {
  return step("auto_cut", target,
              "closed genus-0 piece cut at " + cut.describe() +
                  " (the middle of its shortest side): " + std::to_string(cs.cut_edges) +
                  " network edges (length " + num(cs.cut_length) + "), " + std::to_string(pieces) +
                  " pieces",
              {{"cut_edges", static_cast<double>(cs.cut_edges)},
               {"cut_length", cs.cut_length},
               {"pieces", static_cast<double>(pieces)}});
}

DisksStep cut_graph_step(const std::string& target, const DiskCut& dc) {
  const CutGraph& g = dc.graph;
  return step("cut_graph", target,
              "genus " + std::to_string(g.genus) + ", " + std::to_string(g.boundary_loops) +
                  " boundary loops: " + std::to_string(dc.cut_edges) + " " +
                  (g.network_only ? "network" : "mesh") + " edges cut (length " + num(g.length) +
                  ", " + std::to_string(g.arcs.size()) + " arcs, " +
                  std::to_string(g.base_points.size()) + " base points) within " + v3(g.bbox_min) +
                  " - " + v3(g.bbox_max),
              {{"genus", static_cast<double>(g.genus)},
               {"boundary_loops", static_cast<double>(g.boundary_loops)},
               {"handles_removed", static_cast<double>(g.genus)},
               {"cut_edges", static_cast<double>(dc.cut_edges)},
               {"cut_length", g.length},
               {"arcs", static_cast<double>(g.arcs.size())},
               {"duplicated_vertices", static_cast<double>(dc.duplicated_vertices)}});
}

DisksStep split_step(const std::string& action, const std::string& target, const std::string& why,
                     const RegionPartition& rp, const CutSurface& cs, std::size_t pieces) {
  return step(action, target,
              why + ": " + std::to_string(rp.count) + " regions (geodesic Voronoi cells of " +
                  "farthest-point seeds), " + std::to_string(cs.cut_edges) + " network edges cut " +
                  "(length " + num(rp.border_length) + "), " + std::to_string(pieces) + " pieces",
              {{"regions", static_cast<double>(rp.count)},
               {"cut_edges", static_cast<double>(cs.cut_edges)},
               {"cut_length", rp.border_length},
               {"pieces", static_cast<double>(pieces)}});
}

DisksStep resolve_exact_step(const Chart& ch, const ChartWork& w) {
  return step("resolve_exact", ch.name,
              "after the repair the " + w.first_solver + " solution flipped " +
                  std::to_string(w.flipped_first) + " triangles (" +
                  std::to_string(w.degenerate_first) +
                  " degenerate in uv), the direct solve with its own repair " +
                  std::to_string(w.flipped_exact) + " (" + std::to_string(w.degenerate_exact) +
                  ")" +
                  (w.flipped_exact + w.degenerate_exact < w.flipped_first + w.degenerate_first
                       ? ": the direct one is kept"
                       : ": the first is kept"),
              {{"flipped_first", static_cast<double>(w.flipped_first)},
               {"flipped_exact", static_cast<double>(w.flipped_exact)},
               {"degenerate_uv_first", static_cast<double>(w.degenerate_first)},
               {"degenerate_uv_exact", static_cast<double>(w.degenerate_exact)}});
}

DisksStep repair_step(const Chart& ch, const ChartWork& w) {
  return step(
      "repair", ch.name,
      std::to_string(w.broken_before_repair) +
          " flipped or degenerate uv triangles; the vertices around them placed at the mean "
          "of their mesh neighbours in " +
          std::to_string(w.repair_rounds) + " rounds (" + std::to_string(w.repaired_first) +
          " vertices moved): " + std::to_string(w.broken_after_repair) + " left",
      {{"before", static_cast<double>(w.broken_before_repair)},
       {"after", static_cast<double>(w.broken_after_repair)},
       {"rounds", static_cast<double>(w.repair_rounds)},
       {"vertices", static_cast<double>(w.repaired_first)}});
}

DisksStep parameterize_step(const Chart& ch) {
  return step("parameterize", ch.name,
              std::to_string(ch.unknowns) + " unknowns, " + ch.solve.solver + " " +
                  to_string(ch.solve.status) + " in " + std::to_string(ch.solve.iterations) +
                  " iterations (residual " + num(ch.solve.relative_residual) + "), " +
                  std::to_string(ch.quality.flipped) + " flipped triangles, " +
                  std::to_string(ch.quality.degenerate_uv) + " degenerate in uv, " +
                  std::to_string(ch.boundary.size()) + " of " +
                  std::to_string(ch.surface.mesh.num_vertices()) + " vertices on the boundary",
              {{"unknowns", static_cast<double>(ch.unknowns)},
               {"iterations", static_cast<double>(ch.solve.iterations)},
               {"seconds", ch.solve.setup_seconds + ch.solve.solve_seconds},
               {"flipped", static_cast<double>(ch.quality.flipped)},
               {"degenerate_uv", static_cast<double>(ch.quality.degenerate_uv)},
               {"boundary_share", ch.boundary_share()}});
}

}  // namespace detail

std::string DisksResult::report_json() const {
  using json = nlohmann::ordered_json;
  auto number = [](double x) { return std::isfinite(x) ? json(x) : json(); };
  auto arr3 = [](const auto& a) { return json::array({a[0], a[1], a[2]}); };
  json j;
  j["input"] = {{"description", input_description},
                {"dims", arr3(input_lattice.dims)},
                {"spacing", arr3(input_lattice.spacing)},
                {"origin", arr3(input_lattice.origin)},
                {"iso", number(iso)},
                {"crop", options.crop.empty() ? json() : json(options.crop.to_string())}};
  json chosen = json::array();
  for (std::uint32_t c : components) chosen.push_back(c);
  json list = json::array();
  for (std::size_t c = 0; c < topology.components.size() && c < 32; ++c) {
    const ComponentInfo& ci = topology.components[c];
    list.push_back({{"index", c},
                    {"vertices", ci.vertices},
                    {"triangles", ci.triangles},
                    {"area", number(ci.area)},
                    {"boundary_loops", ci.boundary_loops},
                    {"euler", ci.euler},
                    {"genus", ci.genus},
                    {"bbox_min", arr3(ci.bbox_min)},
                    {"bbox_max", arr3(ci.bbox_max)}});
  }
  j["topology"] = {{"vertices", topology.vertices},
                   {"triangles", topology.triangles},
                   {"components", topology.components.size()},
                   {"boundary_loops", topology.boundary_loops.size()},
                   {"euler", topology.euler},
                   {"chosen", chosen},
                   {"largest_components", list}};
  json steps_j = json::array();
  for (const DisksStep& s : steps) {
    json o = {{"action", s.action}, {"target", s.target}, {"detail", s.detail}};
    for (const auto& [k, v] : s.numbers) o[k] = number(v);
    steps_j.push_back(std::move(o));
  }
  j["steps"] = std::move(steps_j);
  json charts_j = json::array();
  std::uint64_t nv = 0, nt = 0, flipped = 0, degenerate_uv = 0;
  double max_share = 0.0;
  for (std::size_t c = 0; c < charts.size(); ++c) {
    const Chart& ch = charts[c];
    nv += ch.surface.mesh.num_vertices();
    nt += ch.surface.mesh.num_triangles();
    flipped += ch.quality.flipped;
    degenerate_uv += ch.quality.degenerate_uv;
    max_share = std::max(max_share, ch.boundary_share());
    json pl;
    if (c < packed.placements.size()) {
      const ChartPlacement& p = packed.placements[c];
      pl = {{"scale", number(p.scale)},
            {"offset", json::array({number(p.offset[0]), number(p.offset[1])})},
            {"size", json::array({number(p.size[0]), number(p.size[1])})}};
    }
    charts_j.push_back({{"name", ch.name},
                        {"vertices", ch.surface.mesh.num_vertices()},
                        {"triangles", ch.surface.mesh.num_triangles()},
                        {"boundary_loops", ch.boundary_loops},
                        {"euler", ch.euler},
                        {"area", number(ch.area)},
                        {"unknowns", ch.unknowns},
                        {"boundary_vertices", ch.boundary.size()},
                        {"boundary_share", number(ch.boundary_share())},
                        {"splits", ch.splits},
                        {"repaired_vertices", ch.repaired_vertices},
                        {"placement", pl},
                        {"solve",
                         {{"solver", ch.solve.solver},
                          {"iterations", ch.solve.iterations},
                          {"relative_residual", number(ch.solve.relative_residual)},
                          {"converged", ch.solve.converged},
                          {"status", to_string(ch.solve.status)},
                          {"status_detail", ch.solve.status_detail},
                          {"seconds", number(ch.solve.setup_seconds + ch.solve.solve_seconds)}}},
                        {"quality", detail::quality_json(ch.quality)}});
  }
  j["charts"] = std::move(charts_j);
  j["pack"] = {{"fill", number(packed.fill)}, {"gap", number(options.pack.gap)}};
  j["totals"] = {{"charts", charts.size()},
                 {"vertices", nv},
                 {"triangles", nt},
                 {"flipped", flipped},
                 {"degenerate_uv", degenerate_uv},
                 {"max_boundary_share", number(max_share)},
                 {"unconverged", unconverged_charts()}};
  j["timings"] = {{"close_tunnels", number(timings.close_tunnels)},
                  {"close_handles", number(timings.close_handles)},
                  {"extract", number(timings.extract)},
                  {"smooth", number(timings.smooth)},
                  {"topology", number(timings.topology)},
                  {"cut", number(timings.cut)},
                  {"parameterize", number(timings.parameterize)},
                  {"quality", number(timings.quality)},
                  {"pack", number(timings.pack)},
                  {"total", number(timings.total)}};
  return detail::dump_json(j);
}

std::size_t DisksResult::unconverged_charts() const {
  return static_cast<std::size_t>(std::count_if(
      charts.begin(), charts.end(), [](const Chart& c) { return !c.solve.converged; }));
}

}  // namespace isoparam
