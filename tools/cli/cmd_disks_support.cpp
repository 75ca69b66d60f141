// The disk-chain flags of `isoparam flatten` and their run (cmd_disks_support.hpp).
#include "cmd_disks_support.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <sstream>

#include "common.hpp"
#include "isoparam/atomic_file.hpp"
#include "isoparam/config.hpp"
#include "isoparam/error.hpp"
#if ISOPARAM_WITH_VIZ
#include "isoparam/pictures.hpp"
#endif

namespace isoparam::cli {

void add_disk_options(CLI::App& cmd, DiskCliOptions& out) {
  const std::string group = "Disks (any surface to parameterized charts)";
  cmd.add_option("--disks", out.disks,
                 "'auto': run the whole chain: choose components (--component), cut along "
                 "--cut-plane planes, cut closed genus-0 pieces in two at the middle lattice "
                 "plane across their shortest side, cut handles and join extra boundary loops "
                 "with a shortest cut graph of 4*-network edges, parameterize every disk, pack "
                 "all charts into one OBJ (vt in the unit square, one vt per v) and report "
                 "each chart (vertices, boundary_loops, euler, quality) and every step")
      ->check(CLI::IsMember({"auto"}))
      ->group(group);
  if (!cmd.get_option_no_throw("--component")) {
    cmd.add_option_function<std::string>(
           "--component",
           [&out](const std::string& v) {
             out.component = v;
             out.component_given = true;
           },
           "Which components: K (index, largest first by triangles), 'largest' (default), "
           "'rank:K' (K-th largest by area), 'seed:I,J,K' (the surface around that lattice "
           "point), 'all' (every component with >= 1% of the largest's area)")
        ->group(group);
  }
  cmd.add_option("--cut-plane", out.cut_planes,
                 "Cut along a plane (repeatable, applied in order): x=I, y=J or z=K cuts along "
                 "that lattice plane's 4*-network lines (two hemispheres: --cut-plane x=90 on "
                 "the brain mask); n=A,B,C:D cuts along the network edges nearest the plane "
                 "A x + B y + C z = D (world units)")
      ->group(group);
  cmd.add_flag("--close-tunnels", out.close_tunnels,
               "Before extraction, close tunnels of the mask F > iso: morphological closings "
               "by balls of radius 1.."
               "--close-radius propose voxels; only connected sets that remove a handle are "
               "added, smallest first, within --close-budget; the mask is then extracted at 0.5")
      ->group(group);
  cmd.add_option("--close-radius", out.close_radius, "Largest closing radius in voxels (default 4)")
      ->check(CLI::Range(1, 64))
      ->group(group);
  cmd.add_option("--close-budget", out.close_fraction,
                 "Most voxels --close-tunnels may add, as a fraction of the inside voxels "
                 "(default 0.01)")
      ->check(CLI::Range(0.0, 1.0))
      ->group(group);
  cmd.add_flag("--close-handles", out.close_handles,
               "Before extraction, close small handles of the grey-value level set: tunnels "
               "of F > iso are filled and bridges carved where closings by balls of radius "
               "1..--handles-radius remove a handle, smallest first within --handles-budget; "
               "those voxels get the grey closing (opening) of the field, all others keep "
               "their values, and the volume is extracted at the same iso. Fewer handles: "
               "shorter cut graphs, less of each chart on its boundary")
      ->group(group);
  cmd.add_option("--handles-radius", out.handles_radius,
                 "Largest ball radius of --close-handles in voxels (default 2)")
      ->check(CLI::Range(1, 16))
      ->group(group);
  cmd.add_option("--handles-budget", out.handles_fraction,
                 "Most voxels --close-handles may change, as a fraction of the voxels F > iso "
                 "(default 0.01)")
      ->check(CLI::Range(0.0, 1.0))
      ->group(group);
  cmd.add_option("--handles-max-set", out.handles_max_set,
                 "Leave alone a connected set of proposed voxels larger than N, such as a "
                 "narrow fold that a closing would fill whole (default 32; 0: no bound)")
      ->check(CLI::Range(0, 1 << 30))
      ->group(group);
  cmd.add_flag("--smooth", out.smooth,
               "Shroud smoothing: move each vertex along its own lattice edge (tags kept) to "
               "lower a smoothness energy (exact coordinate steps over a colouring, parallel, "
               "monotone; t kept in [0.1, 0.9]); for binary masks at 0.5, whose vertices all "
               "sit at edge midpoints")
      ->group(group);
  cmd.add_option("--smooth-energy", out.smooth_energy,
                 "umbrella (sum over vertices of |p - mean of its neighbours|^2, default) or "
                 "membrane (sum of squared edge lengths)")
      ->check(CLI::IsMember({"membrane", "umbrella"}))
      ->group(group);
  cmd.add_option("--smooth-iterations", out.smooth_iterations,
                 "Most smoothing iterations (default 100)")
      ->check(CLI::Range(0, 100000))
      ->group(group);
  cmd.add_option("--min-piece", out.min_piece,
                 "Drop pieces below this fraction of their component's area after the cuts "
                 "(default 0.002)")
      ->check(CLI::Range(0.0, 0.999))
      ->group(group);
  cmd.add_option("--chart-vertices", out.chart_vertices,
                 "Split a piece with handles or several boundary loops and more than N vertices "
                 "into compact regions of about N vertices (geodesic Voronoi cells along the "
                 "4*-network), each opened by its own short cut graph: one chart per region "
                 "(default 15000; 0: one disk per piece)")
      ->check(CLI::Range(0, 1 << 30))
      ->group(group);
  cmd.add_option("--max-chart-splits", out.max_chart_splits,
                 "Halve a chart whose map has flipped or degenerate uv triangles and flatten the "
                 "halves again, at most N times along a chain of halves (default 16; 0: never)")
      ->check(CLI::Range(0, 64))
      ->group(group);
  cmd.add_flag("--no-auto-cut", out.no_auto_cut,
               "Do not cut closed genus-0 pieces at their middle plane (they are then an error)")
      ->group(group);
  cmd.add_flag("--no-cut-graph", out.no_cut_graph,
               "Do not cut handles or join boundary loops (a piece that is not a disk is an "
               "error)")
      ->group(group);
  cmd.add_option(
         "--picture,--charts-picture", out.picture,
         "Write the packed parameter domain of all charts as .svg, .png or .pdf (the 4*-network "
         "lines of every chart, flipped triangles in red; above 20000 triangles without "
         "the triangulation, on a larger canvas)")
      ->group(group);
}

bool disk_chain_requested(const DiskCliOptions& o) {
  return o.disks == "auto" || !o.cut_planes.empty() || o.close_tunnels || o.close_handles ||
         o.smooth;
}

DisksOptions make_disks_options(const DiskCliOptions& o, const Box& crop, const ParamOptions& param,
                                const McOptions& mc) {
  DisksOptions d;
  d.crop = crop;
  d.mc = mc;
  d.mc.region = Box{};
  d.param = param;
  try {
    d.components = parse_component_choice(o.component);
    for (const std::string& c : o.cut_planes) d.cuts.push_back(parse_plane_cut(c));
  } catch (const InvalidInput& e) {
    throw UsageError(e.what());
  }
  d.close_tunnels = o.close_tunnels;
  d.tunnels.max_radius = o.close_radius;
  d.tunnels.max_changed_fraction = o.close_fraction;
  if (o.close_tunnels && o.close_handles)
    throw UsageError(
        "--close-tunnels and --close-handles: choose one (--close-tunnels binarizes the "
        "volume at iso, --close-handles keeps its grey values)");
  d.close_handles = o.close_handles;
  d.handles.max_radius = o.handles_radius;
  d.handles.max_changed_fraction = o.handles_fraction;
  d.handles.max_set_voxels = static_cast<std::uint64_t>(o.handles_max_set);
  d.smooth = o.smooth;
  if (o.smooth_energy == "membrane")
    d.shroud.energy = ShroudEnergy::Membrane;
  else if (o.smooth_energy == "umbrella")
    d.shroud.energy = ShroudEnergy::Umbrella;
  else
    throw UsageError("--smooth-energy '" + o.smooth_energy + "': expected membrane or umbrella");
  d.shroud.max_iterations = o.smooth_iterations;
  d.min_piece_fraction = o.min_piece;
  if (o.chart_vertices != 0 && o.chart_vertices < 64)
    throw UsageError("--chart-vertices " + std::to_string(o.chart_vertices) +
                     ": give 0 (one disk per piece) or at least 64");
  d.chart_vertices = static_cast<std::uint32_t>(o.chart_vertices);
  d.max_chart_splits = static_cast<std::uint32_t>(o.max_chart_splits);
  d.auto_cut_closed = !o.no_auto_cut;
  d.cut_handles = !o.no_cut_graph;
  return d;
}

int run_disks(const ScalarField& field, double iso, const DisksOptions& options,
              const DiskCliOptions& cli, const std::string& mesh_path,
              const std::string& report_path, std::ostream& log) {
  const Stopwatch total;
  const DisksResult r = flatten_disks(field, iso, options);
  double write_seconds = 0;
  const Stopwatch tw;
  if (!mesh_path.empty()) write_charts_mesh(r.packed, mesh_path);
#if ISOPARAM_WITH_VIZ
  if (!cli.picture.empty()) {
    // Dense meshes: the network lines alone, thinner, on a larger canvas (the triangulation
    // would cover the picture).
    DomainPictureOptions po;
    const std::size_t nt = r.packed.mesh.num_triangles();
    if (nt > 20000) {
      po.draw_triangulation = false;
      po.size = nt > 100000 ? 2048 : 1536;
      po.line_width = 0.6;
    }
    write_charts_picture(r.packed, cli.picture, po);
  }
#else
  require_pictures("flatten", "--picture", cli.picture);  // checked before the chain too
#endif
  if (!report_path.empty()) {
    write_file_atomically(report_path, r.report_json() + "\n", "report");
  }
  write_seconds = tw.seconds();

  std::ostringstream o;
  o << "isoparam flatten (disks): " << field.describe() << " at iso " << num(iso) << "\n";
  for (const DisksStep& s : r.steps)
    if (s.action != "parameterize")
      o << "  " << s.action << "  " << s.target << ": " << s.detail << "\n";
  std::uint64_t flipped = 0, degenerate = 0;
  double max_share = 0.0;
  for (const Chart& c : r.charts) {
    flipped += c.quality.flipped;
    degenerate += c.quality.degenerate_uv;
    max_share = std::max(max_share, c.boundary_share());
    o << "  chart     " << c.name << ": " << c.surface.mesh.num_vertices() << " vertices ("
      << c.boundary.size() << " on the boundary, " << num(100.0 * c.boundary_share()) << "%), "
      << c.boundary_loops << " boundary loop, euler " << c.euler << ", " << c.solve.solver << ' '
      << c.solve.status << " (" << c.solve.iterations << " iterations), " << c.quality.flipped
      << " flipped, " << c.quality.degenerate_uv << " degenerate in uv\n";
  }
  o << "  charts    " << r.charts.size() << " charts packed into the unit square (fill "
    << num(r.packed.fill) << "), " << flipped << " flipped and " << degenerate
    << " degenerate uv triangles in all, boundary share at most " << num(100.0 * max_share)
    << "%\n";
  o << "  time      " << seconds_text(r.timings.total) << " (extract "
    << seconds_text(r.timings.extract) << ", cut " << seconds_text(r.timings.cut)
    << ", parameterize " << seconds_text(r.timings.parameterize) << "), writing "
    << seconds_text(write_seconds) << ", total " << seconds_text(total.seconds()) << "\n";
  if (!mesh_path.empty()) o << "  wrote     " << mesh_path << "\n";
  if (!cli.picture.empty()) o << "  wrote     " << cli.picture << "\n";
  if (!report_path.empty()) o << "  wrote     " << report_path << "\n";
  // As for one disk (cmd_flatten): the output is written, and a solve short of its
  // tolerance makes the run fail, so that scripts do not take that uv for a converged one.
  const std::size_t unconverged = r.unconverged_charts();
  if (unconverged > 0) {
    o << "  solve     " << unconverged << " of " << r.charts.size()
      << " charts did not reach the tolerance:";
    std::size_t named = 0;
    for (const Chart& c : r.charts)
      if (!c.solve.converged && named++ < 8)
        o << (named > 1 ? "; " : " ") << c.name << " (" << to_string(c.solve.status) << ")";
    if (unconverged > 8) o << "; ...";
    o << " (raise --max-iterations or --max-seconds, or see the report)\n";
  }
  log << o.str() << std::flush;
  return unconverged == 0 ? kExitOk : kExitFailure;
}

}  // namespace isoparam::cli
