#pragma once
// Shared pieces of the isoparam command-line program: the subcommand interface, input
// loading (files and synthetic fields), the thread limit, timing and error reporting.
// The program is thin over the library: everything that computes lives in lib/.
#include <tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdint>
#include <exception>
#include <functional>
#include <initializer_list>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>

#include "isoparam/lattice.hpp"
#include "isoparam/volume.hpp"

namespace isoparam::cli {

/// Bad usage found after argument parsing (a missing file, a missing --iso, a crop outside
/// the lattice). Reported like a parse error: exit status 2.
class UsageError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// A picture asked of an isoparam built without the pictures (ISOPARAM_BUILD_VIZ=OFF):
/// exit status 3.
class PicturesNotBuilt : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Exit statuses (a stable contract for scripts).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;     ///< I/O and other failures
inline constexpr int kExitUsage = 2;       ///< bad usage or bad input
inline constexpr int kExitNoPictures = 3;  ///< a picture option, and no pictures built

/// Whether this build draws pictures (lib/viz; isoparam/config.hpp).
bool pictures_built();
/// Throws PicturesNotBuilt naming `command` and `flag` if `path` is not empty and this build
/// has no pictures; called before any work, so nothing is read or written.
void require_pictures(const std::string& command, const std::string& flag,
                      const std::string& path);

/// A subcommand: its parser (owned by the parent app) and what to run once parsing is done.
struct Subcommand {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

Subcommand add_info_command(CLI::App& root);
Subcommand add_extract_command(CLI::App& root);
Subcommand add_flatten_command(CLI::App& root);
Subcommand add_resample_command(CLI::App& root);

/// The INPUT forms, for --help footers.
std::string input_forms_help();

/// A loaded scalar field and what is known about where it came from.
struct Input {
  std::unique_ptr<ScalarField> field;
  std::string spec;  ///< INPUT as given
  bool synthetic = false;
  std::optional<double> default_iso;  ///< synthetic fields: their documented isovalue
  double load_seconds = 0.0;
};

/// Loads INPUT: "synthetic:NAME[:ARGS]" or a file (.nrrd/.nhdr, .nii/.nii.gz, .vdb, or any
/// file with `raw_spec` = "NXxNYxNZ:type[:be]"). With a memory budget (`max_bytes`, 0:
/// none) a file whose voxels would take more than half of it is streamed from the file
/// (open_field, isoparam/streamed_volume.hpp); a gzip-compressed one is then decompressed
/// to a temporary file first, with a note on stderr. Throws UsageError for a missing file
/// or a --raw given with a synthetic input, InvalidInput for a bad synthetic spec, and
/// whatever the readers throw.
Input load_input(const std::string& spec, const std::string& raw_spec, std::uint64_t max_bytes = 0);

/// "from the file through a 16 MiB cache (2.1 GiB read)" for a streamed field,
/// else empty.
std::string streamed_text(const ScalarField& field);

/// The isovalue to use: `iso` if given (must be finite), else the input's documented one;
/// throws UsageError naming `command` when neither exists.
double resolve_iso(const Input& input, const std::optional<double>& iso,
                   const std::string& command);

/// Parses --crop and checks that it lies inside the lattice with at least two points per
/// axis; throws UsageError naming the lattice's valid range otherwise.
Box resolve_crop(const std::string& text, const Lattice& lattice);

/// The options several commands share, each defined once: its name, help and check.
CLI::Option* add_threads_option(CLI::App& command, int& threads);
CLI::Option* add_raw_option(CLI::App& command, std::string& raw);
CLI::Option* add_crop_option(CLI::App& command, std::string& crop);
/// --max-bytes N (alias --max-memory): the run's memory budget, read with parse_bytes (a
/// volume file larger than half of it is streamed).
CLI::Option* add_max_bytes_option(CLI::App& command, std::string& max_bytes);

/// The path's extension in lower case (".obj"; "" when it has none).
std::string lower_extension(const std::string& path);
/// Throws UsageError "<what> '<path>' must end in A or B" unless the path ends in one of
/// `allowed` (lower case, with the dot; the path's case does not matter).
void check_extension(const std::string& path, std::initializer_list<const char*> allowed,
                     const std::string& what);
/// A grid size "NxM" (rows x columns, each 2 to 65536); with square_ok also "N" for N x N.
/// Throws UsageError naming `what` ("resample: --grid").
std::pair<std::uint32_t, std::uint32_t> parse_grid_size(const std::string& text,
                                                        const std::string& what, bool square_ok);

/// Limits TBB's parallelism for the lifetime of this object (the library never does).
/// threads == 0 leaves TBB's default (all cores).
class ThreadLimit {
 public:
  explicit ThreadLimit(int threads);
  /// The parallelism in effect.
  int threads() const;

 private:
  std::optional<tbb::global_control> control_;
};

class Stopwatch {
 public:
  Stopwatch() : start_(std::chrono::steady_clock::now()) {}
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }

 private:
  std::chrono::steady_clock::time_point start_;
};

/// Shortest text that reads back to the same double.
std::string num(double x);
/// A voxel value: the shortest text of the float when the value is one (float volumes),
/// else of the double.
std::string value_text(double x);
/// "1.42 s", "23.6 ms"
std::string seconds_text(double seconds);
/// "301 x 370 x 316"
std::string dims_text(const Index3& d);
/// "1.5 MiB"
std::string bytes_text(std::uintmax_t bytes);
/// The text with line breaks and tabs folded into single spaces (error messages are one line).
std::string one_line(const std::string& text);

/// "512M", "2G", "1048576" (K, M, G, T: powers of 1024) as bytes; UsageError naming
/// `flag` otherwise.
std::uint64_t parse_bytes(const std::string& text, const std::string& flag);

/// The text with the library's API field names (FlattenOptions::crop, ...) replaced by the
/// flags that set them (--crop x0:x1,y0:y1,z0:z1, ...).
std::string cli_terms(std::string text);

/// Prints "isoparam: error: <what>" on stderr (one line) and returns the exit status for
/// the exception: 2 for InvalidInput, TopologyError, UsageError and CLI11 errors, 1 for
/// everything else; a Cancelled after SIGINT / SIGTERM prints "isoparam: interrupted by
/// SIGINT (...)" and returns 130 / 143.
int report_error(const std::exception_ptr& error);

}  // namespace isoparam::cli
