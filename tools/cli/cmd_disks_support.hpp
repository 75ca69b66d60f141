#pragma once
// The disk-chain flags of `isoparam flatten` (--disks auto, --component, --cut-plane,
// --close-tunnels, --smooth and their tuning options) and the run that goes with them:
// from any isosurface to one or more parameterized disks written together (charts.hpp).
//
// Wiring, in the flatten command:
//   DiskCliOptions disk;                       // lives as long as the parser
//   add_disk_options(*flatten_cmd, disk);      // after flatten's own options
//   ... after parsing:
//   if (disk_chain_requested(disk)) {
//     DisksOptions o = make_disks_options(disk, crop, param, mc);
//     return run_disks(*input.field, iso, o, disk, output_path, report_path, std::cout);
//   }
// If flatten already defines --component, add_disk_options leaves it alone: copy its value
// (as text: "K", "largest", "rank:K", "seed:I,J,K" or "all") into disk.component.
#include <CLI/CLI.hpp>
#include <iosfwd>
#include <string>
#include <vector>

#include "isoparam/charts.hpp"

namespace isoparam::cli {

struct DiskCliOptions {
  std::string disks;                    ///< "auto" to run the chain; empty: off
  std::string component = "largest";    ///< ComponentChoice text
  std::vector<std::string> cut_planes;  ///< "x=90", "n=A,B,C:D", applied in order
  bool close_tunnels = false;
  int close_radius = 4;
  double close_fraction = 0.01;
  bool close_handles = false;
  int handles_radius = 2;
  double handles_fraction = 0.01;
  int handles_max_set = 32;
  bool smooth = false;
  std::string smooth_energy = "umbrella";
  int smooth_iterations = 100;
  double min_piece = 0.002;
  int chart_vertices = 15000;  ///< DisksOptions::chart_vertices
  int max_chart_splits = 16;   ///< DisksOptions::max_chart_splits
  bool no_auto_cut = false;
  bool no_cut_graph = false;
  std::string picture;           ///< packed domain picture (.svg or .png)
  bool component_given = false;  ///< set by the parser when --component was passed
};

/// Adds the flags to `flatten_cmd` (skipping --component if it exists already).
void add_disk_options(CLI::App& flatten_cmd, DiskCliOptions& out);

/// True when --disks auto or any of --cut-plane, --close-tunnels, --close-handles, --smooth
/// was given.
bool disk_chain_requested(const DiskCliOptions& o);

/// The library options for the chain. Throws UsageError for a bad --component or
/// --cut-plane text or an unknown --smooth-energy.
DisksOptions make_disks_options(const DiskCliOptions& o, const Box& crop, const ParamOptions& param,
                                const McOptions& mc = {});

/// Runs flatten_disks and writes the packed charts (OBJ/PLY by extension, one vt per v),
/// the report (JSON with `charts` and `steps`) and the picture, each if its path is not
/// empty; prints a summary to `log`. Returns the exit status (0).
int run_disks(const ScalarField& field, double iso, const DisksOptions& options,
              const DiskCliOptions& cli, const std::string& mesh_path,
              const std::string& report_path, std::ostream& log);

}  // namespace isoparam::cli
