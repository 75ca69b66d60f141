#pragma once
// Small plots without a display: a line plot (x against y, points and a polyline) and a
// histogram (bars), laid out once and drawn through Cairo as SVG, PDF or an RGB raster / PNG,
// with text in DejaVu Sans. Axes get "nice" ticks (1, 2, 5 times a power of ten) with
// labels. Drawing is serial and in a fixed order: the same bytes for any thread count.
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "isoparam/quality.hpp"  // Histogram
#include "isoparam/render.hpp"   // Rgb, RgbImage

namespace isoparam {

struct PlotOptions {
  std::uint32_t width = 800, height = 500;  ///< pixels (SVG user units); each in [200, 8192]
  std::string title;
  std::string x_label, y_label;
  Rgb background{255, 255, 255};
  Rgb axis_color{40, 40, 40};
  Rgb grid_color{225, 225, 225};
  Rgb line_color{31, 119, 180};
  Rgb point_color{31, 119, 180};
  Rgb highlight_color{214, 39, 40};  ///< the marked point / the out-of-range counts
  double line_width = 2.0;           ///< pixels, in (0, 16]
  double point_radius = 3.5;         ///< pixels, in [0, 32]
  /// Text size: the font's em is 7 * font_scale pixels (cap height about 5 * font_scale);
  /// in [1, 8].
  std::uint32_t font_scale = 2;
  void validate() const;
};

/// Points (x[i], y[i]) joined in the given order; non-finite points are left out (and break
/// the line). `highlight` (an index, or -1) is drawn larger in highlight_color with its
/// coordinates. Throws InvalidInput if x and y differ in size or no point is finite.
void write_line_plot_svg(std::span<const double> x, std::span<const double> y,
                         const std::string& path, const PlotOptions& options = {},
                         std::int64_t highlight = -1);
RgbImage render_line_plot(std::span<const double> x, std::span<const double> y,
                          const PlotOptions& options = {}, std::int64_t highlight = -1);
void write_line_plot_png(std::span<const double> x, std::span<const double> y,
                         const std::string& path, const PlotOptions& options = {},
                         std::int64_t highlight = -1);
void write_line_plot_pdf(std::span<const double> x, std::span<const double> y,
                         const std::string& path, const PlotOptions& options = {},
                         std::int64_t highlight = -1);
/// One of the three above by the path's extension (picture_format()).
void write_line_plot(std::span<const double> x, std::span<const double> y, const std::string& path,
                     const PlotOptions& options = {}, std::int64_t highlight = -1);

/// Counts of `values` in `bins` equal bins over [lo, hi) (as quality.hpp's Histogram:
/// below lo / at or above hi counted apart; NaN counted in neither, skipped). Throws
/// InvalidInput unless lo < hi are finite and bins in [1, 100000].
Histogram make_histogram(std::span<const double> values, std::uint32_t bins, double lo, double hi);

/// Bars over [lo, hi]; the below / above counts written beside the axis.
void write_histogram_svg(const Histogram& histogram, const std::string& path,
                         const PlotOptions& options = {});
RgbImage render_histogram(const Histogram& histogram, const PlotOptions& options = {});
void write_histogram_png(const Histogram& histogram, const std::string& path,
                         const PlotOptions& options = {});
void write_histogram_pdf(const Histogram& histogram, const std::string& path,
                         const PlotOptions& options = {});
/// One of the three above by the path's extension (picture_format()).
void write_histogram(const Histogram& histogram, const std::string& path,
                     const PlotOptions& options = {});

/// The angle- and area-distortion histograms of a quality report, written as
/// `prefix + "_angle.svg"` / `"_area.svg"` (or .png when png is true); returns the paths.
std::vector<std::string> write_quality_histograms(const QualityReport& report,
                                                  const std::string& prefix, bool png = false);
/// The same in any picture format (`prefix + "_angle.pdf"`, ...).
std::vector<std::string> write_quality_histograms(const QualityReport& report,
                                                  const std::string& prefix, PictureFormat format);

/// "Nice" tick positions covering [lo, hi]: multiples of 1, 2 or 5 times a power of ten,
/// about `target` of them, all inside [lo, hi]. lo == hi gives {lo}.
std::vector<double> nice_ticks(double lo, double hi, std::uint32_t target = 6);

/// Writes an RGB raster as an 8-bit PNG (the one PNG writer of the pictures, libpng). Throws
/// InvalidInput for an inconsistent image, IoError naming the path (the partial file is removed).
void write_rgb_png(const RgbImage& image, const std::string& path);

}  // namespace isoparam
