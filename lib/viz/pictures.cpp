// Pictures of an alpha search's curve and of packed charts (pictures.hpp).
#include "isoparam/pictures.hpp"

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "isoparam/format.hpp"

namespace isoparam {

namespace {

PlotOptions alpha_plot_options(const AlphaSearchResult& r, PlotOptions o) {
  if (o.title.empty()) {
    o.title = "alpha search: " + r.objective;
    if (!std::isnan(r.best_alpha))
      o.title += " (best alpha " + format_double(std::round(r.best_alpha * 1e4) / 1e4) + ")";
  }
  if (o.x_label.empty()) o.x_label = "alpha";
  if (o.y_label.empty()) o.y_label = r.objective;
  return o;
}

void curve_arrays(const AlphaSearchResult& r, std::vector<double>& x, std::vector<double>& y,
                  std::int64_t& highlight) {
  highlight = -1;
  for (const AlphaSample& s : r.curve) {
    if (s.alpha == r.best_alpha && !std::isnan(r.best_alpha))
      highlight = static_cast<std::int64_t>(x.size());
    x.push_back(s.alpha);
    y.push_back(s.objective);
  }
}

}  // namespace

void write_alpha_plot_svg(const AlphaSearchResult& result, const std::string& path,
                          const PlotOptions& options) {
  std::vector<double> x, y;
  std::int64_t h = -1;
  curve_arrays(result, x, y, h);
  write_line_plot_svg(x, y, path, alpha_plot_options(result, options), h);
}

RgbImage render_alpha_plot(const AlphaSearchResult& result, const PlotOptions& options) {
  std::vector<double> x, y;
  std::int64_t h = -1;
  curve_arrays(result, x, y, h);
  return render_line_plot(x, y, alpha_plot_options(result, options), h);
}

void write_alpha_plot_png(const AlphaSearchResult& result, const std::string& path,
                          const PlotOptions& options) {
  std::vector<double> x, y;
  std::int64_t h = -1;
  curve_arrays(result, x, y, h);
  write_line_plot_png(x, y, path, alpha_plot_options(result, options), h);
}

void write_charts_picture(const PackedCharts& packed, const std::string& path,
                          const DomainPictureOptions& options) {
  picture_format(path);  // a bad extension is refused before the lines are built
  write_domain_picture(packed.mesh, packed.uv, domain_lines(packed.mesh, packed.tags), path,
                       options);
}

}  // namespace isoparam
