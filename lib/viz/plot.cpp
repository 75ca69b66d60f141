// Line plots and histograms, laid out once as a scene (detail/scene.hpp) and drawn
// from it through Cairo as SVG, PDF or raster. Text is measured with the pictures' font, so
// the layout is the same in every format.
#include "isoparam/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "detail/canvas.hpp"
#include "detail/scene.hpp"
#include "isoparam/detail/image_io.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"

namespace isoparam {

using detail::Scene;
using detail::SceneCircle;
using detail::SceneLine;
using detail::SceneRect;
using detail::SceneText;

void PlotOptions::validate() const {
  if (width < 200 || width > 8192 || height < 200 || height > 8192)
    throw InvalidInput("plot: size " + std::to_string(width) + " x " + std::to_string(height) +
                       " must be in [200, 8192] pixels each");
  if (!(line_width > 0.0 && line_width <= 16.0))
    throw InvalidInput("plot: line_width " + format_double(line_width) + " must be in (0, 16]");
  if (!(point_radius >= 0.0 && point_radius <= 32.0))
    throw InvalidInput("plot: point_radius " + format_double(point_radius) + " must be in [0, 32]");
  if (font_scale < 1 || font_scale > 8)
    throw InvalidInput("plot: font_scale " + std::to_string(font_scale) + " must be in [1, 8]");
}

std::vector<double> nice_ticks(double lo, double hi, std::uint32_t target) {
  if (!(std::isfinite(lo) && std::isfinite(hi))) return {};
  if (hi < lo) std::swap(lo, hi);
  if (hi == lo) return {lo};
  target = std::max<std::uint32_t>(target, 2);
  const double raw = (hi - lo) / static_cast<double>(target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> ticks;
  const double first = std::ceil(lo / step - 1e-9);
  for (double k = first;; k += 1.0) {
    double t = k * step;
    if (t > hi + 1e-9 * step) break;
    if (std::abs(t) < 1e-12 * step) t = 0.0;
    ticks.push_back(t);
    if (ticks.size() > 1000) break;
  }
  return ticks;
}

namespace {

/// Label text of a tick value, with as many decimals as the tick step needs.
std::string tick_label(double v, double step) {
  char buf[64];
  const double av = std::max(std::abs(v), std::abs(step));
  if (av != 0.0 && (av >= 1e5 || av < 1e-3)) {
    std::snprintf(buf, sizeof buf, "%.3g", v);
  } else {
    const int decimals =
        step > 0.0 ? std::clamp(static_cast<int>(-std::floor(std::log10(step) + 1e-9)), 0, 8) : 0;
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  }
  std::string s = buf;
  if (s == "-0") s = "0";
  return s;
}

std::string value_label(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.5g", v);
  return buf;
}

/// The frame of a plot: data range -> pixel transform, axes, ticks, labels, title.
struct Frame {
  double left = 0, right = 0, top = 0, bottom = 0;  // plot area in pixels
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;            // data range
  double px(double x) const { return left + (x - x0) / (x1 - x0) * (right - left); }
  double py(double y) const { return bottom - (y - y0) / (y1 - y0) * (bottom - top); }
};

void pad_range(double& lo, double& hi, double fraction) {
  if (!(hi > lo)) {
    const double d = lo != 0.0 ? 0.05 * std::abs(lo) : 0.5;
    lo -= d;
    hi += d;
    return;
  }
  const double d = (hi - lo) * fraction;
  lo -= d;
  hi += d;
}

/// The font size of the plot's text, in pixels.
double text_size(const PlotOptions& o) { return 7.0 * static_cast<double>(o.font_scale); }

Frame make_frame(Scene& scene, const PlotOptions& o, double x0, double x1, double y0, double y1,
                 const std::string& title, const std::string& xl, const std::string& yl) {
  const double ts = text_size(o);
  const double cell = ts;  // room for a line of text
  Frame fr;
  fr.x0 = x0;
  fr.x1 = x1;
  fr.y0 = y0;
  fr.y1 = y1;
  const std::vector<double> yt = nice_ticks(y0, y1, 6);
  const double ystep = yt.size() > 1 ? yt[1] - yt[0] : std::abs(y1 - y0);
  double label_w = 0.0;
  for (double t : yt) label_w = std::max(label_w, detail::text_advance(tick_label(t, ystep), ts));
  fr.left = 14.0 + (yl.empty() ? 0.0 : cell + 10.0) + label_w + 10.0;
  fr.right = static_cast<double>(o.width) - 24.0;
  fr.top = 14.0 + (title.empty() ? 0.0 : cell + 14.0);
  fr.bottom =
      static_cast<double>(o.height) - (14.0 + (xl.empty() ? 0.0 : cell + 10.0) + cell + 12.0);
  const std::vector<double> xt = nice_ticks(x0, x1, 8);
  const double xstep = xt.size() > 1 ? xt[1] - xt[0] : std::abs(x1 - x0);

  for (double t : xt)
    scene.items.push_back(SceneLine{fr.px(t), fr.top, fr.px(t), fr.bottom, 1.0, o.grid_color});
  for (double t : yt)
    scene.items.push_back(SceneLine{fr.left, fr.py(t), fr.right, fr.py(t), 1.0, o.grid_color});
  scene.items.push_back(SceneLine{fr.left, fr.bottom, fr.right, fr.bottom, 1.5, o.axis_color});
  scene.items.push_back(SceneLine{fr.left, fr.top, fr.left, fr.bottom, 1.5, o.axis_color});
  for (double t : xt) {
    scene.items.push_back(
        SceneLine{fr.px(t), fr.bottom, fr.px(t), fr.bottom + 6.0, 1.5, o.axis_color});
    scene.items.push_back(SceneText{fr.px(t), fr.bottom + 10.0 + 0.5 * cell, tick_label(t, xstep),
                                    o.axis_color, 0, false, ts});
  }
  for (double t : yt) {
    scene.items.push_back(SceneLine{fr.left - 6.0, fr.py(t), fr.left, fr.py(t), 1.5, o.axis_color});
    scene.items.push_back(
        SceneText{fr.left - 10.0, fr.py(t), tick_label(t, ystep), o.axis_color, 1, false, ts});
  }
  if (!title.empty())
    scene.items.push_back(SceneText{0.5 * (fr.left + fr.right), 14.0 + 0.5 * cell, title,
                                    o.axis_color, 0, false, ts});
  if (!xl.empty())
    scene.items.push_back(SceneText{0.5 * (fr.left + fr.right),
                                    static_cast<double>(o.height) - 14.0 - 0.5 * cell, xl,
                                    o.axis_color, 0, false, ts});
  if (!yl.empty())
    scene.items.push_back(
        SceneText{14.0 + 0.5 * cell, 0.5 * (fr.top + fr.bottom), yl, o.axis_color, 0, true, ts});
  return fr;
}

Scene line_plot_scene(std::span<const double> x, std::span<const double> y, const PlotOptions& o,
                      std::int64_t highlight) {
  o.validate();
  if (x.size() != y.size())
    throw InvalidInput("line plot: " + std::to_string(x.size()) + " x values but " +
                       std::to_string(y.size()) + " y values; pass one y per x");
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  std::size_t finite = 0;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i])) {
      ++finite;
      x0 = std::min(x0, x[i]);
      x1 = std::max(x1, x[i]);
      y0 = std::min(y0, y[i]);
      y1 = std::max(y1, y[i]);
    }
  if (finite == 0)
    throw InvalidInput("line plot: no point with finite coordinates among " +
                       std::to_string(x.size()));
  pad_range(x0, x1, 0.03);
  pad_range(y0, y1, 0.08);
  Scene scene{o.width, o.height, o.background, o.title, {}};
  const Frame fr = make_frame(scene, o, x0, x1, y0, y1, o.title, o.x_label, o.y_label);
  for (std::size_t i = 1; i < x.size(); ++i) {
    const bool a = std::isfinite(x[i - 1]) && std::isfinite(y[i - 1]);
    const bool b = std::isfinite(x[i]) && std::isfinite(y[i]);
    if (a && b)
      scene.items.push_back(SceneLine{fr.px(x[i - 1]), fr.py(y[i - 1]), fr.px(x[i]), fr.py(y[i]),
                                      o.line_width, o.line_color});
  }
  if (o.point_radius > 0.0)
    for (std::size_t i = 0; i < x.size(); ++i)
      if (std::isfinite(x[i]) && std::isfinite(y[i]))
        scene.items.push_back(SceneCircle{fr.px(x[i]), fr.py(y[i]), o.point_radius, o.point_color});
  if (highlight >= 0 && static_cast<std::size_t>(highlight) < x.size()) {
    const auto h = static_cast<std::size_t>(highlight);
    if (std::isfinite(x[h]) && std::isfinite(y[h])) {
      const double cx = fr.px(x[h]), cy = fr.py(y[h]);
      scene.items.push_back(SceneCircle{cx, cy, o.point_radius + 3.0, o.highlight_color});
      std::string label = "(";  // appended piecewise: GCC 12 warns falsely on "(" + string
      label += value_label(x[h]);
      label += ", ";
      label += value_label(y[h]);
      label += ")";
      const double ts = text_size(o);
      const double w = detail::text_advance(label, ts);
      // Keep the label inside the plot area.
      const bool right_side = cx + 12.0 + w <= fr.right;
      const double ly = cy - ts - 6.0 < fr.top ? cy + ts + 6.0 : cy - ts;
      scene.items.push_back(SceneText{right_side ? cx + 10.0 : cx - 10.0, ly, label,
                                      o.highlight_color, right_side ? -1 : 1, false, ts});
    }
  }
  return scene;
}

Scene histogram_scene(const Histogram& h, const PlotOptions& o) {
  o.validate();
  if (h.counts.empty() || !(std::isfinite(h.lo) && std::isfinite(h.hi) && h.lo < h.hi))
    throw InvalidInput("histogram plot: the histogram has " + std::to_string(h.counts.size()) +
                       " bins over [" + format_double(h.lo) + ", " + format_double(h.hi) +
                       "]; it needs at least one bin over a finite range lo < hi");
  std::uint64_t top = 0, total = h.below + h.above;
  for (std::uint64_t c : h.counts) {
    top = std::max(top, c);
    total += c;
  }
  double y1 = static_cast<double>(std::max<std::uint64_t>(top, 1)) * 1.08;
  Scene scene{o.width, o.height, o.background, o.title, {}};
  const std::string yl = o.y_label.empty() ? "count" : o.y_label;
  const Frame fr = make_frame(scene, o, h.lo, h.hi, 0.0, y1, o.title, o.x_label, yl);
  const double bw = (h.hi - h.lo) / static_cast<double>(h.counts.size());
  for (std::size_t b = 0; b < h.counts.size(); ++b) {
    if (h.counts[b] == 0) continue;
    const double xa = fr.px(h.lo + bw * static_cast<double>(b)),
                 xb = fr.px(h.lo + bw * static_cast<double>(b + 1));
    const double gap = xb - xa > 4.0 ? 1.0 : 0.0;
    scene.items.push_back(SceneRect{xa + gap, fr.py(static_cast<double>(h.counts[b])), xb - gap,
                                    fr.bottom, o.line_color});
  }
  const std::string note = "total " + std::to_string(total) + ", below " + std::to_string(h.below) +
                           ", above " + std::to_string(h.above);
  scene.items.push_back(SceneText{fr.right - 4.0, fr.top + 4.0 + 0.5 * text_size(o), note,
                                  (h.below + h.above) > 0 ? o.highlight_color : o.axis_color, 1,
                                  false, text_size(o)});
  return scene;
}

}  // namespace

void write_rgb_png(const RgbImage& image, const std::string& path) {
  detail::write_png_rgb8(path, image.width, image.height, image.pixels, "PNG");
}

void write_line_plot_svg(std::span<const double> x, std::span<const double> y,
                         const std::string& path, const PlotOptions& options,
                         std::int64_t highlight) {
  detail::write_scene(line_plot_scene(x, y, options, highlight), PictureFormat::Svg, path,
                      "plot SVG");
}

RgbImage render_line_plot(std::span<const double> x, std::span<const double> y,
                          const PlotOptions& options, std::int64_t highlight) {
  return detail::scene_raster(line_plot_scene(x, y, options, highlight));
}

void write_line_plot_png(std::span<const double> x, std::span<const double> y,
                         const std::string& path, const PlotOptions& options,
                         std::int64_t highlight) {
  detail::write_scene(line_plot_scene(x, y, options, highlight), PictureFormat::Png, path,
                      "plot PNG");
}

void write_line_plot_pdf(std::span<const double> x, std::span<const double> y,
                         const std::string& path, const PlotOptions& options,
                         std::int64_t highlight) {
  detail::write_scene(line_plot_scene(x, y, options, highlight), PictureFormat::Pdf, path,
                      "plot PDF");
}

void write_line_plot(std::span<const double> x, std::span<const double> y, const std::string& path,
                     const PlotOptions& options, std::int64_t highlight) {
  const PictureFormat f = picture_format(path);
  detail::write_scene(line_plot_scene(x, y, options, highlight), f, path, "plot");
}

Histogram make_histogram(std::span<const double> values, std::uint32_t bins, double lo, double hi) {
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi))
    throw InvalidInput("histogram: range [" + format_double(lo) + ", " + format_double(hi) +
                       "] must be finite with lo < hi");
  if (bins < 1 || bins > 100000)
    throw InvalidInput("histogram: " + std::to_string(bins) + " bins; use 1 to 100000");
  Histogram h;
  h.lo = lo;
  h.hi = hi;
  h.counts.assign(bins, 0);
  const double scale = static_cast<double>(bins) / (hi - lo);
  for (double v : values) {
    if (std::isnan(v)) continue;
    if (v < lo) {
      ++h.below;
    } else if (v >= hi) {
      ++h.above;
    } else {
      const auto b = std::min<std::size_t>(static_cast<std::size_t>((v - lo) * scale), bins - 1);
      ++h.counts[b];
    }
  }
  return h;
}

void write_histogram_svg(const Histogram& histogram, const std::string& path,
                         const PlotOptions& options) {
  detail::write_scene(histogram_scene(histogram, options), PictureFormat::Svg, path,
                      "histogram SVG");
}

RgbImage render_histogram(const Histogram& histogram, const PlotOptions& options) {
  return detail::scene_raster(histogram_scene(histogram, options));
}

void write_histogram_png(const Histogram& histogram, const std::string& path,
                         const PlotOptions& options) {
  detail::write_scene(histogram_scene(histogram, options), PictureFormat::Png, path,
                      "histogram PNG");
}

void write_histogram_pdf(const Histogram& histogram, const std::string& path,
                         const PlotOptions& options) {
  detail::write_scene(histogram_scene(histogram, options), PictureFormat::Pdf, path,
                      "histogram PDF");
}

void write_histogram(const Histogram& histogram, const std::string& path,
                     const PlotOptions& options) {
  const PictureFormat f = picture_format(path);
  detail::write_scene(histogram_scene(histogram, options), f, path, "histogram");
}

std::vector<std::string> write_quality_histograms(const QualityReport& report,
                                                  const std::string& prefix, bool png) {
  return write_quality_histograms(report, prefix, png ? PictureFormat::Png : PictureFormat::Svg);
}

std::vector<std::string> write_quality_histograms(const QualityReport& report,
                                                  const std::string& prefix, PictureFormat format) {
  static constexpr const char* kExt[3] = {".svg", ".png", ".pdf"};
  const std::string ext = kExt[static_cast<int>(format)];
  PlotOptions a;
  a.title = "angle distortion (" + std::to_string(report.valid) + " triangles)";
  a.x_label = "\u03c3\u2081 / \u03c3\u2082";  // sigma1 / sigma2
  PlotOptions r;
  r.title = "area distortion (" + std::to_string(report.valid) + " triangles)";
  r.x_label = "log area ratio";
  const std::vector<std::string> paths{prefix + "_angle" + ext, prefix + "_area" + ext};
  detail::write_scene(histogram_scene(report.angle_histogram, a), format, paths[0], "histogram");
  detail::write_scene(histogram_scene(report.area_histogram, r), format, paths[1], "histogram");
  return paths;
}

}  // namespace isoparam
