#pragma once
// Whole-file and PNG output of plain rasters (no drawing): the geometry image's preview and
// grid files here, and every raster of the pictures stage (lib/viz) above. It sits in
// resample, the one stage below the pictures that writes rasters, so that the library
// without pictures (ISOPARAM_BUILD_VIZ=OFF) needs libpng and libtiff but not Cairo.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace isoparam::detail {

/// Writes `data` to `path` (binary). On failure removes the partial file and throws IoError
/// "<what> '<path>': <reason>; check that the folder exists and is writable".
void write_whole_file(const std::string& path, std::string_view data, const std::string& what);

/// 8-bit RGB PNG of width x height pixels, rows from the top, 3 bytes per pixel. Errors as
/// write_whole_file().
void write_png_rgb8(const std::string& path, std::uint32_t width, std::uint32_t height,
                    std::span<const std::uint8_t> pixels, const std::string& what);

/// 16-bit RGBA PNG (libpng's linear 16-bit format: samples written as given where alpha is
/// 65535, colour 0 where alpha is 0; gAMA 1.0). Errors as write_whole_file().
void write_png_rgba16(const std::string& path, std::uint32_t width, std::uint32_t height,
                      std::span<const std::uint16_t> pixels, const std::string& what);

}  // namespace isoparam::detail
