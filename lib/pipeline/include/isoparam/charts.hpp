#pragma once
// Several disks of one surface, parameterized and written out together, and the whole chain
// from a volume to those disks.
//
// flatten_disks(field, iso, options):
//   [close tunnels in the mask] -> extract (crop) -> [shroud smoothing] -> topology
//   -> choose components -> per component: [plane cuts] -> pieces (components of the cut)
//   -> small pieces dropped -> closed spheres cut in two along a lattice plane (auto)
//   -> large pieces with handles or extra loops split into compact regions
//   -> cut graph (handles, extra boundary loops) -> one disk per piece
//   -> parameterize each disk (charts in parallel; an iterative solution that flips
//      triangles is redone exactly; a chart that still has flipped or degenerate uv
//      triangles is split in two and redone) -> quality each -> pack the charts into the
//      unit square.
// Every step is recorded in the result's `steps`, in order. Tunnels are closed in the whole
// volume (before the crop); the chain is deterministic for any number of threads.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "isoparam/disks.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/parameterize.hpp"
#include "isoparam/quality.hpp"
#include "isoparam/shroud.hpp"
#include "isoparam/topology.hpp"
#include "isoparam/volume.hpp"

namespace isoparam {

/// One parameterized disk.
struct Chart {
  /// Where it came from: "component 0", "component 0, x < 90", "component 1, x > 31 #2"
  /// (the second piece on that side).
  std::string name;
  IsoSurface surface;
  std::vector<Vec2> uv;                 ///< in the chart's own domain (unit disk or square)
  std::vector<std::uint32_t> boundary;  ///< the boundary loop, in order
  std::uint64_t unknowns = 0;
  SolveReport solve;
  QualityReport quality;
  std::uint32_t boundary_loops = 0;
  std::int64_t euler = 0;
  double area = 0.0;  ///< 3-D area
  std::uint32_t splits = 0;  ///< times its piece was halved because of flips (max_chart_splits)
  /// Vertices the local repair moved off the solution of (6) (max_repair_rounds).
  std::uint64_t repaired_vertices = 0;
  /// boundary.size() / vertices.
  double boundary_share() const {
    return surface.mesh.num_vertices() ? static_cast<double>(boundary.size()) /
                                             static_cast<double>(surface.mesh.num_vertices())
                                       : 0.0;
  }
};

struct PackOptions {
  /// Gap between charts and around them, as a fraction of the unit square's side; [0, 0.2).
  double gap = 0.01;
  /// Scale each chart's uv by sqrt(3-D area / uv area), so all charts get about the same
  /// texel density; otherwise every chart keeps its own uv scale.
  bool equal_density = true;
  void validate() const;
};

/// Where a chart's uv went: packed = offset + scale * (uv - uv_min).
struct ChartPlacement {
  double scale = 1.0;
  Vec2 uv_min{0, 0};
  Vec2 offset{0, 0};
  Vec2 size{0, 0};  ///< of its box in the unit square
};

/// All charts as one mesh, with per-vertex uv packed into [0, 1]^2 without overlap.
struct PackedCharts {
  TriMesh mesh;
  MeshArray<VertexTag> tags;
  std::vector<Vec2> uv;
  std::vector<std::uint32_t> vertex_offset;    ///< chart c: vertices [off[c], off[c+1])
  std::vector<std::uint32_t> triangle_offset;  ///< chart c: triangles [off[c], off[c+1])
  std::vector<ChartPlacement> placements;
  double fill = 0.0;  ///< sum of the chart boxes' areas / unit square
};

/// Shelf packing of the charts' uv bounding boxes (tallest first, several shelf widths tried,
/// the layout with the smallest side kept), scaled as a whole to fit the unit square. Uniform
/// scale and translation only, so each chart's flipped triangles and distortion are
/// unchanged. Throws InvalidInput for no charts or a chart whose uv does not match it.
PackedCharts pack_charts(std::span<const Chart> charts, const PackOptions& options = {});

/// The packed mesh as OBJ (v, one vt per v, f) or PLY (with tags and uv), by extension.
void write_charts_mesh(const PackedCharts& packed, const std::string& path, bool binary_ply = true);

/// A step of the chain, for the report.
struct DisksStep {
  std::string action;  ///< "close_tunnels", "close_handles", "extract", "smooth", "components", "cut_plane",
                       ///< "drop_piece", "auto_cut", "split_regions", "cut_graph", "disk",
                       ///< "resolve_exact", "repair", "split_chart", "parameterize"
  std::string target;  ///< what it acted on ("component 0", "component 0, x = 90 side 1")
  std::string detail;  ///< one line, what it did
  std::vector<std::pair<std::string, double>> numbers;  ///< its figures, by name
};

struct DisksOptions {
  Box crop{};      ///< half-open lattice box to extract from (empty: the whole lattice)
  McOptions mc{};  ///< mc.region must stay empty (use crop)
  bool close_tunnels = false;
  TunnelClosingOptions tunnels{};  ///< tunnels.iso is set to the chain's iso
  /// Before extraction, close small handles of the grey-value level set (close_handles:
  /// fill tunnels and carve bridges up to handles.max_radius voxels, changing field values
  /// only there; the volume is then extracted at the same iso). Fewer handles make shorter
  /// cut graphs and charts with less of their vertices on the boundary. Not together with
  /// close_tunnels (which binarizes the volume).
  bool close_handles = false;
  HandleClosingOptions handles{};  ///< handles.region is set from the crop
  bool smooth = false;
  ShroudOptions shroud{};
  ComponentChoice components{};
  std::vector<PlaneCut> cuts{};  ///< applied in order to every chosen component
  /// Pieces (after the cuts) with less than this fraction of their component's area are
  /// dropped (reported); in [0, 1).
  double min_piece_fraction = 0.002;
  /// A closed genus-0 piece is cut in two along the lattice plane through the middle of its
  /// bounding box across its shortest side (the two halves are the shallowest); if false,
  /// such a piece is an error.
  bool auto_cut_closed = true;
  /// Cut handles and join extra boundary loops with a cut graph; if false, a piece that is
  /// not a disk is an error.
  bool cut_handles = true;
  CutGraphOptions cut_graph{};
  ParamOptions param{};
  /// A piece that needs a cut graph (handles or several boundary loops) and has more than
  /// this many vertices is first split into compact regions of about this many vertices
  /// (partition_regions: geodesic Voronoi cells of farthest-point seeds, along network
  /// edges), and each region is opened by its own, short cut graph. One disk for a noisy
  /// surface with hundreds of small handles would put a quarter of its vertices on the
  /// boundary and squeeze the interior into slivers; a region holds few handles and its
  /// border is short against its area. 0: never split (one disk per piece). >= 64 else.
  std::uint32_t chart_vertices = 15000;
  /// A chart whose parameterization still has flipped triangles or triangles degenerate in
  /// uv (QualityReport::degenerate_uv, nonfinite) is split in two (two regions, as above),
  /// each half opened and parameterized again, at most this many times along any chain of
  /// halves. A small enough chart always flattens cleanly (a convex-combination map of a
  /// disk onto a circle embeds up to round-off, and the crowding that round-off spoils
  /// grows with the chart), so the split stops at clean charts; what is left after the last
  /// split is reported per chart. 0: never split.
  std::uint32_t max_chart_splits = 16;
  /// Before halving, a chart with flipped or degenerate uv triangles is repaired locally:
  /// the vertices within R mesh rings of those triangles (R = 1, 2, 4, ... for at most this
  /// many rounds; the chart's boundary stays) are placed at the mean of their mesh
  /// neighbours (relax_uv), a convex combination over the triangulation itself. A
  /// sub-network that meets the rest of its chart at two vertices only is mapped by (6)
  /// onto the segment between them (zero-area triangles in exact arithmetic), and the mesh
  /// edges that (6) does not use open it up; a residual flip goes the same way.
  std::uint32_t max_repair_rounds = 4;
  /// A chart whose solve (by an iterative solver) left flipped or degenerate uv triangles
  /// is solved again by the direct sparse LU, and the exact solution is kept if it has
  /// fewer. Real surfaces cut into disks have uv triangles far below 1e-10 of the mean area
  /// (deep folds crowd towards a point), and an iterative solution to a relative residual
  /// of 1e-10 can flip some of them where the exact one flips none (seen on the brain
  /// mask's hemispheres with the multigrid solver). Only charts up to exact_max_unknowns
  /// are re-solved (the LU grows like unknowns^1.5); larger ones are split instead.
  bool exact_if_flipped = true;
  std::uint64_t exact_max_unknowns = 200'000;
  QualityOptions quality{};
  PackOptions pack{};
  /// Progress and cancellation of the whole chain (progress.hpp): when set, it replaces the
  /// progress_hook of mc, tunnels, param, quality and cut_graph, and the shroud's callback
  /// (stage "shroud"), and the chain reports its own steps ("topology", "cut", "regions",
  /// "charts", "pack"); false makes flatten_disks() throw Cancelled.
  ProgressHook progress{};
  /// Memory budget of the whole chain in bytes (0: none). The extractions (the surface's and
  /// the tunnel closing's) are checked against it; then each round of charts shares what is
  /// left once the pieces are held, each chart in proportion to its vertices, as the budget
  /// of its parameterization (ParamOptions::max_bytes, which this replaces when set). Over
  /// it, ResourceError naming DisksOptions::max_bytes, before the allocation.
  std::uint64_t max_bytes = 0;
  void validate() const;
};

/// Seconds (steady clock). parameterize is the wall time of the chart phase (all charts in
/// parallel, each parameterized and measured); quality is the sum of the charts' quality
/// times inside it.
struct DisksTimings {
  double close_tunnels = 0, close_handles = 0, extract = 0, smooth = 0, topology = 0, cut = 0, parameterize = 0,
         quality = 0, pack = 0, total = 0;
};

struct DisksResult {
  std::vector<Chart> charts;
  PackedCharts packed;
  Topology topology;                      ///< of the whole extraction
  std::vector<std::uint32_t> components;  ///< chosen, as numbered in `topology`
  std::vector<DisksStep> steps;
  TunnelClosingReport tunnels;  ///< if options.close_tunnels
  HandleClosingReport handles;  ///< if options.close_handles
  ShroudReport shroud;          ///< if options.smooth
  DisksTimings timings;
  std::string input_description;
  Lattice input_lattice;
  double iso = 0.0;
  DisksOptions options;

  /// The run as JSON: input {description, dims, spacing, origin, iso, crop},
  /// topology {vertices, triangles, components, boundary_loops, euler, chosen,
  /// largest_components [{index, vertices, triangles, area, boundary_loops, euler, genus,
  /// bbox_min, bbox_max}] (the first 32)},
  /// steps [{action, target, detail, <numbers>}], charts [{name, vertices, triangles,
  /// boundary_loops, euler, area, unknowns, boundary_vertices, boundary_share (boundary
  /// vertices / vertices), splits (times its piece was halved), repaired_vertices, placement {scale, offset,
  /// size}, solve {solver, iterations, relative_residual, converged, status,
  /// status_detail, seconds},
  /// quality {flipped, ... as to_json(QualityReport)}}], pack {fill, gap},
  /// totals {charts, vertices, triangles, flipped, degenerate_uv, max_boundary_share,
  /// unconverged}, timings {...}.
  std::string report_json() const;

  /// The charts whose solve did not reach its tolerance (solve.converged false): their uv is
  /// written like the others', as a single flatten's is, and the CLI exits 1 for them.
  std::size_t unconverged_charts() const;
};

/// Runs the chain. Throws InvalidInput for bad options or an empty surface, TopologyError
/// naming the component (and piece) and what blocks it when a piece cannot be made a disk
/// (non-manifold, or a closed sphere with auto_cut_closed off, or handles with cut_handles
/// off), Cancelled if a progress hook asked to stop. Solver non-convergence is a status in
/// each chart's solve report, not an error.
DisksResult flatten_disks(const ScalarField& field, double iso, const DisksOptions& options = {});

}  // namespace isoparam
