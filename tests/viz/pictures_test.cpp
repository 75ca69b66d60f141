// Pictures of the results of the stages below: an alpha search's curve (from
// alpha_search.hpp) and the packed charts of flatten_disks (from charts.hpp).
#include "isoparam/pictures.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/synthetic.hpp"
#include "viz/picture_test_util.hpp"

namespace isoparam {
namespace {

std::string tmp(const std::string& name) {
  return std::string(ISOPARAM_TEST_TMP) + "/pictures_" + name;
}

TEST(AlphaSearch, PlotsShowTheCurve) {
  const AlphaSearchResult r =
      search_alpha([](double a) { return (a - 0.7) * (a - 0.7) + 1.0; }, {}, "planted");
  PlotOptions o;
  o.width = 640;
  o.height = 400;
  const RgbImage img = render_alpha_plot(r, o);
  ASSERT_EQ(img.width, 640u);
  ASSERT_EQ(img.height, 400u);
  std::size_t line_px = 0, red_px = 0, dark_px = 0;
  for (std::uint32_t y = 0; y < img.height; ++y)
    for (std::uint32_t x = 0; x < img.width; ++x) {
      const Rgb c = img.at(x, y);
      line_px += c == o.line_color;
      red_px += c == o.highlight_color;
      dark_px += c[0] < 128 && c[1] < 128 && c[2] < 128;
    }
  EXPECT_GT(line_px, 200u);  // points and segments
  EXPECT_GT(red_px, 20u);    // the best point and its label
  EXPECT_GT(dark_px, 500u);  // axes, ticks, labels (anti-aliased ink)
  const std::string svg = tmp("plot.svg");
  write_alpha_plot_svg(r, svg, o);
  const std::string text = test::slurp(svg);
  std::size_t points = 0, highlights = 0;
  for (const test::SvgPath& p : test::svg_paths(text)) {
    if (!p.filled()) continue;
    points += test::svg_color(p.style.at("fill")) == o.point_color;
    highlights += test::svg_color(p.style.at("fill")) == o.highlight_color;
  }
  EXPECT_EQ(points, r.curve.size());  // every point as a disc
  EXPECT_EQ(highlights, 1u);          // and the best one marked
  EXPECT_NE(text.find("<title>alpha search: planted"), std::string::npos);
  // The x label "alpha" is drawn: four glyphs more than with the label "a".
  PlotOptions short_label = o;
  short_label.x_label = "a";
  write_alpha_plot_svg(r, tmp("plot_a.svg"), short_label);
  EXPECT_EQ(test::svg_glyphs(text) - test::svg_glyphs(test::slurp(tmp("plot_a.svg"))), 4u);
  write_alpha_plot_png(r, tmp("plot.png"), o);
  std::ifstream png(tmp("plot.png"), std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
}

// The packed charts of the sphere (cut in two automatically) as SVG and PNG: both charts'
// network lines are drawn, in the picture's three family colours; a bad extension is refused.
TEST(ChartsPicture, DrawsThePackedCharts) {
  const DisksResult r = flatten_disks(*synthetic::sphere(24, 8.0), synthetic::sphere_iso);
  ASSERT_EQ(r.charts.size(), 2u);
  DomainPictureOptions o;
  o.size = 256;
  write_charts_picture(r.packed, tmp("sphere.svg"), o);
  write_charts_picture(r.packed, tmp("sphere.png"), o);
  EXPECT_GT(std::filesystem::file_size(tmp("sphere.svg")), 1000u);
  EXPECT_GT(std::filesystem::file_size(tmp("sphere.png")), 1000u);
  const DomainLines lines = domain_lines(r.packed.mesh, r.packed.tags);
  std::size_t stroked = 0;
  for (const test::SvgPath& p : test::svg_paths(test::slurp(tmp("sphere.svg"))))
    for (const Rgb& c : o.family_colors)
      stroked += p.style.count("stroke") && test::svg_color(p.style.at("stroke")) == c;
  EXPECT_EQ(stroked, lines.polylines.size());  // one stroked path per network line
  EXPECT_THROW(write_charts_picture(r.packed, tmp("sphere.bmp")), InvalidInput);
}

}  // namespace
}  // namespace isoparam
