// Scene -> SVG and scene -> raster. The raster is kept in floating point (linear blending of
// the 8-bit colours) and quantized once at the end. Lines are anti-aliased by coverage: a
// pixel at distance d from the segment (round caps) gets opacity clamp(w/2 + 1/2 - d, 0, 1);
// discs likewise with clamp(r + 1/2 - d, 0, 1).
#include "detail/scene.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string>
#include <string_view>

#include "isoparam/format.hpp"
#include "isoparam/vec.hpp"  // format_double
#include "detail/font.hpp"

namespace isoparam::detail {

std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

double text_width(const std::string& text, std::uint32_t scale) {
  if (text.empty()) return 0.0;
  return static_cast<double>(scale) *
         static_cast<double>(kGlyphAdvance * static_cast<int>(text.size()) -
                             (kGlyphAdvance - kGlyphWidth));
}

namespace {

std::string rgb_text(const Rgb& c) {
  std::string s = "rgb(";
  s += std::to_string(c[0]);
  s += ',';
  s += std::to_string(c[1]);
  s += ',';
  s += std::to_string(c[2]);
  s += ')';
  return s;
}

/// Appends the pieces (GCC 12 warns falsely on chains of "literal" + std::string).
void put(std::string& s, std::initializer_list<std::string_view> pieces) {
  for (std::string_view p : pieces) s.append(p.data(), p.size());
}

std::string f(double x) {
  // Pixel coordinates to 1/1000 pixel are plenty and keep the files small.
  const double r = std::round(x * 1000.0) / 1000.0;
  return format_double(r == 0.0 ? 0.0 : r);
}

struct Raster {
  std::uint32_t w, h;
  std::vector<float> px;  // 3 per pixel, 0..255

  void blend(std::int64_t x, std::int64_t y, const Rgb& c, double a) {
    if (x < 0 || y < 0 || x >= static_cast<std::int64_t>(w) || y >= static_cast<std::int64_t>(h) ||
        a <= 0.0)
      return;
    a = std::min(a, 1.0);
    float* p = px.data() + (static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)) * 3;
    for (int k = 0; k < 3; ++k)
      p[k] = static_cast<float>(p[k] * (1.0 - a) +
                                static_cast<double>(c[static_cast<std::size_t>(k)]) * a);
  }

  void line(const SceneLine& l) {
    const double hw = 0.5 * std::max(l.width, 0.0);
    const double pad = hw + 1.0;
    const auto x0 = static_cast<std::int64_t>(std::floor(std::min(l.x0, l.x1) - pad));
    const auto x1 = static_cast<std::int64_t>(std::ceil(std::max(l.x0, l.x1) + pad));
    const auto y0 = static_cast<std::int64_t>(std::floor(std::min(l.y0, l.y1) - pad));
    const auto y1 = static_cast<std::int64_t>(std::ceil(std::max(l.y0, l.y1) + pad));
    const double dx = l.x1 - l.x0, dy = l.y1 - l.y0, len2 = dx * dx + dy * dy;
    for (std::int64_t y = std::max<std::int64_t>(y0, 0); y <= std::min<std::int64_t>(y1, h - 1);
         ++y)
      for (std::int64_t x = std::max<std::int64_t>(x0, 0); x <= std::min<std::int64_t>(x1, w - 1);
           ++x) {
        const double px_ = static_cast<double>(x) + 0.5, py = static_cast<double>(y) + 0.5;
        double t = len2 > 0.0 ? ((px_ - l.x0) * dx + (py - l.y0) * dy) / len2 : 0.0;
        t = std::clamp(t, 0.0, 1.0);
        const double ex = px_ - (l.x0 + t * dx), ey = py - (l.y0 + t * dy);
        const double d = std::sqrt(ex * ex + ey * ey);
        const double a = l.width >= 1.0 ? std::clamp(hw + 0.5 - d, 0.0, 1.0)
                                        : l.width * std::clamp(1.0 - d, 0.0, 1.0);
        blend(x, y, l.color, a);
      }
  }

  void rect(const SceneRect& r) {
    const double xa = std::min(r.x0, r.x1), xb = std::max(r.x0, r.x1);
    const double ya = std::min(r.y0, r.y1), yb = std::max(r.y0, r.y1);
    for (auto y = static_cast<std::int64_t>(std::floor(ya)); static_cast<double>(y) < yb; ++y)
      for (auto x = static_cast<std::int64_t>(std::floor(xa)); static_cast<double>(x) < xb; ++x) {
        // Coverage of the pixel square by the rectangle.
        const double cx =
            std::min(xb, static_cast<double>(x + 1)) - std::max(xa, static_cast<double>(x));
        const double cy =
            std::min(yb, static_cast<double>(y + 1)) - std::max(ya, static_cast<double>(y));
        blend(x, y, r.color, std::max(cx, 0.0) * std::max(cy, 0.0));
      }
  }

  void circle(const SceneCircle& c) {
    const auto x0 = static_cast<std::int64_t>(std::floor(c.cx - c.r - 1.0));
    const auto x1 = static_cast<std::int64_t>(std::ceil(c.cx + c.r + 1.0));
    const auto y0 = static_cast<std::int64_t>(std::floor(c.cy - c.r - 1.0));
    const auto y1 = static_cast<std::int64_t>(std::ceil(c.cy + c.r + 1.0));
    for (std::int64_t y = y0; y <= y1; ++y)
      for (std::int64_t x = x0; x <= x1; ++x) {
        const double d =
            std::hypot(static_cast<double>(x) + 0.5 - c.cx, static_cast<double>(y) + 0.5 - c.cy);
        blend(x, y, c.color, std::clamp(c.r + 0.5 - d, 0.0, 1.0));
      }
  }

  void text(const SceneText& t) {
    const double s = static_cast<double>(t.scale);
    const double len = text_width(t.text, t.scale);
    const double start = t.anchor < 0 ? 0.0 : (t.anchor == 0 ? -0.5 * len : -len);
    const double half_h = 0.5 * kGlyphHeight * s;
    for (std::size_t i = 0; i < t.text.size(); ++i)
      for (int gy = 0; gy < kGlyphHeight; ++gy)
        for (int gx = 0; gx < kGlyphWidth; ++gx) {
          if (!glyph_pixel(t.text[i], gx, gy)) continue;
          // Along the text: a, across (downward on the page for horizontal text): b.
          const double a = start + (static_cast<double>(i) * kGlyphAdvance + gx) * s;
          const double b = -half_h + gy * s;
          double x, y;
          if (!t.vertical) {
            x = t.x + a;
            y = t.y + b;
          } else {  // rotated 90 degrees counter-clockwise: text reads upward
            x = t.x + b;
            y = t.y - a - s;
          }
          rect({std::round(x), std::round(y), std::round(x) + s, std::round(y) + s, t.color});
        }
  }
};

}  // namespace

std::string scene_svg(const Scene& scene) {
  std::string s;
  const std::string w = std::to_string(scene.width), h = std::to_string(scene.height);
  put(s, {"<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"});
  put(s, {"<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"", w, "\" height=\"", h,
          "\" viewBox=\"0 0 ", w, " ", h, "\">\n"});
  put(s, {"<rect x=\"0\" y=\"0\" width=\"", w, "\" height=\"", h, "\" fill=\"",
          rgb_text(scene.background), "\"/>\n"});
  for (const SceneItem& item : scene.items) {
    if (const auto* l = std::get_if<SceneLine>(&item)) {
      put(s, {"<line x1=\"", f(l->x0), "\" y1=\"", f(l->y0), "\" x2=\"", f(l->x1), "\" y2=\"",
              f(l->y1), "\" stroke=\"", rgb_text(l->color), "\" stroke-width=\"", f(l->width),
              "\" stroke-linecap=\"round\"/>\n"});
    } else if (const auto* r = std::get_if<SceneRect>(&item)) {
      put(s, {"<rect x=\"", f(std::min(r->x0, r->x1)), "\" y=\"", f(std::min(r->y0, r->y1)),
              "\" width=\"", f(std::abs(r->x1 - r->x0)), "\" height=\"", f(std::abs(r->y1 - r->y0)),
              "\" fill=\"", rgb_text(r->color), "\"/>\n"});
    } else if (const auto* c = std::get_if<SceneCircle>(&item)) {
      put(s, {"<circle cx=\"", f(c->cx), "\" cy=\"", f(c->cy), "\" r=\"", f(c->r), "\" fill=\"",
              rgb_text(c->color), "\"/>\n"});
    } else if (const auto* t = std::get_if<SceneText>(&item)) {
      const char* anchor = t->anchor < 0 ? "start" : (t->anchor == 0 ? "middle" : "end");
      // Glyph cells are 7 font pixels high; a sans-serif cap height is about 0.7 em.
      const double size = 10.0 * static_cast<double>(t->scale);
      put(s, {"<text x=\"", f(t->x), "\" y=\"", f(t->y),
              "\" dy=\"0.35em\" font-family=\"sans-serif\" font-size=\"", f(size),
              "\" text-anchor=\"", anchor, "\" fill=\"", rgb_text(t->color), "\""});
      if (t->vertical) put(s, {" transform=\"rotate(-90 ", f(t->x), " ", f(t->y), ")\""});
      put(s, {">", xml_escape(t->text), "</text>\n"});
    }
  }
  s += "</svg>\n";
  return s;
}

RgbImage scene_raster(const Scene& scene) {
  Raster r{scene.width, scene.height, {}};
  r.px.resize(static_cast<std::size_t>(scene.width) * scene.height * 3);
  for (std::size_t i = 0; i < r.px.size(); ++i) r.px[i] = scene.background[i % 3];
  for (const SceneItem& item : scene.items) {
    if (const auto* l = std::get_if<SceneLine>(&item))
      r.line(*l);
    else if (const auto* q = std::get_if<SceneRect>(&item))
      r.rect(*q);
    else if (const auto* c = std::get_if<SceneCircle>(&item))
      r.circle(*c);
    else if (const auto* t = std::get_if<SceneText>(&item))
      r.text(*t);
  }
  RgbImage img;
  img.width = scene.width;
  img.height = scene.height;
  img.pixels.resize(r.px.size());
  for (std::size_t i = 0; i < r.px.size(); ++i)
    img.pixels[i] = static_cast<std::uint8_t>(std::lround(std::clamp(r.px[i], 0.0f, 255.0f)));
  return img;
}

}  // namespace isoparam::detail
