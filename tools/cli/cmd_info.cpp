// `isoparam info INPUT [--iso T]`: the volume's header, value range and histogram summary;
// with --iso, the topology of the isosurface (components, boundary loops, Euler
// characteristic, genus of the largest components).
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/topology.hpp"
#include "stats.hpp"

namespace isoparam::cli {

namespace {

struct InfoArgs {
  std::string input;
  std::optional<double> iso;
  std::string raw;
  int threads = 0;
  int components = 5;
  bool json = false;
};

using Json = nlohmann::ordered_json;

Json vec_json(const Vec3& v) { return Json::array({v[0], v[1], v[2]}); }

std::string type_of(const ScalarField& field) {
  if (const auto* vol = dynamic_cast<const Volume*>(&field))
    return std::string(to_string(vol->type()));
  return "float32";  // procedural and sparse fields sample as float
}

std::string storage_of(const ScalarField& field) {
  if (dynamic_cast<const Volume*>(&field) != nullptr) return "dense";
  if (dynamic_cast<const ProceduralField*>(&field) != nullptr) return "procedural";
  return "sparse";
}

struct SurfaceSummary {
  IsoSurface surface;
  Topology topology;
  double extract_seconds = 0.0, topology_seconds = 0.0;
};

Json info_json(const Input& in, const ValueStats& st, const SurfaceSummary* s, double iso,
               int threads, int max_components) {
  const Lattice& lat = in.field->lattice();
  Json j;
  j["input"] = in.spec;
  j["source"] = in.field->describe();
  j["storage"] = storage_of(*in.field);
  j["type"] = type_of(*in.field);
  j["dims"] = Json::array({lat.dims[0], lat.dims[1], lat.dims[2]});
  j["points"] = lat.points();
  j["spacing"] = vec_json(lat.spacing);
  j["origin"] = vec_json(lat.origin);
  if (in.default_iso) j["default_iso"] = *in.default_iso;
  j["range"] = {{"min", st.min}, {"max", st.max}};
  Json pct = Json::object();
  for (const Percentile& p : st.percentiles) pct["p" + num(p.p)] = p.value;
  j["percentiles"] = pct;
  j["histogram"] = {{"min", st.min}, {"max", st.max}, {"counts", st.bins}};
  if (s != nullptr) {
    const Topology& t = s->topology;
    std::uint64_t loops = t.boundary_loops.size();
    Json comps = Json::array();
    for (std::size_t c = 0; c < t.components.size() && c < static_cast<std::size_t>(max_components);
         ++c) {
      const ComponentInfo& ci = t.components[c];
      comps.push_back({{"vertices", ci.vertices},
                       {"edges", ci.edges},
                       {"triangles", ci.triangles},
                       {"boundary_loops", ci.boundary_loops},
                       {"euler", ci.euler},
                       {"genus", ci.genus},
                       {"area", ci.area},
                       {"bbox_min", vec_json(ci.bbox_min)},
                       {"bbox_max", vec_json(ci.bbox_max)}});
    }
    j["surface"] = {{"iso", iso},
                    {"threads", threads},
                    {"inside_points", st.inside.value_or(0)},
                    {"vertices", s->surface.mesh.num_vertices()},
                    {"edge_vertices", s->surface.stats.edge_vertices},
                    {"cell_vertices", s->surface.stats.cell_vertices},
                    {"triangles", s->surface.mesh.num_triangles()},
                    {"edges", t.edges},
                    {"active_cells", s->surface.stats.active_cells},
                    {"ambiguous_faces", s->surface.stats.ambiguous_faces},
                    {"components", t.components.size()},
                    {"boundary_loops", loops},
                    {"boundary_edges", t.boundary_edges},
                    {"euler", t.euler},
                    {"manifold", t.is_manifold()},
                    {"oriented", t.is_oriented()},
                    {"closed", t.is_closed()},
                    {"disk", t.is_disk()},
                    {"largest_components", comps},
                    {"extract_seconds", s->extract_seconds},
                    {"topology_seconds", s->topology_seconds}};
  }
  return j;
}

void print_text(const Input& in, const ValueStats& st, const SurfaceSummary* s, double iso,
                int threads, int max_components) {
  const Lattice& lat = in.field->lattice();
  std::ostringstream o;
  o << "input      " << in.spec << "\n";
  o << "source     " << in.field->describe() << " (" << storage_of(*in.field) << ")\n";
  o << "type       " << type_of(*in.field) << "\n";
  o << "dims       " << dims_text(lat.dims) << " (" << lat.points() << " points)\n";
  o << "spacing    " << num(lat.spacing[0]) << ' ' << num(lat.spacing[1]) << ' '
    << num(lat.spacing[2]) << "\n";
  o << "origin     " << num(lat.origin[0]) << ' ' << num(lat.origin[1]) << ' ' << num(lat.origin[2])
    << "\n";
  if (in.default_iso) o << "default iso " << num(*in.default_iso) << "\n";
  o << "range      [" << value_text(st.min) << ", " << value_text(st.max) << "]\n";
  o << "percentiles";
  for (const Percentile& p : st.percentiles) o << "  p" << num(p.p) << " " << value_text(p.value);
  o << "\n";
  o << "histogram  (" << ValueStats::kBins << " equal bins over the range)\n";
  const std::uint64_t peak = *std::max_element(st.bins.begin(), st.bins.end());
  const double w = (st.max - st.min) / ValueStats::kBins;
  for (int b = 0; b < ValueStats::kBins; ++b) {
    const std::uint64_t c = st.bins[static_cast<std::size_t>(b)];
    char line[160];
    std::snprintf(line, sizeof line, "  %13.6g .. %-13.6g %12llu %6.2f%% ", st.min + b * w,
                  st.min + (b + 1) * w, static_cast<unsigned long long>(c),
                  100.0 * static_cast<double>(c) / static_cast<double>(st.points));
    o << line
      << std::string(peak > 0 ? static_cast<std::size_t>(
                                    30.0 * static_cast<double>(c) / static_cast<double>(peak) + 0.5)
                              : 0,
                     '#')
      << "\n";
  }
  if (s != nullptr) {
    const Topology& t = s->topology;
    const IsoSurface& surf = s->surface;
    o << "surface at iso " << num(iso) << " (F > iso inside; " << st.inside.value_or(0)
      << " points inside)\n";
    o << "  vertices        " << surf.mesh.num_vertices() << " (" << surf.stats.edge_vertices
      << " on lattice edges, " << surf.stats.cell_vertices << " in cells)\n";
    o << "  triangles       " << surf.mesh.num_triangles() << "\n";
    o << "  components      " << t.components.size() << "\n";
    o << "  boundary loops  " << t.boundary_loops.size() << "\n";
    o << "  euler           " << t.euler << "\n";
    o << "  manifold " << (t.is_manifold() ? "yes" : "no") << ", oriented "
      << (t.is_oriented() ? "yes" : "no") << ", closed " << (t.is_closed() ? "yes" : "no")
      << ", disk " << (t.is_disk() ? "yes" : "no") << "\n";
    o << "  extracted in " << seconds_text(s->extract_seconds) << ", topology in "
      << seconds_text(s->topology_seconds) << " (" << threads << " threads)\n";
    const std::size_t shown =
        std::min(t.components.size(), static_cast<std::size_t>(max_components));
    if (shown > 0) {
      o << "  largest components (of " << t.components.size() << ", by triangles):\n";
      o << "       #   vertices  triangles  loops  euler  genus\n";
      for (std::size_t c = 0; c < shown; ++c) {
        const ComponentInfo& ci = t.components[c];
        char line[160];
        std::snprintf(line, sizeof line, "  %6zu %10u %10u %6u %6lld %6lld\n", c, ci.vertices,
                      ci.triangles, ci.boundary_loops, static_cast<long long>(ci.euler),
                      static_cast<long long>(ci.genus));
        o << line;
      }
    }
  }
  std::cout << o.str() << std::flush;
}

int run_info(const InfoArgs& a) {
  const ThreadLimit limit(a.threads);
  const Input in = load_input(a.input, a.raw);
  std::optional<double> iso;
  if (a.iso) iso = resolve_iso(in, a.iso, "info");
  const ValueStats st = compute_value_stats(*in.field, {1.0, 50.0, 99.0}, iso);
  std::optional<SurfaceSummary> surface;
  if (iso) {
    surface.emplace();
    const Stopwatch t1;
    surface->surface = extract_isosurface(*in.field, *iso);
    surface->extract_seconds = t1.seconds();
    const Stopwatch t2;
    surface->topology = analyze_topology(surface->surface.mesh);
    surface->topology_seconds = t2.seconds();
  }
  const SurfaceSummary* s = surface ? &*surface : nullptr;
  if (a.json)
    std::cout << info_json(in, st, s, iso.value_or(0.0), limit.threads(), a.components).dump(2)
              << std::endl;
  else
    print_text(in, st, s, iso.value_or(0.0), limit.threads(), a.components);
  return kExitOk;
}

}  // namespace

Subcommand add_info_command(CLI::App& root) {
  auto args = std::make_shared<InfoArgs>();
  CLI::App* sub = root.add_subcommand(
      "info",
      "Print a volume's header (dims, type, spacing, origin, source), value range, percentiles "
      "1/50/99 and a 16-bin histogram; with --iso, the isosurface's vertices, triangles, "
      "components, boundary loops, Euler characteristic and the genus of its largest "
      "components.");
  sub->add_option("INPUT", args->input, "Volume file or synthetic:NAME[:ARGS] (forms below)")
      ->required();
  sub->add_option("--iso", args->iso, "Isovalue T: the surface F = T, inside is F > T");
  add_raw_option(*sub, args->raw);
  add_threads_option(*sub, args->threads);
  sub->add_option("--components", args->components,
                  "How many of the largest components to list (default 5)")
      ->check(CLI::Range(0, 1 << 30));
  sub->add_flag("--json", args->json, "Print one JSON object instead of text");
  sub->footer(input_forms_help());
  return {sub, [args] { return run_info(*args); }};
}

}  // namespace isoparam::cli
