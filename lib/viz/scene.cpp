// A scene drawn through Cairo: each line one stroked path (round caps), each rectangle and
// disc one filled path, each text one run of glyphs, in the scene's order.
#include "detail/scene.hpp"

#include <cmath>
#include <numbers>

#include "detail/canvas.hpp"
#include "isoparam/detail/image_io.hpp"

namespace isoparam::detail {

namespace {

void draw_scene(Canvas& cv, const Scene& scene) {
  cairo_t* cr = cv.cairo();
  cv.paint(scene.background);
  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  for (const SceneItem& item : scene.items) {
    if (const auto* l = std::get_if<SceneLine>(&item)) {
      cv.set_color(l->color);
      cairo_set_line_width(cr, l->width);
      cairo_move_to(cr, l->x0, l->y0);
      cairo_line_to(cr, l->x1, l->y1);
      cairo_stroke(cr);
    } else if (const auto* r = std::get_if<SceneRect>(&item)) {
      cv.set_color(r->color);
      cairo_rectangle(cr, std::min(r->x0, r->x1), std::min(r->y0, r->y1), std::abs(r->x1 - r->x0),
                      std::abs(r->y1 - r->y0));
      cairo_fill(cr);
    } else if (const auto* c = std::get_if<SceneCircle>(&item)) {
      cv.set_color(c->color);
      cairo_new_sub_path(cr);
      cairo_arc(cr, c->cx, c->cy, c->r, 0.0, 2.0 * std::numbers::pi);
      cairo_fill(cr);
    } else if (const auto* t = std::get_if<SceneText>(&item)) {
      cv.text(t->x, t->y, t->text, t->size, t->color, t->anchor, t->vertical);
    }
  }
}

}  // namespace

RgbImage scene_raster(const Scene& scene) {
  Canvas cv(PictureFormat::Png, scene.width, scene.height, "plot");
  draw_scene(cv, scene);
  return cv.image();
}

void write_scene(const Scene& scene, PictureFormat format, const std::string& path,
                 const std::string& what) {
  if (format == PictureFormat::Png) {
    const RgbImage img = scene_raster(scene);
    write_png_rgb8(path, img.width, img.height, img.pixels, what);
    return;
  }
  Canvas cv(format, scene.width, scene.height, what);
  cv.set_title(scene.title);
  draw_scene(cv, scene);
  cv.write(path);
}

}  // namespace isoparam::detail
