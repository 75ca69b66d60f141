#include "common.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <new>
#include <sstream>
#include <utility>
#include <vector>

#include "isoparam/config.hpp"
#include "isoparam/error.hpp"
#include "signals.hpp"
#include "isoparam/streamed_volume.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam::cli {

std::string input_forms_help() {
  return R"(INPUT forms:
  FILE.nrrd | FILE.nhdr          NRRD (attached or detached header, raw or gzip)
  FILE.nii | FILE.nii.gz         NIfTI-1
  FILE.vdb                       OpenVDB FloatGrid (read sparse)
  FILE --raw NXxNYxNZ:type[:be]  raw voxels; type uint8|int16|uint16|float32, be = big endian
  synthetic:example1[:N]         the paper's Example 1 (a disk), N^3, default N = 32, iso 0
  synthetic:sphere[:N[:R]]       sphere of radius R (lattice units) in N^3 (default 64,
                                 R = min(0.35 (N-1), (N-1)/2 - 2)), iso 0, closed, chi 2
  synthetic:torus[:N[:R:r]]      torus, radii R > r (default 64, R = 0.25 (N-1),
                                 r = 0.1 (N-1)), iso 0, closed, chi 0
  synthetic:double_torus[:N]     genus 2 (two fused tori), N >= 24 (default 64), chi -2
  synthetic:gyroid[:N[:P]]       gyroid with P periods per side (default 64, P = 2), iso 0
  synthetic:mold[:NXxNYxNZ]      mold-like relief (a disk), default 30x150x200, iso 0
Synthetic inputs have unit spacing, zero origin, and their documented isovalue as the
default --iso.)";
}

namespace {

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> parts;
  std::string::size_type start = 0;
  while (true) {
    const auto p = s.find(sep, start);
    parts.push_back(s.substr(start, p == std::string::npos ? std::string::npos : p - start));
    if (p == std::string::npos) break;
    start = p + 1;
  }
  return parts;
}

[[noreturn]] void bad_synthetic(const std::string& spec, const std::string& why) {
  throw InvalidInput("input '" + spec + "': " + why +
                     " (see 'isoparam info --help' for the forms)");
}

std::int64_t parse_int(const std::string& spec, const std::string& text, const char* what) {
  std::int64_t v = 0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size())
    bad_synthetic(spec, std::string(what) + " '" + text + "' is not an integer");
  return v;
}

double parse_real(const std::string& spec, const std::string& text, const char* what) {
  double v = 0.0;
  const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
  if (r.ec != std::errc() || r.ptr != text.data() + text.size() || !std::isfinite(v))
    bad_synthetic(spec, std::string(what) + " '" + text + "' is not a finite number");
  return v;
}

Input load_synthetic(const std::string& spec) {
  const std::vector<std::string> parts = split(spec.substr(std::string("synthetic:").size()), ':');
  const std::string& name = parts[0];
  const std::size_t nargs = parts.size() - 1;
  auto arg_n = [&](std::int64_t fallback) {
    return nargs >= 1 ? parse_int(spec, parts[1], "N") : fallback;
  };
  auto max_args = [&](std::size_t m) {
    if (nargs > m)
      bad_synthetic(spec, "synthetic:" + name + " takes at most " + std::to_string(m) +
                              " argument" + (m == 1 ? "" : "s"));
  };
  Input in;
  in.spec = spec;
  in.synthetic = true;
  if (name == "example1") {
    max_args(1);
    in.field = synthetic::example1(arg_n(32));
    in.default_iso = synthetic::example1_iso;
  } else if (name == "sphere") {
    max_args(2);
    const std::int64_t n = arg_n(64);
    const double c = 0.5 * static_cast<double>(n - 1);
    const double r = nargs >= 2 ? parse_real(spec, parts[2], "R")
                                : std::min(0.35 * static_cast<double>(n - 1), c - 2.0);
    in.field = synthetic::sphere(n, r);
    in.default_iso = synthetic::sphere_iso;
  } else if (name == "torus") {
    if (nargs == 2) bad_synthetic(spec, "synthetic:torus takes N, or N:R:r");
    max_args(3);
    const std::int64_t n = arg_n(64);
    const double side = static_cast<double>(n - 1);
    const double big = nargs >= 3 ? parse_real(spec, parts[2], "R") : 0.25 * side;
    const double small = nargs >= 3 ? parse_real(spec, parts[3], "r") : 0.1 * side;
    in.field = synthetic::torus(n, big, small);
    in.default_iso = synthetic::torus_iso;
  } else if (name == "double_torus") {
    max_args(1);
    in.field = synthetic::double_torus(arg_n(64));
    in.default_iso = synthetic::double_torus_iso;
  } else if (name == "gyroid") {
    max_args(2);
    const std::int64_t n = arg_n(64);
    const double periods = nargs >= 2 ? parse_real(spec, parts[2], "P") : 2.0;
    in.field = synthetic::gyroid(n, periods);
    in.default_iso = synthetic::gyroid_iso;
  } else if (name == "mold") {
    max_args(1);
    Index3 d{30, 150, 200};
    if (nargs == 1) {
      const std::vector<std::string> ds = split(parts[1], 'x');
      if (ds.size() != 3) bad_synthetic(spec, "mold size must be NXxNYxNZ, got '" + parts[1] + "'");
      for (int a = 0; a < 3; ++a) d[a] = parse_int(spec, ds[static_cast<std::size_t>(a)], "dim");
    }
    in.field = synthetic::mold(d[0], d[1], d[2]);
    in.default_iso = synthetic::mold_iso;
  } else {
    bad_synthetic(spec, "unknown synthetic field '" + name +
                            "'; known: example1, sphere, torus, double_torus, gyroid, mold");
  }
  return in;
}

}  // namespace

Input load_input(const std::string& spec, const std::string& raw_spec, std::uint64_t max_bytes) {
  const Stopwatch clock;
  Input in;
  if (spec.rfind("synthetic:", 0) == 0) {
    if (!raw_spec.empty())
      throw UsageError("--raw applies to raw files, not to the synthetic input '" + spec + "'");
    in = load_synthetic(spec);
  } else {
    std::error_code ec;
    if (!std::filesystem::exists(spec, ec))
      throw UsageError("input file '" + spec + "' does not exist");
    if (std::filesystem::is_directory(spec, ec))
      throw UsageError("input '" + spec + "' is a directory, not a volume file");
    in.spec = spec;
    OpenOptions o;
    o.max_bytes = max_bytes;
    if (!raw_spec.empty()) o.raw = parse_raw_spec(raw_spec);
    o.stream.decompress_gzip = true;
    in.field = open_field(spec, o);
    if (const auto* s = dynamic_cast<const StreamedVolume*>(in.field.get()); s && s->decompressed())
      std::cerr << "isoparam: note: " << spec
                << " is gzip-compressed; to stream it under the memory budget it was "
                   "decompressed to a temporary file in "
                << std::filesystem::path(s->data_path()).parent_path().string() << " ("
                << bytes_text(s->data_bytes()) << " of disk while the run lasts)\n";
  }
  in.load_seconds = clock.seconds();
  return in;
}

double resolve_iso(const Input& input, const std::optional<double>& iso,
                   const std::string& command) {
  if (iso) {
    if (!std::isfinite(*iso))
      throw UsageError(command + ": --iso must be a finite number, got " + num(*iso));
    return *iso;
  }
  if (input.default_iso) return *input.default_iso;
  throw UsageError(command + ": --iso T is required for the file input '" + input.spec +
                   "' (only synthetic inputs have a default isovalue)");
}

Box resolve_crop(const std::string& text, const Lattice& lattice) {
  Box box;
  try {
    box = parse_box(text);
  } catch (const InvalidInput& e) {
    throw UsageError(std::string("--crop: ") + e.what());
  }
  const Box all = lattice.box();
  for (int a = 0; a < 3; ++a) {
    if (box.lo[a] < 0 || box.hi[a] > all.hi[a] || box.size(a) < 2)
      throw UsageError("--crop " + text + ": axis " + std::string(1, "xyz"[a]) + " range " +
                       std::to_string(box.lo[a]) + ":" + std::to_string(box.hi[a]) +
                       " must lie in 0:" + std::to_string(all.hi[a]) +
                       " and hold at least 2 lattice points (the lattice is " +
                       dims_text(lattice.dims) + ", valid crops lie in " + all.to_string() + ")");
  }
  return box;
}

CLI::Option* add_threads_option(CLI::App& command, int& threads) {
  return command.add_option("--threads", threads, "Worker threads (default: all cores)")
      ->check(CLI::Range(1, 1 << 16));
}

CLI::Option* add_max_bytes_option(CLI::App& command, std::string& max_bytes) {
  return command.add_option(
      "--max-bytes,--max-memory", max_bytes,
      "Memory budget of the run, e.g. 512M or 2G (bytes, K, M, G, T: powers of 1024): a "
      "stage that would exceed it stops the run before allocating, and a volume file whose "
      "voxels would take more than half of it is streamed from the file instead of loaded "
      "(raw, raw NRRD, .nii; a gzip file is first decompressed to a temporary file)");
}

CLI::Option* add_raw_option(CLI::App& command, std::string& raw) {
  return command.add_option("--raw", raw,
                            "Read INPUT as raw voxels: NXxNYxNZ:type[:be], e.g. 128x128x16:uint16");
}

CLI::Option* add_crop_option(CLI::App& command, std::string& crop) {
  return command.add_option("--crop", crop,
                            "Only the lattice points x0:x1,y0:y1,z0:z1 (half-open indices); "
                            "positions stay in the input's world coordinates");
}

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

void check_extension(const std::string& path, std::initializer_list<const char*> allowed,
                     const std::string& what) {
  const std::string ext = lower_extension(path);
  std::string list;
  for (const char* a : allowed) {
    if (ext == a) return;
    list += list.empty() ? "" : " or ";
    list += a;
  }
  throw UsageError(what + " '" + path + "' must end in " + list);
}

std::pair<std::uint32_t, std::uint32_t> parse_grid_size(const std::string& text,
                                                        const std::string& what, bool square_ok) {
  const auto fail = [&]() -> std::uint32_t {
    throw UsageError(what + " '" + text + "' must be NxM (rows x columns, each 2 to 65536), " +
                     "e.g. 100x100");
  };
  const auto one = [&](const std::string& t) {
    std::uint32_t v = 0;
    const auto r = std::from_chars(t.data(), t.data() + t.size(), v);
    if (t.empty() || r.ec != std::errc() || r.ptr != t.data() + t.size() || v < 2 || v > 65536)
      return fail();
    return v;
  };
  const auto x = text.find_first_of("xX");
  if (x == std::string::npos) {
    if (!square_ok) fail();
    const std::uint32_t n = one(text);
    return {n, n};
  }
  return {one(text.substr(0, x)), one(text.substr(x + 1))};
}

ThreadLimit::ThreadLimit(int threads) {
  if (threads < 0) throw UsageError("--threads must be at least 1, got " + std::to_string(threads));
  if (threads > 0)
    control_.emplace(tbb::global_control::max_allowed_parallelism,
                     static_cast<std::size_t>(threads));
}

int ThreadLimit::threads() const {
  return static_cast<int>(
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
}

std::string num(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}

std::string value_text(double x) {
  const auto f = static_cast<float>(x);
  if (std::isfinite(f) && static_cast<double>(f) == x) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof buf, f);
    return std::string(buf, r.ptr);
  }
  return num(x);
}

std::string seconds_text(double seconds) {
  char buf[64];
  if (seconds >= 1.0)
    std::snprintf(buf, sizeof buf, "%.3g s", seconds);
  else
    std::snprintf(buf, sizeof buf, "%.3g ms", seconds * 1e3);
  return buf;
}

std::string dims_text(const Index3& d) {
  return std::to_string(d[0]) + " x " + std::to_string(d[1]) + " x " + std::to_string(d[2]);
}

std::string streamed_text(const ScalarField& field) {
  const auto* s = dynamic_cast<const StreamedVolume*>(&field);
  if (!s) return {};
  return "from the file through a " + bytes_text(s->cache_bytes()) + " cache (" +
         bytes_text(s->stats().bytes_read) + " read)";
}

std::string bytes_text(std::uintmax_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double v = static_cast<double>(bytes);
  int u = 0;
  while (v >= 1024.0 && u < 4) {
    v /= 1024.0;
    ++u;
  }
  std::ostringstream s;
  if (u == 0)
    s << bytes << " B";
  else
    s << std::fixed << std::setprecision(1) << v << ' ' << units[u];
  return s.str();
}

std::string one_line(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool space = false;
  for (const char c : text) {
    if (c == '\n' || c == '\r' || c == '\t') {
      space = true;
      continue;
    }
    if (space && !out.empty() && out.back() != ' ') out += ' ';
    space = false;
    out += c;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

std::uint64_t parse_bytes(const std::string& text, const std::string& flag) {
  std::uint64_t v = 0;
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  std::uint64_t scale = 1;
  if (r.ec == std::errc() && r.ptr + 1 == end) {
    switch (*r.ptr) {
      case 'K':
      case 'k':
        scale = 1ull << 10;
        break;
      case 'M':
      case 'm':
        scale = 1ull << 20;
        break;
      case 'G':
      case 'g':
        scale = 1ull << 30;
        break;
      case 'T':
      case 't':
        scale = 1ull << 40;
        break;
      default:
        scale = 0;
    }
  } else if (r.ec != std::errc() || r.ptr != end) {
    scale = 0;
  }
  if (scale == 0 || v == 0 || v > (~0ull) / scale)
    throw UsageError(flag + ": '" + text +
                     "' is not a size (bytes, or a number with K, M, G or T)");
  return v * scale;
}

std::string cli_terms(std::string text) {
  // The library's messages name API fields; a CLI user has these flags for them.
  static const std::pair<const char*, const char*> kTerms[] = {
      {"FlattenOptions::component", "--component K"},
      {"FlattenOptions::crop", "--crop x0:x1,y0:y1,z0:z1"},
      {"McOptions::region", "--crop x0:x1,y0:y1,z0:z1"},
      {"DisksOptions::crop", "--crop x0:x1,y0:y1,z0:z1"},
      {"DisksOptions::components", "--component K"},
      {"DisksOptions::cuts", "--cut-plane x=I"},
      {"DisksOptions::auto_cut_closed", "--disks auto"},
      {"DisksOptions::cut_handles", "--disks auto"},
      {"DisksOptions::close_tunnels", "--close-tunnels"},
      {"DisksOptions::close_handles", "--close-handles"},
      {"ParamOptions::solver = SolverKind::Sweep", "--solver sweep"},
      {"ParamOptions::solver = SolverKind::Direct", "--solver direct"},
      {"FlattenOptions::max_bytes", "--max-bytes"},
      {"DisksOptions::max_bytes", "--max-bytes"},
      {"McOptions::max_bytes", "--max-bytes"},
      {"ParamOptions::max_bytes", "--max-bytes"},
      {"SolveControl::max_bytes", "--max-bytes"},
      {"ParamOptions::max_seconds", "--max-seconds"},
      {"SolveControl::max_seconds", "--max-seconds"},
  };
  for (const auto& [api, flag] : kTerms)
    for (std::size_t at = text.find(api); at != std::string::npos;
         at = text.find(api, at + std::strlen(flag)))
      text.replace(at, std::strlen(api), flag);
  return text;
}

bool pictures_built() { return ISOPARAM_WITH_VIZ != 0; }

void require_pictures(const std::string& command, const std::string& flag,
                      const std::string& path) {
  if (path.empty() || pictures_built()) return;
  throw PicturesNotBuilt(command + ": " + flag + " " + path +
                         " asks for a picture, and this isoparam was built without pictures "
                         "(ISOPARAM_BUILD_VIZ=OFF); leave out " + flag +
                         ", or rebuild with -DISOPARAM_BUILD_VIZ=ON (needs libcairo2-dev)");
}

int report_error(const std::exception_ptr& error) {
  int status = kExitFailure;
  std::string what;
  try {
    std::rethrow_exception(error);
  } catch (const CLI::Error& e) {
    status = kExitUsage;
    what = e.what();
  } catch (const UsageError& e) {
    status = kExitUsage;
    what = e.what();
  } catch (const PicturesNotBuilt& e) {
    status = kExitNoPictures;
    what = e.what();
  } catch (const InvalidInput& e) {
    status = kExitUsage;
    what = e.what();
  } catch (const TopologyError& e) {
    status = kExitUsage;
    what = e.what();
  } catch (const IoError& e) {
    what = e.what();
  } catch (const ResourceError& e) {
    what = e.what();
  } catch (const Cancelled& e) {
    if (const int sig = received_signal()) {
      std::cerr << "isoparam: interrupted by " << signal_name(sig) << " (" << one_line(e.what())
                << "); no output was left half-written\n"
                << std::flush;
      return signal_exit_status(sig);
    }
    what = e.what();
  } catch (const std::bad_alloc&) {
    what = "out of memory (try a smaller --crop)";
  } catch (const std::exception& e) {
    what = std::string("unexpected failure: ") + e.what();
  } catch (...) {
    what = "unexpected failure of an unknown kind";
  }
  std::cerr << "isoparam: error: " << one_line(cli_terms(what)) << '\n' << std::flush;
  return status;
}

}  // namespace isoparam::cli
