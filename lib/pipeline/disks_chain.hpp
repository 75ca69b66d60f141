#pragma once
// The parts of flatten_disks() (charts.hpp), one file each: the chain itself
// (flatten_disks.cpp), turning the chosen components into disks (disks_pieces.cpp), the
// rounds of charts (disks_charts.cpp) and the steps and JSON of the report
// (disks_report.cpp).
#include <cstdint>
#include <exception>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "isoparam/charts.hpp"
#include "isoparam/progress.hpp"

namespace isoparam::detail {

/// A piece of a chosen component on its way to a disk.
struct Piece {
  std::string name;
  IsoSurface surface;
  bool auto_cut = false;     ///< produced by an automatic cut already
  bool region = false;       ///< a region of partition_regions: never dropped
  std::uint32_t splits = 0;  ///< times halved because its chart flipped
  std::vector<std::uint32_t> order;  ///< sort key of its chart (halves follow their parent)
  bool resplit = false;  ///< a region of a region split again (too big): not split again
};

/// What one chart's parameterization did besides the chart itself.
struct ChartWork {
  std::exception_ptr error;
  double quality_seconds = 0.0;
  bool resolved = false;  ///< solved again by the direct solver
  std::string first_solver;
  std::uint64_t flipped_first = 0, flipped_exact = 0;
  std::uint64_t degenerate_first = 0, degenerate_exact = 0;
  std::uint32_t repair_rounds = 0;
  std::uint64_t broken_before_repair = 0, broken_after_repair = 0;
  std::uint64_t repaired_first = 0;  ///< vertices the repair of the first solution moved
};

/// Triangles that make the map not a map: flipped, or degenerate in uv (incl. non-finite).
inline std::uint64_t broken(const QualityReport& q) {
  return q.flipped + q.degenerate_uv + q.nonfinite;
}

// ---- Pieces (disks_pieces.cpp) ----------------------------------------------------------

/// The chosen components of `surface` cut by the options' planes, small pieces dropped,
/// closed spheres cut in two, large pieces split into regions and every piece opened into
/// a disk by its cut graph; the steps recorded in order. `mon` reports "cut" and "regions".
std::vector<Piece> cut_into_disks(const IsoSurface& surface, const Topology& topo,
                                  std::span<const std::uint32_t> components,
                                  const DisksOptions& options, Progress& mon,
                                  std::vector<DisksStep>& steps);

/// Opens the pieces by their cut graphs in parallel (each a region: small, with a
/// boundary). Steps in piece order.
void open_regions(std::vector<Piece>& pieces, const CutGraphOptions& options,
                  std::vector<DisksStep>& steps);

/// Splits a piece into `regions` compact regions (partition_regions), one piece each,
/// largest first, named "<piece>, region K" (or "half K" for two); records the step.
std::vector<Piece> split_piece(Piece p, std::uint32_t regions, const std::string& action,
                               const std::string& why, std::vector<DisksStep>& steps,
                               std::span<const std::uint32_t> seeds = {});

// ---- Charts (disks_charts.cpp) ----------------------------------------------------------

/// Parameterizes and measures the disks in rounds, in parallel within a round: a chart that
/// still has flipped or degenerate uv triangles is halved and its halves go into the next
/// round. The charts in the order of their pieces, halves in their parent's place;
/// `quality_seconds` adds the charts' quality times. `mon` reports "charts".
std::vector<Chart> chart_rounds(std::vector<Piece> disks, const DisksOptions& options,
                                Progress& mon, std::vector<DisksStep>& steps,
                                double& quality_seconds);

// ---- Report steps (disks_report.cpp) ----------------------------------------------------

std::string num(double x);
/// "N triangles, closed|K boundary loops, genus G (euler E)".
std::string describe(const ComponentInfo& c);

DisksStep step(std::string action, std::string target, std::string detail,
               std::vector<std::pair<std::string, double>> numbers = {});
DisksStep close_tunnels_step(double iso, const TunnelClosingOptions& to,
                             const TunnelClosingReport& tr);
DisksStep close_handles_step(double iso, const HandleClosingOptions& ho,
                             const HandleClosingReport& hr);
/// `whole`: no crop (the target is the volume), else the crop's region.
DisksStep extract_step(bool whole, const Box& region, const IsoSurface& surface, double ext_iso);
DisksStep smooth_step(ShroudEnergy energy, const ShroudReport& sr);
DisksStep components_step(const Topology& topo, std::span<const std::uint32_t> chosen,
                          const ComponentChoice& choice);
DisksStep cut_plane_step(const std::string& target, const PlaneCut& cut, const CutSurface& cs,
                         std::size_t pieces);
DisksStep drop_piece_step(const Piece& p, double area, double min_piece_fraction,
                          const std::string& component, double component_area);
DisksStep auto_cut_step(const std::string& target, const PlaneCut& cut, const CutSurface& cs,
                        std::size_t pieces);
DisksStep cut_graph_step(const std::string& target, const DiskCut& dc);
DisksStep split_step(const std::string& action, const std::string& target, const std::string& why,
                     const RegionPartition& rp, const CutSurface& cs, std::size_t pieces);
DisksStep resolve_exact_step(const Chart& ch, const ChartWork& w);
DisksStep repair_step(const Chart& ch, const ChartWork& w);
DisksStep parameterize_step(const Chart& ch);

}  // namespace isoparam::detail
