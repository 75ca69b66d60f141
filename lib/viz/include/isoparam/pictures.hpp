#pragma once
// Pictures of the results of the stages below the pictures: the curve of an alpha search
// (alpha_search.hpp) and the packed charts of the multi-chart chain (charts.hpp). They are
// here, in the optional pictures stage, so that resample and pipeline need no drawing.
#include <string>

#include "isoparam/alpha_search.hpp"
#include "isoparam/charts.hpp"
#include "isoparam/plot.hpp"
#include "isoparam/render.hpp"

namespace isoparam {

/// The curve as a plot (alpha against objective, points and a line, the best alpha marked).
/// Empty title / labels are filled in ("alpha", the objective's name).
void write_alpha_plot_svg(const AlphaSearchResult& result, const std::string& path,
                          const PlotOptions& options = {});
RgbImage render_alpha_plot(const AlphaSearchResult& result, const PlotOptions& options = {});
void write_alpha_plot_png(const AlphaSearchResult& result, const std::string& path,
                          const PlotOptions& options = {});

/// The packed domain as a picture (.svg, .png or .pdf by extension): each chart's
/// triangulation, 4*-network lines and flipped triangles, as write_domain_picture() draws them.
void write_charts_picture(const PackedCharts& packed, const std::string& path,
                          const DomainPictureOptions& options = {});

}  // namespace isoparam
