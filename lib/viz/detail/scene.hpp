#pragma once
// A plot as a list of drawing items, rendered either as SVG text or as a raster, so both
// outputs show the same picture. Coordinates in pixels, (0, 0) the top left corner.
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "isoparam/render.hpp"  // Rgb, RgbImage

namespace isoparam::detail {

struct SceneLine {
  double x0, y0, x1, y1, width;
  Rgb color;
};
struct SceneRect {  // filled, axis-aligned
  double x0, y0, x1, y1;
  Rgb color;
};
struct SceneCircle {  // filled
  double cx, cy, r;
  Rgb color;
};
/// Text centred vertically on y; anchor -1: starts at x, 0: centred on x, 1: ends at x.
/// Vertical text reads bottom to top, centred on (x, y) along its length per the anchor.
struct SceneText {
  double x, y;
  std::string text;
  Rgb color;
  int anchor = -1;
  bool vertical = false;
  std::uint32_t scale = 2;  ///< raster font pixels per glyph cell (glyphs 7 cells high)
};
using SceneItem = std::variant<SceneLine, SceneRect, SceneCircle, SceneText>;

struct Scene {
  std::uint32_t width = 0, height = 0;
  Rgb background{255, 255, 255};
  std::vector<SceneItem> items;  ///< drawn in order
};

/// The scene as an SVG document.
std::string scene_svg(const Scene& scene);
/// The scene drawn into an RGB raster (anti-aliased lines and discs, bitmap text).
RgbImage scene_raster(const Scene& scene);
/// Width in pixels of a text line in the raster font at this scale.
double text_width(const std::string& text, std::uint32_t scale);

/// Escapes &, <, >, " for XML text and attributes.
std::string xml_escape(const std::string& text);

}  // namespace isoparam::detail
