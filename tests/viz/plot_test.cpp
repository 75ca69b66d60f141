// Plots: ticks, histograms, line plots, the font (real glyphs, measured and drawn alike in
// every format), and the quality histograms.
#include "isoparam/plot.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "isoparam/error.hpp"
#include "isoparam/quality.hpp"
#include "resample/resample_test_util.hpp"
#include "viz/detail/canvas.hpp"
#include "viz/picture_test_util.hpp"

namespace isoparam {
namespace {

std::string tmp(const std::string& name) {
  return std::string(ISOPARAM_TEST_TMP) + "/plot_" + name;
}

using test::count;
using test::slurp;

/// Pixels of `img` inside [x0, x1) x [y0, y1) darker than 128 in every channel: text ink.
std::size_t ink(const RgbImage& img, std::uint32_t x0, std::uint32_t y0, std::uint32_t x1,
                std::uint32_t y1) {
  std::size_t n = 0;
  for (std::uint32_t y = y0; y < y1; ++y)
    for (std::uint32_t x = x0; x < x1; ++x) {
      const Rgb c = img.at(x, y);
      n += c[0] < 128 && c[1] < 128 && c[2] < 128;
    }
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
  EXPECT_EQ(test::check_well_formed(svg), "svg");
  EXPECT_NE(svg.find("viewBox=\"0 0 800 500\""), std::string::npos);
  EXPECT_EQ(count(svg, "<rect"), 1u);  // the background
  // One filled path per non-empty bar, in the bar colour.
  std::size_t nonempty = 0, bars = 0;
  for (std::uint64_t c : h.counts) nonempty += c > 0;
  for (const test::SvgPath& p : test::svg_paths(svg))
    bars += p.filled() && test::svg_color(p.style.at("fill")) == o.line_color;
  EXPECT_EQ(bars, nonempty);
  // The title is the document's title, escaped, and drawn: one glyph per character.
  EXPECT_NE(svg.find("<title>sigma1 / sigma2 &lt;test&gt; &amp; more</title>"), std::string::npos);
  PlotOptions untitled = o;
  untitled.title.clear();
  write_histogram_svg(h, tmp("hist_untitled.svg"), untitled);
  EXPECT_EQ(test::svg_glyphs(svg) - test::svg_glyphs(slurp(tmp("hist_untitled.svg"))),
            o.title.size());

  const RgbImage img = render_histogram(h, o);
  ASSERT_EQ(img.width, 800u);
  ASSERT_EQ(img.height, 500u);
  std::size_t bar = 0;
  for (std::uint32_t y = 0; y < img.height; ++y)
    for (std::uint32_t x = 0; x < img.width; ++x) bar += img.at(x, y) == o.line_color;
  EXPECT_GT(bar, 20000u);
  EXPECT_EQ(img.at(2, 2), o.background);
  // The title's ink in the top band, centred; none without a title.
  EXPECT_GT(ink(img, 250, 10, 550, 30), 100u);
  EXPECT_EQ(ink(render_histogram(h, untitled), 250, 0, 550, 12), 0u);
  // The out-of-range note ("above 1") in the highlight colour at the top right.
  std::size_t red = 0;
  for (std::uint32_t y = 20; y < 60; ++y)
    for (std::uint32_t x = 500; x < 800; ++x) {
      const Rgb c = img.at(x, y);
      red += c[0] > 150 && c[1] < 110 && c[2] < 110;
    }
  EXPECT_GT(red, 20u);
  write_histogram_png(h, tmp("hist.png"), o);
  EXPECT_EQ(test::read_png(tmp("hist.png")).pixels, img.pixels);
  write_histogram_pdf(h, tmp("hist.pdf"), o);
  test::expect_pdf(slurp(tmp("hist.pdf")));
  EXPECT_NE(slurp(tmp("hist.pdf")).find("/MediaBox [ 0 0 800 500 ]"), std::string::npos);
  write_histogram(h, tmp("hist_by_ext.svg"), o);
  EXPECT_EQ(slurp(tmp("hist_by_ext.svg")), svg);
}

TEST(Plot, LinePlotSkipsNonFinitePoints) {
  const std::vector<double> x{0, 1, 2, 3, 4}, y{1, 4, std::nan(""), 9, 16};
  const PlotOptions o;
  write_line_plot_svg(x, y, tmp("line.svg"), o, 3);
  const std::string svg = slurp(tmp("line.svg"));
  // The finite points as discs, the highlight as a larger one, the two segments between
  // finite neighbours.
  std::size_t points = 0, highlight = 0, segments = 0;
  for (const test::SvgPath& p : test::svg_paths(svg)) {
    if (p.filled() && test::svg_color(p.style.at("fill")) == o.point_color) ++points;
    if (p.filled() && test::svg_color(p.style.at("fill")) == o.highlight_color) ++highlight;
    if (p.stroked() && test::svg_color(p.style.at("stroke")) == o.line_color &&
        p.style.at("stroke-width") == "2")
      ++segments;
  }
  EXPECT_EQ(points, 4u);
  EXPECT_EQ(highlight, 1u);
  EXPECT_EQ(segments, 2u);
  // The highlight's label "(3, 9)": six more glyphs than without the highlight.
  write_line_plot_svg(x, y, tmp("line_plain.svg"), o, -1);
  EXPECT_EQ(test::svg_glyphs(svg) - test::svg_glyphs(slurp(tmp("line_plain.svg"))), 6u);
  write_line_plot(x, y, tmp("line.pdf"), o, 3);
  test::expect_pdf(slurp(tmp("line.pdf")));
  const std::vector<double> bad{1, 2};
  EXPECT_THROW(render_line_plot(x, bad), InvalidInput);
  const std::vector<double> nans{std::nan(""), std::nan("")};
  EXPECT_THROW(render_line_plot(nans, nans), InvalidInput);
  PlotOptions small;
  small.width = 100;
  EXPECT_THROW(render_line_plot(x, y, small), InvalidInput);
  EXPECT_THROW(write_line_plot(x, y, tmp("line.gif")), InvalidInput);
  EXPECT_THROW(write_line_plot_pdf(x, y, tmp("no/such/folder/line.pdf")), IoError);
}

TEST(Plot, FontDrawsPrintableAscii) {
  // Every printable character has ink and an advance; the digits differ from each other.
  std::vector<std::vector<std::uint8_t>> digits;
  for (int c = 32; c <= 126; ++c) {
    const std::string s(1, static_cast<char>(c));
    EXPECT_GT(detail::text_advance(s, 20.0), 3.0) << "character " << c;
    detail::Canvas cv(PictureFormat::Png, 40, 40, "font test");
    cv.paint({255, 255, 255});
    cv.text(10, 20, s, 24.0, {0, 0, 0}, -1, false);
    const RgbImage img = cv.image();
    if (c == ' ')
      EXPECT_EQ(ink(img, 0, 0, 40, 40), 0u);
    else
      EXPECT_GT(ink(img, 0, 0, 40, 40), 3u) << "character " << c;
    if (c >= '0' && c <= '9') digits.push_back(img.pixels);
  }
  for (std::size_t i = 0; i < digits.size(); ++i)
    for (std::size_t j = i + 1; j < digits.size(); ++j) EXPECT_NE(digits[i], digits[j]);
  // Advances add up along a line, and scale with the size.
  EXPECT_NEAR(detail::text_advance("ab", 20.0),
              detail::text_advance("a", 20.0) + detail::text_advance("b", 20.0), 1e-9);
  EXPECT_NEAR(detail::text_advance("0.25", 40.0), 2 * detail::text_advance("0.25", 20.0), 1e-6);
  // Invalid UTF-8 and control characters are drawn as '?', valid UTF-8 kept.
  EXPECT_EQ(detail::printable_utf8("a\xff\x01"
                                   "b\xc3\xa9\xe2\x82"),
            "a??b\xc3\xa9??");
  EXPECT_EQ(detail::printable_utf8("\xc0\xaf"), "??");  // overlong
}

TEST(Plot, ConcurrentPlotsAreTheSameAsSerialOnes) {
  // Cairo and fontconfig keep process-wide caches (fonts, glyphs): plots drawn on several
  // threads at once give the bytes of the same plots drawn one after another.
  const std::vector<double> x{0, 1, 2, 3, 4, 5}, y{3, 1, 4, 1, 5, 9};
  auto draw = [&](int k, const std::string& tag) {
    PlotOptions o;
    o.title = "plot " + std::to_string(k) + " \xce\xb1";  // alpha
    o.font_scale = static_cast<std::uint32_t>(1 + k % 3);
    const std::string base = tmp("concurrent_" + tag + std::to_string(k));
    write_line_plot_svg(x, y, base + ".svg", o, k % 6);
    write_line_plot_pdf(x, y, base + ".pdf", o, k % 6);
    return std::vector<std::string>{slurp(base + ".svg"), slurp(base + ".pdf")};
  };
  constexpr int kPlots = 8;
  std::vector<std::vector<std::string>> serial, parallel(kPlots);
  for (int k = 0; k < kPlots; ++k) serial.push_back(draw(k, "s"));
  std::vector<RgbImage> rasters(kPlots);
  std::vector<std::thread> threads;
  for (int k = 0; k < kPlots; ++k)
    threads.emplace_back([&, k] {
      parallel[static_cast<std::size_t>(k)] = draw(k, "p");
      rasters[static_cast<std::size_t>(k)] = render_line_plot(x, y, {}, k % 6);
    });
  for (std::thread& t : threads) t.join();
  for (int k = 0; k < kPlots; ++k) {
    EXPECT_EQ(parallel[static_cast<std::size_t>(k)], serial[static_cast<std::size_t>(k)]) << k;
    EXPECT_EQ(rasters[static_cast<std::size_t>(k)].pixels, render_line_plot(x, y, {}, k % 6).pixels)
        << k;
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
  EXPECT_NE(slurp(tmp("quality_angle.svg")).find("<title>angle distortion"), std::string::npos);
  const std::vector<std::string> pdf =
      write_quality_histograms(q, tmp("quality"), PictureFormat::Pdf);
  EXPECT_EQ(pdf, (std::vector<std::string>{tmp("quality_angle.pdf"), tmp("quality_area.pdf")}));
  for (const std::string& p : pdf) test::expect_pdf(slurp(p));
  EXPECT_TRUE(test::pdf_title_starts(slurp(pdf[1]), "area distortion ("));
}

}  // namespace
}  // namespace isoparam
