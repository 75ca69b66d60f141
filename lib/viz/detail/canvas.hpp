#pragma once
// The one drawing path of the 2-D pictures: a Cairo context on a raster (RGB), SVG or PDF
// surface. The picture code draws through cairo() the same way for all three; the canvas
// owns the surface, sets the font and its options (so text measures the same everywhere),
// and hands back the raster or the document's bytes.
//
// Deterministic bytes: the raster is drawn serially by Cairo; the SVG's page group gets a
// fixed id (Cairo numbers surfaces from a process-wide counter); the PDF carries no creation
// date.
#include <cairo.h>

#include <cstdint>
#include <string>

#include "isoparam/render.hpp"  // Rgb, RgbImage, PictureFormat

namespace isoparam::detail {

/// The font of every picture: DejaVu Sans (fonts-dejavu-core) through fontconfig, which
/// substitutes its nearest font where DejaVu is not installed.
inline constexpr const char* kFontFamily = "DejaVu Sans";

class Canvas {
 public:
  /// A width x height picture (pixels; SVG user units; PDF points). `what` names the picture
  /// in error messages. Throws std::bad_alloc if Cairo cannot create the surface.
  Canvas(PictureFormat format, std::uint32_t width, std::uint32_t height, std::string what);
  ~Canvas();
  Canvas(const Canvas&) = delete;
  Canvas& operator=(const Canvas&) = delete;

  cairo_t* cairo() const { return cr_; }
  PictureFormat format() const { return format_; }
  std::uint32_t width() const { return width_; }
  std::uint32_t height() const { return height_; }

  /// The document title: SVG <title>, PDF metadata.
  void set_title(const std::string& title);

  void set_color(const Rgb& c) const;
  void paint(const Rgb& c) const;  ///< fills the whole picture

  /// Text of `size` (font size in pixels) with its cap height centred on y; anchor -1 starts
  /// at x, 0 centres on x, 1 ends at x. Vertical text reads bottom to top, the anchor along
  /// its length.
  void text(double x, double y, const std::string& s, double size, const Rgb& c, int anchor,
            bool vertical) const;

  /// The raster (Png only). Throws std::runtime_error if Cairo reported an error.
  RgbImage image() const;
  /// Finishes the document and returns its bytes (Svg, Pdf only); the canvas is spent.
  std::string document();
  /// document() written to `path` (the partial file removed on failure: IoError).
  void write(const std::string& path);

 private:
  void check() const;
  PictureFormat format_;
  std::uint32_t width_, height_;
  std::string what_, title_;
  std::string bytes_;  // the SVG/PDF stream
  cairo_surface_t* surface_ = nullptr;
  cairo_t* cr_ = nullptr;
};

/// `s` with each byte that is not part of valid UTF-8, and each control character, as '?'
/// (Cairo refuses invalid UTF-8; XML refuses control characters).
std::string printable_utf8(const std::string& s);

/// Escapes &, <, >, " for XML text and attributes.
std::string xml_escape(const std::string& text);

/// Advance width of `s` in the pictures' font at `size` pixels.
double text_advance(const std::string& s, double size);

}  // namespace isoparam::detail
