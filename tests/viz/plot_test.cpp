// Plots: ticks, histograms, line plots, the font, and the quality histograms.
#include "isoparam/plot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "isoparam/error.hpp"
#include "isoparam/quality.hpp"
#include "viz/detail/font.hpp"
#include "resample/resample_test_util.hpp"

namespace isoparam {
namespace {

std::string tmp(const std::string& name) {
  return std::string(ISOPARAM_TEST_TMP) + "/plot_" + name;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

TEST(Plot, NiceTicks) {
  EXPECT_EQ(nice_ticks(0.0, 1.0, 5),
            (std::vector<double>{0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0}));
  const std::vector<double> t = nice_ticks(-0.5, 2.5, 6);
  ASSERT_EQ(t.size(), 7u);
  EXPECT_EQ(t.front(), -0.5);
  EXPECT_EQ(t.back(), 2.5);
  const std::vector<double> big = nice_ticks(-3.7, 1234.5, 6);
  ASSERT_GE(big.size(), 2u);
  const double step = big[1] - big[0];
  EXPECT_TRUE(step == 100.0 || step == 200.0 || step == 500.0) << step;
  for (double x : big) {
    EXPECT_GE(x, -3.7);
    EXPECT_LE(x, 1234.5);
    EXPECT_EQ(std::fmod(x, step), 0.0);
  }
  EXPECT_EQ(nice_ticks(2.0, 2.0), (std::vector<double>{2.0}));
  EXPECT_TRUE(nice_ticks(0.0, std::nan("")).empty());
  const std::vector<double> small = nice_ticks(1e-7, 5e-7, 4);
  EXPECT_GE(small.size(), 3u);
}

TEST(Plot, MakeHistogramCountsEveryValueOnce) {
  const std::vector<double> v{-1.0, 0.0, 0.1, 0.5, 0.99, 1.0, 2.0, std::nan(""), 0.25};
  const Histogram h = make_histogram(v, 4, 0.0, 1.0);
  EXPECT_EQ(h.counts, (std::vector<std::uint64_t>{2, 1, 1, 1}));
  EXPECT_EQ(h.below, 1u);
  EXPECT_EQ(h.above, 2u);
  EXPECT_THROW(make_histogram(v, 0, 0.0, 1.0), InvalidInput);
  EXPECT_THROW(make_histogram(v, 4, 1.0, 1.0), InvalidInput);
}

TEST(Plot, HistogramSvgAndRaster) {
  std::vector<double> v;
  for (int i = 0; i < 1000; ++i)
    v.push_back(1.0 + 2.0 * std::pow(static_cast<double>(i) / 1000.0, 2.0));
  v.push_back(5.0);
  const Histogram h = make_histogram(v, 20, 1.0, 3.0);
  PlotOptions o;
  o.title = "sigma1 / sigma2 <test> & more";
  o.x_label = "ratio";
  write_histogram_svg(h, tmp("hist.svg"), o);
  const std::string svg = slurp(tmp("hist.svg"));
  std::size_t nonempty = 0;
  for (std::uint64_t c : h.counts) nonempty += c > 0;
  EXPECT_EQ(count(svg, "<rect"), nonempty + 1);  // bars and the background
  EXPECT_NE(svg.find("&lt;test&gt; &amp; more"), std::string::npos);
  EXPECT_NE(svg.find("above 1"), std::string::npos);
  const RgbImage img = render_histogram(h, o);
  ASSERT_EQ(img.width, 800u);
  ASSERT_EQ(img.height, 500u);
  std::size_t bar = 0;
  for (std::uint32_t y = 0; y < img.height; ++y)
    for (std::uint32_t x = 0; x < img.width; ++x) bar += img.at(x, y) == o.line_color;
  EXPECT_GT(bar, 20000u);
  write_histogram_png(h, tmp("hist.png"), o);
  EXPECT_GT(std::filesystem::file_size(tmp("hist.png")), 1000u);
}

TEST(Plot, LinePlotSkipsNonFinitePoints) {
  const std::vector<double> x{0, 1, 2, 3, 4}, y{1, 4, std::nan(""), 9, 16};
  write_line_plot_svg(x, y, tmp("line.svg"), {}, 3);
  const std::string svg = slurp(tmp("line.svg"));
  EXPECT_EQ(count(svg, "<circle"), 4u + 1u);  // finite points plus the highlight
  EXPECT_NE(svg.find("(3, 9)"), std::string::npos);
  const std::vector<double> bad{1, 2};
  EXPECT_THROW(render_line_plot(x, bad), InvalidInput);
  const std::vector<double> nans{std::nan(""), std::nan("")};
  EXPECT_THROW(render_line_plot(nans, nans), InvalidInput);
  PlotOptions o;
  o.width = 100;
  EXPECT_THROW(render_line_plot(x, y, o), InvalidInput);
}

TEST(Plot, FontCoversPrintableAscii) {
  for (int c = 33; c <= 126; ++c) {
    int ink = 0;
    for (int y = 0; y < detail::kGlyphHeight; ++y)
      for (int x = 0; x < detail::kGlyphWidth; ++x)
        ink += detail::glyph_pixel(static_cast<char>(c), x, y);
    EXPECT_GT(ink, 0) << "character " << c;
  }
  for (int y = 0; y < detail::kGlyphHeight; ++y)
    for (int x = 0; x < detail::kGlyphWidth; ++x) EXPECT_FALSE(detail::glyph_pixel(' ', x, y));
  // Distinct glyphs for the characters of numbers.
  const std::string digits = "0123456789.-+e";
  for (std::size_t i = 0; i < digits.size(); ++i)
    for (std::size_t j = i + 1; j < digits.size(); ++j) {
      bool same = true;
      for (int y = 0; y < detail::kGlyphHeight; ++y)
        for (int x = 0; x < detail::kGlyphWidth; ++x)
          same =
              same && detail::glyph_pixel(digits[i], x, y) == detail::glyph_pixel(digits[j], x, y);
      EXPECT_FALSE(same) << digits[i] << " and " << digits[j];
    }
}

TEST(Plot, QualityHistograms) {
  test::UvMesh m = test::hemisphere(1.0, 10, 30);
  const QualityReport q = quality(m.mesh, m.uv);
  for (const bool png : {false, true}) {
    const std::vector<std::string> paths = write_quality_histograms(q, tmp("quality"), png);
    ASSERT_EQ(paths.size(), 2u);
    for (const std::string& p : paths) {
      EXPECT_TRUE(std::filesystem::exists(p)) << p;
      EXPECT_GT(std::filesystem::file_size(p), 500u);
    }
  }
  EXPECT_NE(slurp(tmp("quality_angle.svg")).find("angle distortion"), std::string::npos);
}

}  // namespace
}  // namespace isoparam
