#pragma once
// A plot as a list of drawing items, drawn through the pictures' one Cairo path
// (detail/canvas.hpp) as a raster, an SVG or a PDF, so all show the same picture.
// Coordinates in pixels, (0, 0) the top left corner.
#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "isoparam/render.hpp"  // Rgb, RgbImage, PictureFormat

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
/// Text with its cap height centred on y; anchor -1: starts at x, 0: centred on x, 1: ends
/// at x. Vertical text reads bottom to top, centred on (x, y) along its length per the
/// anchor. size: the font size (em) in pixels.
struct SceneText {
  double x, y;
  std::string text;
  Rgb color;
  int anchor = -1;
  bool vertical = false;
  double size = 14.0;
};
using SceneItem = std::variant<SceneLine, SceneRect, SceneCircle, SceneText>;

struct Scene {
  std::uint32_t width = 0, height = 0;
  Rgb background{255, 255, 255};
  std::string title;             ///< the document's title (SVG <title>, PDF metadata)
  std::vector<SceneItem> items;  ///< drawn in order
};

/// The scene drawn into an RGB raster.
RgbImage scene_raster(const Scene& scene);
/// The scene written as `format` (PNG through image_io's writer). `what` names the picture in
/// errors (IoError naming the path; no partial file is left).
void write_scene(const Scene& scene, PictureFormat format, const std::string& path,
                 const std::string& what);

}  // namespace isoparam::detail
