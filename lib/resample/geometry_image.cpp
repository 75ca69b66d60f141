// Geometry images: a float TIFF through libtiff (its messages collected per file through
// TIFFOpenOptions, never through the process-wide handlers) and a 16-bit PNG preview.
#include <tiffio.h>

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "isoparam/atomic_file.hpp"
#include "isoparam/error.hpp"
#include "isoparam/resample.hpp"
#include "isoparam/detail/image_io.hpp"

namespace isoparam {

namespace {

constexpr std::uint32_t kRowsPerStrip = 64;

void check_grid(const ResampledGrid& g, const std::string& what, const std::string& path) {
  const std::size_t np = static_cast<std::size_t>(g.rows) * g.cols;
  if (g.rows < 1 || g.cols < 1 || g.positions.size() != np || g.inside.size() != np)
    throw InvalidInput(what + " '" + path + "': the grid is inconsistent (" +
                       std::to_string(g.rows) + " x " + std::to_string(g.cols) + " with " +
                       std::to_string(g.positions.size()) +
                       " positions); pass resample()'s result");
}

/// libtiff messages of one file, collected instead of printed.
struct TiffMessages {
  std::string first_error;
};

int on_tiff_error(TIFF*, void* user, const char* module, const char* fmt, va_list ap) {
  auto* m = static_cast<TiffMessages*>(user);
  if (m->first_error.empty()) {
    char buf[512];
    std::vsnprintf(buf, sizeof buf, fmt, ap);
    m->first_error = (module ? std::string(module) + ": " : std::string()) + buf;
  }
  return 1;  // handled: nothing reaches the global handlers
}

int on_tiff_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

struct TiffCloser {
  void operator()(TIFF* t) const { TIFFClose(t); }
};
using TiffPtr = std::unique_ptr<TIFF, TiffCloser>;
struct OptionsFree {
  void operator()(TIFFOpenOptions* o) const { TIFFOpenOptionsFree(o); }
};

TiffPtr open_tiff(const std::string& path, const char* mode, TiffMessages& messages) {
  std::unique_ptr<TIFFOpenOptions, OptionsFree> opts(TIFFOpenOptionsAlloc());
  if (!opts) throw IoError("geometry image '" + path + "': out of memory opening the TIFF");
  TIFFOpenOptionsSetErrorHandlerExtR(opts.get(), on_tiff_error, &messages);
  TIFFOpenOptionsSetWarningHandlerExtR(opts.get(), on_tiff_warning, &messages);
  return TiffPtr(TIFFOpenExt(path.c_str(), mode, opts.get()));
}

std::string reason(const TiffMessages& m, const char* fallback) {
  return m.first_error.empty() ? std::string(fallback) : m.first_error;
}

}  // namespace

void write_geometry_image_tiff(const ResampledGrid& grid, const std::string& path) {
  check_grid(grid, "geometry image", path);
  const std::uint32_t W = grid.cols, H = grid.rows;
  nlohmann::ordered_json d;
  d["format"] = "isoparam geometry image";
  d["rows"] = H;
  d["cols"] = W;
  d["box"] = {grid.box.u0, grid.box.v0, grid.box.u1, grid.box.v1};
  d["row0"] = "v1";
  d["samples"] = "x y z (world)";
  d["outside"] = "nan";
  d["inside_count"] = grid.inside_count;
  const std::string description = d.dump();

  TiffMessages messages;
  // libtiff writes a temporary beside the output by name; renamed when complete.
  AtomicFile out(path);
  out.close_file();
  const auto fail = [&](const char* what) {
    const std::string why = reason(messages, what);
    throw IoError("geometry image '" + path + "': " + why +
                  "; check that the folder exists and is writable");
  };
  {
    TiffPtr tif = open_tiff(out.temp_path(), "w", messages);
    if (!tif) {
      const std::string why = reason(messages, "cannot create the file");
      throw IoError("geometry image '" + path + "': " + why +
                    "; check that the folder exists and is writable");
    }
    TIFF* t = tif.get();
    bool ok = TIFFSetField(t, TIFFTAG_IMAGEWIDTH, W) && TIFFSetField(t, TIFFTAG_IMAGELENGTH, H) &&
              TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 3) &&
              TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 32) &&
              TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_IEEEFP) &&
              TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) &&
              TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_RGB) &&
              TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_NONE) &&
              TIFFSetField(t, TIFFTAG_ORIENTATION, ORIENTATION_TOPLEFT) &&
              TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, std::min(kRowsPerStrip, H)) &&
              TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, description.c_str()) &&
              TIFFSetField(t, TIFFTAG_SOFTWARE, "isoparam");
    if (!ok) {
      tif.reset();
      fail("cannot set the TIFF tags");
    }
    const float nanf = std::numeric_limits<float>::quiet_NaN();
    std::vector<float> row(static_cast<std::size_t>(W) * 3);
    for (std::uint32_t y = 0; y < H && ok; ++y) {
      const std::uint32_t r = H - 1 - y;
      for (std::uint32_t c = 0; c < W; ++c) {
        const std::size_t i = grid.index(r, c);
        for (int a = 0; a < 3; ++a)
          row[3 * static_cast<std::size_t>(c) + static_cast<std::size_t>(a)] =
              grid.inside[i] ? static_cast<float>(grid.positions[i][static_cast<std::size_t>(a)])
                             : nanf;
      }
      ok = TIFFWriteScanline(t, row.data(), y, 0) == 1;
    }
    if (!ok) {
      tif.reset();
      fail("writing the pixels failed");
    }
    if (!TIFFFlush(t)) {
      tif.reset();
      fail("flushing the file failed");
    }
  }
  if (!messages.first_error.empty()) fail("libtiff reported an error");
  out.commit();
}

GeometryImage read_geometry_image_tiff(const std::string& path) {
  TiffMessages messages;
  TiffPtr tif = open_tiff(path, "r", messages);
  if (!tif)
    throw IoError("geometry image '" + path + "': " + reason(messages, "cannot open the file") +
                  "; check the path");
  TIFF* t = tif.get();
  std::uint32_t W = 0, H = 0;
  std::uint16_t spp = 0, bps = 0, fmt = SAMPLEFORMAT_UINT, planar = PLANARCONFIG_CONTIG;
  TIFFGetField(t, TIFFTAG_IMAGEWIDTH, &W);
  TIFFGetField(t, TIFFTAG_IMAGELENGTH, &H);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLESPERPIXEL, &spp);
  TIFFGetFieldDefaulted(t, TIFFTAG_BITSPERSAMPLE, &bps);
  TIFFGetFieldDefaulted(t, TIFFTAG_SAMPLEFORMAT, &fmt);
  TIFFGetFieldDefaulted(t, TIFFTAG_PLANARCONFIG, &planar);
  if (W == 0 || H == 0 || spp != 3 || bps != 32 || fmt != SAMPLEFORMAT_IEEEFP ||
      planar != PLANARCONFIG_CONTIG)
    throw InvalidInput("geometry image '" + path + "': " + std::to_string(W) + " x " +
                       std::to_string(H) + " pixels, " + std::to_string(spp) + " samples of " +
                       std::to_string(bps) + " bits (format " + std::to_string(fmt) + ", planar " +
                       std::to_string(planar) +
                       "); expected 3 contiguous 32-bit float samples per pixel, as "
                       "write_geometry_image_tiff() writes");
  if (static_cast<std::uint64_t>(W) * H > (std::uint64_t{1} << 32))
    throw InvalidInput("geometry image '" + path + "': " + std::to_string(W) + " x " +
                       std::to_string(H) + " pixels is too large");
  if (TIFFScanlineSize(t) != static_cast<tmsize_t>(W) * 12)
    throw InvalidInput("geometry image '" + path + "': unexpected scanline size");
  GeometryImage img;
  img.width = W;
  img.height = H;
  img.xyz.resize(static_cast<std::size_t>(W) * H * 3);
  for (std::uint32_t y = 0; y < H; ++y)
    if (TIFFReadScanline(t, img.xyz.data() + static_cast<std::size_t>(y) * W * 3, y, 0) != 1)
      throw InvalidInput("geometry image '" + path +
                         "': " + reason(messages, "cannot read the pixels") + " (row " +
                         std::to_string(y) + ")");
  char* desc = nullptr;
  if (TIFFGetField(t, TIFFTAG_IMAGEDESCRIPTION, &desc) && desc) {
    const auto j = nlohmann::json::parse(desc, nullptr, false);
    if (j.is_object() && j.contains("box") && j["box"].is_array() && j["box"].size() == 4) {
      bool numbers = true;
      for (const auto& x : j["box"]) numbers = numbers && x.is_number();
      if (numbers) {
        img.box = {j["box"][0].get<double>(), j["box"][1].get<double>(), j["box"][2].get<double>(),
                   j["box"][3].get<double>()};
        img.has_box = true;
      }
    }
  }
  return img;
}

void write_geometry_image_png(const ResampledGrid& grid, const std::string& path) {
  check_grid(grid, "geometry image preview", path);
  const std::uint32_t W = grid.cols, H = grid.rows;
  double lo[3], hi[3];
  for (int a = 0; a < 3; ++a) {
    lo[a] = std::numeric_limits<double>::infinity();
    hi[a] = -std::numeric_limits<double>::infinity();
  }
  for (std::size_t i = 0; i < grid.positions.size(); ++i)
    if (grid.inside[i])
      for (std::size_t a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], grid.positions[i][a]);
        hi[a] = std::max(hi[a], grid.positions[i][a]);
      }
  std::vector<std::uint16_t> px(static_cast<std::size_t>(W) * H * 4, 0);
  for (std::uint32_t y = 0; y < H; ++y) {
    const std::uint32_t r = H - 1 - y;
    for (std::uint32_t c = 0; c < W; ++c) {
      const std::size_t i = grid.index(r, c);
      std::uint16_t* o = px.data() + (static_cast<std::size_t>(y) * W + c) * 4;
      if (!grid.inside[i]) continue;  // colour and alpha 0
      for (std::size_t a = 0; a < 3; ++a) {
        const double span = hi[a] - lo[a];
        const double f = span > 0.0 ? (grid.positions[i][a] - lo[a]) / span : 0.5;
        o[a] = static_cast<std::uint16_t>(std::lround(std::clamp(f, 0.0, 1.0) * 65535.0));
      }
      o[3] = 65535;
    }
  }
  detail::write_png_rgba16(path, W, H, px, "geometry image preview");
}

}  // namespace isoparam
