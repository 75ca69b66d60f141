// `isoparam flatten [INPUT] --iso T [--alpha A] [--boundary disk|square] [--solver NAME]
//   [--component K] [--crop x0:x1,y0:y1,z0:z1] [--threads N] -o OUT.obj [--report R.json]
//   [--svg P.svg] [--png P.png] [--pdf P.pdf]`: the paper's parameterization of a
// disk-shaped isosurface, and with --disks auto (or any of --cut-plane, --close-tunnels,
// --smooth) the whole chain from any isosurface to packed charts. With no INPUT: the
// paper's Example 1 (32^3) to example1.obj. The OBJ has v in world coordinates and one vt
// per v in the same order.
#include <charconv>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "cmd_disks_support.hpp"
#include "common.hpp"
#include "mpi_session.hpp"
#include "signals.hpp"
#include "isoparam/atomic_file.hpp"
#include "isoparam/error.hpp"
#include "isoparam/flatten.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/distance.hpp"
#include "isoparam/config.hpp"
#if ISOPARAM_WITH_VIZ
#include "isoparam/render.hpp"
#endif
#include "isoparam/resample.hpp"
#include "isoparam/solver.hpp"
#ifdef ISOPARAM_MPI
#include "isoparam/distributed.hpp"
#endif

#include <nlohmann/json.hpp>

namespace isoparam::cli {
namespace {

constexpr const char* kDefaultInput = "synthetic:example1";
constexpr const char* kDefaultOutput = "example1.obj";

struct FlattenArgs {
  std::string input;
  std::optional<double> iso;
  double alpha = 0.5;
  std::string boundary = "disk";
  std::string solver = "auto";
  std::string multigrid_smoother = "line-sweep";
  std::optional<std::string> multigrid_cycle;  // unset: the smoother's preset
  std::optional<int> multigrid_fine_pre;       // unset: the smoother's preset
  std::string multigrid_krylov = "bicgstab";
  std::string crop;
  std::string raw;
  std::string output;
  std::string report;
  std::string svg;
  std::string png;
  std::string pdf;
  double tolerance = 1e-10;
  std::int64_t max_iterations = 1'000'000;
  double max_seconds = 600.0;
  std::string max_bytes;  ///< "--max-bytes N[K|M|G|T]"
  int threads = 0;
  std::int64_t brick = 32;  ///< McOptions::brick (under mpirun also the slabs' granularity)
  bool distributed = false;  ///< the distributed flatten even on one rank
  std::string resample;      ///< "NxM": also resample the flattened surface on that grid
  std::string resample_out;  ///< grid mesh path (default: OUT with _grid before the extension)
  DiskCliOptions disk;
};

// Under mpirun with R > 1 ranks: the options the distributed flatten does not take, given.
void refuse_distributed(const CLI::App& sub, const DiskCliOptions& disk) {
  if (disk_chain_requested(disk))
    throw UsageError("flatten distributed (mpirun, " + std::to_string(mpi_ranks()) +
                     " ranks): the multi-chart chain (--disks, --cut-plane, --close-tunnels, "
                     "--close-handles, --smooth) runs in one process; run without mpirun, or "
                     "crop the volume (--crop) or pick a component (--component K) so the "
                     "surface is one disk");
  for (const char* o : {"--solver", "--multigrid-smoother", "--multigrid-cycle",
                        "--multigrid-fine-pre", "--multigrid-krylov", "--max-seconds"}) {
    if (!sub.get_option_no_throw(o) || sub.count(o) == 0) continue;
    const std::string why = std::string(o) == "--max-seconds"
                                ? "bound the solve with --max-iterations"
                                : "the solve is hypre's BoomerAMG inside GMRES; leave it out";
    throw UsageError("flatten distributed (mpirun, " + std::to_string(mpi_ranks()) +
                     " ranks): " + o + " is not supported distributed (" + why +
                     "); or run without mpirun (docs/distributed.md lists what is supported)");
  }
}

void write_text(const std::string& path, const std::string& text) {
  write_file_atomically(path, text, "report");
}

int run_flatten(FlattenArgs& a, const CLI::App& sub) {
  if (a.distributed && !mpi_started())
    throw UsageError("flatten: --distributed needs a build with -DISOPARAM_MPI=ON launched by "
                     "mpirun (e.g. mpirun -n 1 isoparam flatten --distributed ...)");
  const bool distributed = mpi_ranks() > 1 || a.distributed;
  if (distributed) refuse_distributed(sub, a.disk);
  const bool default_run = a.input.empty();
  const std::string input_spec = default_run ? kDefaultInput : a.input;
  std::string output = a.output;
  if (output.empty()) {
    if (!default_run) throw UsageError("flatten: -o OUT.obj is required when an INPUT is given");
    output = kDefaultOutput;
  }
  check_extension(output, {".obj", ".ply"}, "flatten: output");
  const std::string ext = lower_extension(output);
  if (!a.svg.empty()) check_extension(a.svg, {".svg"}, "flatten: --svg path");
  if (!a.png.empty()) check_extension(a.png, {".png"}, "flatten: --png path");
  if (!a.pdf.empty()) check_extension(a.pdf, {".pdf"}, "flatten: --pdf path");
  require_pictures("flatten", "--svg", a.svg);
  require_pictures("flatten", "--png", a.png);
  require_pictures("flatten", "--pdf", a.pdf);
  require_pictures("flatten", "--picture", a.disk.picture);

  const ThreadLimit limit(a.threads);
  const std::uint64_t budget = a.max_bytes.empty() ? 0 : parse_bytes(a.max_bytes, "--max-bytes");
  const Input in = load_input(input_spec, a.raw, budget);
  const double iso = resolve_iso(in, a.iso, "flatten");
  const Lattice& lat = in.field->lattice();

  FlattenOptions opt;
  opt.iso = iso;
  if (!a.crop.empty()) opt.crop = resolve_crop(a.crop, lat);
  opt.mc.brick = a.brick;
  opt.param.alpha = a.alpha;
  if (a.boundary == "disk") opt.param.boundary = BoundaryShape::Disk;
  else if (a.boundary == "square") opt.param.boundary = BoundaryShape::Square;
  else throw UsageError("flatten: --boundary must be disk or square, got '" + a.boundary + "'");
  opt.param.solver = parse_solver(a.solver);
  // A cycle or finest-level count not given follows the smoother's preset
  // (MultigridOptions{} for the line sweeps, gauss_seidel_v() for Gauss-Seidel).
  MultigridOptions preset;
  if (a.multigrid_smoother == "gauss-seidel")
    preset = MultigridOptions::gauss_seidel_v();
  else if (a.multigrid_smoother != "line-sweep")
    throw InvalidInput("--multigrid-smoother: '" + a.multigrid_smoother +
                       "' is not line-sweep or gauss-seidel");
  opt.param.multigrid_smoother = preset.smoother;
  opt.param.multigrid_cycle = preset.cycle;
  if (a.multigrid_cycle) {
    if (*a.multigrid_cycle == "v")
      opt.param.multigrid_cycle = MultigridCycle::V;
    else if (*a.multigrid_cycle == "w")
      opt.param.multigrid_cycle = MultigridCycle::W;
    else if (*a.multigrid_cycle == "k")
      opt.param.multigrid_cycle = MultigridCycle::K;
    else
      throw InvalidInput("--multigrid-cycle: '" + *a.multigrid_cycle + "' is not v, w or k");
  }
  opt.param.multigrid_fine_pre_sweeps = a.multigrid_fine_pre.value_or(preset.fine_pre_sweeps);
  if (a.multigrid_krylov == "gcr")
    opt.param.multigrid_krylov = MultigridKrylov::Gcr;
  else if (a.multigrid_krylov == "bicgstab")
    opt.param.multigrid_krylov = MultigridKrylov::Bicgstab;
  else
    throw InvalidInput("--multigrid-krylov: '" + a.multigrid_krylov + "' is not gcr or bicgstab");
  opt.param.tolerance = a.tolerance;
  opt.param.max_iterations = a.max_iterations;
  opt.param.max_seconds = a.max_seconds;
  opt.max_bytes = budget;
  opt.progress = cancel_on_signal();
  opt.mc.progress_hook = opt.progress;  // for the disks chain, which reads the stage options
  opt.param.progress_hook = opt.progress;

  if (disk_chain_requested(a.disk)) {
    if (!a.svg.empty() || !a.png.empty() || !a.pdf.empty())
      throw UsageError(
          "flatten: with --disks, draw the packed charts with --picture P.svg|P.png|P.pdf");
    DisksOptions d = make_disks_options(a.disk, opt.crop, opt.param, opt.mc);
    d.progress = opt.progress;
    d.max_bytes = opt.max_bytes;
    return run_disks(*in.field, iso, d, a.disk, output, a.report, std::cout);
  }
  if (a.disk.component_given) {
    const std::string& c = a.disk.component;
    if (c != "largest") {
      std::uint32_t k = 0;
      const auto r = std::from_chars(c.data(), c.data() + c.size(), k);
      if (r.ec != std::errc() || r.ptr != c.data() + c.size())
        throw UsageError("flatten: --component '" + c +
                         "' needs --disks auto (without it, give an index K, largest first)");
      opt.component = k;
    } else {
      opt.component = 0;
    }
  }

  std::optional<std::pair<std::uint32_t, std::uint32_t>> grid_size;
  std::string grid_path = a.resample_out;
  if (!a.resample.empty()) {
    grid_size = parse_grid_size(a.resample, "flatten: --resample", false);
    if (grid_path.empty()) {
      const std::filesystem::path o(output);
      grid_path = (o.parent_path() / (o.stem().string() + "_grid" + o.extension().string())).string();
    }
    check_extension(grid_path, {".obj", ".ply"}, "flatten: --resample-out");
  }

  // Under mpirun a binary PLY without pictures or resampling is written by every rank at
  // its offsets (write_ply_distributed); the other outputs need the whole surface on rank 0.
  const bool in_place =
      distributed && ext == ".ply" && a.svg.empty() && a.png.empty() && a.pdf.empty() && !grid_size;
  std::uint64_t out_vertices = 0;
#ifdef ISOPARAM_MPI
  std::vector<RankReport> rank_reports;
  DistributedMesh part;
  FlattenResult res;
  Stopwatch t_write;
  if (distributed) {
    // --max-bytes only chooses to stream the volume (each rank reads its slab from the
    // file); the stages' budgets are one process's. The signal hook is polled by every
    // rank at the same points (FlattenOptions::progress), the stages' own hooks are not.
    opt.max_bytes = 0;
    opt.mc.progress_hook = {};
    opt.param.progress_hook = {};
    try {
      res = flatten_distributed(MPI_COMM_WORLD, *in.field, opt, &rank_reports, 0,
                                in_place ? &part : nullptr);
      t_write = Stopwatch();
      if (in_place) {
        DistributedWriteOptions wo;
        wo.progress_hook = opt.progress;
        write_ply_distributed(MPI_COMM_WORLD, part, output, wo);
      }
    } catch (const Cancelled&) {
      adopt_job_signal();  // every rank exits with the signal some rank received
      throw;
    }
    if (in_place) {
      out_vertices = part.global_vertices;
      part.positions = {};  // the counts stay, for the report
      part.tags = {};
      part.uv = {};
      part.triangles = {};
    }
    if (mpi_rank() != 0) return res.solve.converged ? kExitOk : kExitFailure;
  } else {
    res = flatten(*in.field, opt);
  }
#else
  const FlattenResult res = flatten(*in.field, opt);
  const Stopwatch t_write;
#endif

  if (!in_place) {
    MeshWriteOptions w;
    w.progress_hook = opt.progress;
    w.uv = res.uv;
    if (ext == ".ply") w.tags = res.surface.tags;
    write_mesh(res.surface.mesh, output, w);
    out_vertices = res.surface.mesh.num_vertices();
  }
#if ISOPARAM_WITH_VIZ
  if (!a.svg.empty() || !a.png.empty() || !a.pdf.empty()) {
    const DomainLines lines = domain_lines(res.surface.mesh, res.surface.tags);
    if (!a.svg.empty()) write_domain_svg(res.surface.mesh, res.uv, lines, a.svg);
    if (!a.png.empty()) write_domain_png(res.surface.mesh, res.uv, lines, a.png);
    if (!a.pdf.empty()) write_domain_pdf(res.surface.mesh, res.uv, lines, a.pdf);
  }
#endif
  std::string report = res.report_json();
#ifdef ISOPARAM_MPI
  if (distributed) report = distributed_report_json(res, rank_reports, in_place ? &part : nullptr);
#endif
  std::string resample_line;
  if (grid_size) {
    const Stopwatch t_resample;
    ResampleOptions ro;
    ro.rows = grid_size->first;
    ro.cols = grid_size->second;
    ro.progress_hook = opt.progress;
    const ResampledGrid grid = resample(res.surface.mesh, res.uv, ro);
    write_grid_mesh(grid, grid_path);
    nlohmann::ordered_json rj;
    rj["rows"] = ro.rows;
    rj["cols"] = ro.cols;
    rj["grid"] = grid_path;
    rj["inside"] = grid.inside_count;
    rj["outside"] = grid.outside_count;
    std::ostringstream line;
    line << "  resample  " << ro.rows << " x " << ro.cols << " grid -> " << grid_path << ": "
         << grid.inside_count << " points inside the domain";
    if (!grid_quads(grid).empty()) {
      const DistanceReport d = surface_distance(grid_mesh(grid), res.surface.mesh);
      rj["hausdorff"] = d.hausdorff;
      rj["rms"] = d.rms;
      line << ", Hausdorff " << num(d.hausdorff) << ", RMS " << num(d.rms) << " (world units)";
    } else {
      rj["hausdorff"] = nullptr;
      rj["rms"] = nullptr;
    }
    rj["seconds"] = t_resample.seconds();
    line << " (" << seconds_text(t_resample.seconds()) << ")\n";
    resample_line = line.str();
    auto j = nlohmann::ordered_json::parse(report);
    j["resample"] = rj;
    report = j.dump(2);
  }
  if (!a.report.empty()) write_text(a.report, report + "\n");
  const double write_seconds = t_write.seconds();

  const auto& s = res.solve;
  std::ostringstream o;
  o << "isoparam flatten: " << in.spec << " -> " << output << "\n";
  o << "  input     " << in.field->describe() << ", " << dims_text(lat.dims) << " points, iso "
    << num(iso) << (a.iso ? "" : " (documented isovalue)") << "\n";
  o << "  surface   " << res.topology.vertices << " vertices, " << res.topology.triangles
    << " triangles, " << res.topology.components.size() << " component(s); flattened component "
    << res.component << ": " << out_vertices << " vertices, "
    << res.boundary.size() << " on its boundary, " << res.unknowns << " unknowns\n";
  o << "  map       alpha " << num(a.alpha) << ", boundary " << a.boundary << ", solver "
    << s.solver << ": " << s.iterations << " iterations, relative residual "
    << num(s.relative_residual) << ", " << to_string(s.status) << " ("
    << seconds_text(s.setup_seconds + s.solve_seconds) << ")\n";
  o << "  quality   " << res.quality.flipped << " flipped, " << res.quality.degenerate
    << " degenerate triangles\n";
  o << resample_line;
  if (distributed)
    o << "  ranks     " << mpi_ranks() << " (mpirun), " << limit.threads() << " threads each";
  else
    o << "  threads   " << limit.threads();
  o << "; total " << seconds_text(res.timings.total)
    << " + writing " << seconds_text(write_seconds) << "\n";
  o << "  wrote     " << output << (a.report.empty() ? "" : ", " + a.report)
    << (a.svg.empty() ? "" : ", " + a.svg) << (a.png.empty() ? "" : ", " + a.png)
    << (a.pdf.empty() ? "" : ", " + a.pdf) << "\n";
  std::cout << o.str() << std::flush;
  return s.converged ? kExitOk : kExitFailure;
}

}  // namespace

Subcommand add_flatten_command(CLI::App& root) {
  auto args = std::make_shared<FlattenArgs>();
  CLI::App* sub = root.add_subcommand(
      "flatten",
      "Parameterize the isosurface F = T onto the unit disk or square (Nielson, Lee & Zhang "
      "2004): the boundary by eq. (1), the interior by system (6) over the 4*-network. The "
      "surface must be a disk (one component, one boundary loop, euler 1): pick a component "
      "with --component K, crop with --crop, or let --disks auto cut it into disks. With no "
      "INPUT: the paper's Example 1 to example1.obj.");
  sub->add_option("INPUT", args->input, "Volume file or synthetic:NAME[:ARGS]; default synthetic:example1");
  sub->add_option("--iso", args->iso, "Isovalue T (required for files)");
  sub->add_option("--alpha", args->alpha,
                  "Exponent of eq. (1): 0 uniform, 0.5 centripetal (default), 1 chord length; any real");
  sub->add_option("--boundary", args->boundary, "disk (default) or square");
  sub->add_option("--solver", args->solver,
                  "auto (default), direct, multigrid, sweep (the paper's line sweeps), cgnr, lsq5");
  sub->add_option("--multigrid-smoother", args->multigrid_smoother,
                  "Finest-level smoother of the multigrid solver: line-sweep (default: the "
                  "paper's red/black line sweeps; flat iteration counts) or gauss-seidel "
                  "(block Gauss-Seidel)");
  sub->add_option("--multigrid-cycle", args->multigrid_cycle,
                  "Cycle of the multigrid solver: v (one coarse visit), w (two) or k (Notay's "
                  "K-cycle); default w with line-sweep, v with gauss-seidel");
  sub->add_option("--multigrid-fine-pre", args->multigrid_fine_pre,
                  "Smoothing steps before the coarse correction on the finest level: -1 (one, "
                  "as on every level) or 0..16; default 0 with line-sweep (one sweep after the "
                  "coarse correction), -1 with gauss-seidel")
      ->check(CLI::Range(-1, 16));
  sub->add_option("--multigrid-krylov", args->multigrid_krylov,
                  "Krylov method around the multigrid's V- or W-cycle: bicgstab (default: two "
                  "cycles per iteration) or gcr (one; it can stall on ill-conditioned systems, "
                  "alpha 2); the K-cycle always has GCR");
  add_crop_option(*sub, args->crop);
  add_raw_option(*sub, args->raw);
  add_max_bytes_option(*sub, args->max_bytes);
  add_threads_option(*sub, args->threads);
  sub->add_option("--brick", args->brick,
                  "Marching cubes brick edge in cells, the unit of parallel work (default 32; "
                  "the surface is the same for any value). Under mpirun the ranks own slabs "
                  "of whole brick layers along z: a smaller brick balances small volumes")
      ->check(CLI::Range(2, 1024));
  sub->add_flag("--distributed", args->distributed,
                "Under mpirun: the distributed flatten (hypre's BoomerAMG) also on one rank, to "
                "compare with the one-process flatten; with more ranks it is implied");
  sub->add_option("-o,--output", args->output,
                  "OUT.obj (v world, one vt per v, f a/a b/b c/c) or OUT.ply (with u, v and tags)");
  sub->add_option("--report", args->report, "Write the JSON report here");
  sub->add_option("--svg", args->svg, "Picture of the parameter domain with the 4*-network (SVG)");
  sub->add_option("--png", args->png, "The same picture as PNG");
  sub->add_option("--pdf", args->pdf, "The same picture as PDF");
  sub->add_option("--tolerance", args->tolerance, "Relative residual to reach (default 1e-10)");
  sub->add_option("--max-iterations", args->max_iterations, "Iteration cap of iterative solvers");
  sub->add_option("--max-seconds", args->max_seconds, "Time cap of the solve");
  sub->add_option("--resample", args->resample,
                  "Also resample the flattened surface on an NxM grid of the parameter domain "
                  "(see 'isoparam resample'); distances go in the report");
  sub->add_option("--resample-out", args->resample_out,
                  "Grid mesh for --resample (default: OUT_grid.obj next to OUT)");
  add_disk_options(*sub, args->disk);
  sub->footer(input_forms_help());
  return {sub, [args, sub] { return run_flatten(*args, *sub); }};
}

}  // namespace isoparam::cli
