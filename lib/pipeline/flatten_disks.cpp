// The chain from a volume to parameterized, packed disks (charts.hpp: flatten_disks): the
// volume side (tunnels, extraction, smoothing, components), then the pieces
// (disks_pieces.cpp), the charts (disks_charts.cpp), the packing; the report's steps and
// JSON are in disks_report.cpp.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "disks_chain.hpp"
#include "isoparam/detail/timing.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"

namespace isoparam {

void DisksOptions::validate() const {
  validate_crop(crop, "disks");
  if (!mc.region.empty())
    throw InvalidInput("disks: set DisksOptions::crop, not mc.region (got region " +
                       mc.region.to_string() + ")");
  mc.validate();
  if (close_tunnels) tunnels.validate();
  if (close_handles) {
    if (close_tunnels)
      throw InvalidInput(
          "disks: close_tunnels and close_handles are both set; choose one (close_tunnels "
          "binarizes the volume at iso, close_handles keeps its grey values)");
    handles.validate();
  }
  if (smooth) shroud.validate();
  components.validate();
  if (!(min_piece_fraction >= 0.0 && min_piece_fraction < 1.0))
    throw InvalidInput("disks: min_piece_fraction must be in [0, 1), got " +
                       format_double(min_piece_fraction));
  cut_graph.validate();
  if (chart_vertices != 0 && chart_vertices < 64)
    throw InvalidInput("disks: chart_vertices must be 0 (never split) or >= 64, got " +
                       std::to_string(chart_vertices));
  param.validate();
  quality.validate();
  pack.validate();
}
namespace {

using detail::Clock;
using detail::num;
using detail::Piece;
using detail::seconds_since;

DisksResult flatten_disks_chain(const ScalarField& field, double iso, const DisksOptions& options) {
  if (!std::isfinite(iso))
    throw InvalidInput("disks: the isovalue must be finite, got " + num(iso));
  options.validate();
  const Clock::time_point t_start = Clock::now();
  Progress mon(options.progress);
  DisksResult res;
  res.input_description = field.describe();
  res.input_lattice = field.lattice();
  res.iso = iso;
  res.options = options;

  // Volume side: close tunnels in the mask.
  const ScalarField* src = &field;
  double ext_iso = iso;
  std::optional<Volume> closed;
  // The volume a closing works on: the field itself, or a dense copy of it.
  std::optional<Volume> dense;
  auto as_volume = [&]() -> const Volume& {
    if (const auto* v = dynamic_cast<const Volume*>(&field)) return *v;
    if (!dense) dense = materialize(field);
    return *dense;
  };
  if (options.close_tunnels) {
    Clock::time_point t0 = Clock::now();
    const Volume* vol = &as_volume();
    TunnelClosingOptions to = options.tunnels;
    to.iso = iso;
    to.mc = options.mc;
    if (options.max_bytes) to.mc.max_bytes = options.max_bytes;
    closed = close_tunnels(*vol, to, &res.tunnels);
    src = &*closed;
    ext_iso = 0.5;
    const TunnelClosingReport& tr = res.tunnels;
    res.steps.push_back(detail::close_tunnels_step(iso, to, tr));
    res.timings.close_tunnels = seconds_since(t0);
  }

  if (options.close_handles) {
    Clock::time_point t0 = Clock::now();
    const Volume* vol = &as_volume();
    HandleClosingOptions ho = options.handles;
    if (!options.crop.empty()) {
      // The crop (clamped to the lattice) and a margin of the balls' reach.
      const Box c = crop_region(options.crop, field.lattice(), "disks", field.describe());
      for (std::size_t a = 0; a < 3; ++a) {
        ho.region.lo[a] = std::max<std::int64_t>(0, c.lo[a] - ho.max_radius - 1);
        ho.region.hi[a] = std::min<std::int64_t>(field.lattice().dims[a], c.hi[a] + ho.max_radius + 1);
      }
    }
    closed = close_handles(*vol, iso, ho, &res.handles);
    src = &*closed;
    res.steps.push_back(detail::close_handles_step(iso, ho, res.handles));
    res.timings.close_handles = seconds_since(t0);
  }

  // Extract.
  Clock::time_point t0 = Clock::now();
  McOptions mc = options.mc;
  if (options.max_bytes) mc.max_bytes = options.max_bytes;
  const bool whole = options.crop.empty();
  if (!whole) mc.region = crop_region(options.crop, field.lattice(), "disks", field.describe());
  IsoSurface surface = extract_isosurface(*src, ext_iso, mc);
  res.timings.extract = seconds_since(t0);
  if (surface.mesh.triangles.empty())
    throw InvalidInput("disks: the surface of " + field.describe() + " at iso " + num(iso) +
                       (whole ? std::string() : " inside the crop " + mc.region.to_string()) +
                       " is empty; pick an isovalue inside the data range");
  res.steps.push_back(detail::extract_step(whole, mc.region, surface, ext_iso));

  if (options.smooth) {
    t0 = Clock::now();
    res.shroud = smooth_shroud(surface, options.shroud);
    res.timings.smooth = seconds_since(t0);
    const ShroudReport& sr = res.shroud;
    res.steps.push_back(detail::smooth_step(options.shroud.energy, sr));
  }

  t0 = Clock::now();
  res.topology = analyze_topology(surface.mesh, options.progress);
  const Topology& topo = res.topology;
  res.components = choose_components(surface, topo, options.components);
  res.timings.topology = seconds_since(t0);
  res.steps.push_back(detail::components_step(topo, res.components, options.components));

  // Per component: cuts, pieces, disks.
  t0 = Clock::now();
  std::vector<Piece> disks =
      detail::cut_into_disks(surface, topo, res.components, options, mon, res.steps);
  res.timings.cut = seconds_since(t0);
  if (disks.empty())
    throw TopologyError(
        "disks: no piece is left to flatten (every piece was below "
        "min_piece_fraction); lower it or choose other components");

  // Parameterize and measure each disk, the charts in parallel (each is independent; an
  // error is reported for the first failing chart in chart order), in rounds of halves.
  t0 = Clock::now();
  double quality_seconds = 0.0;
  res.charts = detail::chart_rounds(std::move(disks), options, mon, res.steps, quality_seconds);
  res.timings.parameterize = seconds_since(t0);
  res.timings.quality = quality_seconds;
  t0 = Clock::now();
  mon.report("pack", 0.0);
  res.packed = pack_charts(res.charts, options.pack);
  mon.done("pack");
  res.timings.pack = seconds_since(t0);
  res.timings.total = seconds_since(t_start);
  return res;
}

// The chain's stages name their own budget fields; the caller set DisksOptions::max_bytes.
DisksResult budgeted_chain(const ScalarField& field, double iso, const DisksOptions& options) {
  if (!options.max_bytes) return flatten_disks_chain(field, iso, options);
  try {
    return flatten_disks_chain(field, iso, options);
  } catch (const ResourceError& e) {
    std::string msg = e.what();
    for (const char* f :
         {"McOptions::max_bytes", "ParamOptions::max_bytes", "SolveControl::max_bytes"})
      for (std::size_t at = msg.find(f); at != std::string::npos; at = msg.find(f, at))
        msg.replace(at, std::strlen(f), "DisksOptions::max_bytes");
    const std::string crop = "FlattenOptions::crop";  // the budget's hint
    for (std::size_t at = msg.find(crop); at != std::string::npos; at = msg.find(crop, at))
      msg.replace(at, crop.size(), "DisksOptions::crop");
    throw ResourceError(msg);
  }
}
}  // namespace

DisksResult flatten_disks(const ScalarField& field, double iso, const DisksOptions& options) {
  if (!options.progress) return budgeted_chain(field, iso, options);
  DisksOptions o = options;
  // The charts are parameterized in parallel, each stage with its own throttle: one lock
  // keeps the caller's hook to one call at a time, as progress.hpp promises.
  const ProgressHook hook = [h = options.progress, m = std::make_shared<std::mutex>()](
                                std::string_view stage, double fraction) {
    const std::lock_guard lock(*m);
    return h(stage, fraction);
  };
  o.progress = hook;  // the chain's own reports go through the same lock
  o.mc.progress_hook = o.tunnels.mc.progress_hook = o.tunnels.progress_hook = hook;
  o.handles.progress_hook = hook;
  o.param.progress_hook = o.quality.progress_hook = o.cut_graph.progress_hook = hook;
  o.shroud.progress = [hook, old = options.shroud.progress](std::int64_t it, double e) {
    if (!hook("shroud", 0.0)) throw Cancelled("shroud: cancelled by the progress hook");
    return !old || old(it, e);
  };
  DisksResult r = budgeted_chain(field, iso, o);
  r.options.progress = {};  // the result keeps no caller state
  r.options.shroud.progress = options.shroud.progress;
  return r;
}

}  // namespace isoparam
