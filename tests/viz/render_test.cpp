// Domain pictures: the PNG decodes (read back with libpng) to the rendered raster, with the
// family colours on the lines, grey on the triangulation, red in flipped triangles and the
// background elsewhere; the SVG is well formed, has its viewBox, one stroked path per network
// line in its family's colour at the picture positions of the uv points, the triangulation's
// edges once each, and the flipped triangles filled; the PDF is one page; all three are the
// same bytes for any number of threads; bad input and unwritable paths throw.
#include "isoparam/render.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <filesystem>

#include "isoparam/error.hpp"
#include "isoparam/quality.hpp"
#include "viz/picture_test_util.hpp"

namespace isoparam {
namespace {

// 4 x 4 cells over [0, 1]^2, vertex (a, b) = b * 5 + a, diagonals (a, b)-(a+1, b+1).
struct Scene {
  TriMesh mesh;
  std::vector<Vec2> uv;
  DomainLines lines;
};

std::uint32_t vid(int a, int b) { return static_cast<std::uint32_t>(b * 5 + a); }

Scene make_scene() {
  Scene s;
  for (int b = 0; b <= 4; ++b)
    for (int a = 0; a <= 4; ++a) {
      s.uv.push_back({a / 4.0, b / 4.0});
      s.mesh.positions.push_back({a / 4.0, b / 4.0, 0.1 * a * b});
    }
  for (int b = 0; b < 4; ++b)
    for (int a = 0; a < 4; ++a) {
      s.mesh.triangles.push_back({vid(a, b), vid(a + 1, b), vid(a + 1, b + 1)});
      s.mesh.triangles.push_back({vid(a, b), vid(a + 1, b + 1), vid(a, b + 1)});
    }
  // Family 0 along v = 0.5, family 1 along u = 0.25, family 2 a closed square.
  s.lines.polylines = {{vid(0, 2), vid(1, 2), vid(2, 2), vid(3, 2), vid(4, 2)},
                       {vid(1, 0), vid(1, 1), vid(1, 2), vid(1, 3), vid(1, 4)},
                       {vid(3, 3), vid(4, 3), vid(4, 4), vid(3, 4)}};
  s.lines.family = {0, 1, 2};
  s.lines.closed = {false, false, true};
  s.lines.plane = {2, 1, 3};
  return s;
}

DomainPictureOptions small_picture() {
  DomainPictureOptions o;
  o.size = 256;
  o.margin = 16;  // uv [0, 1] -> pixels [16, 240]: scale 224, u = 0.25 at x = 72
  o.line_width = 3.0;
  return o;
}

std::string tmp(const std::string& name) { return std::string(ISOPARAM_TEST_TMP) + "/" + name; }

using test::count;
using test::slurp;

TEST(DomainPicture, TransformFitsTheBoundingBox) {
  const Scene s = make_scene();
  const DomainTransform t = domain_transform(s.uv, small_picture());
  EXPECT_DOUBLE_EQ(t.scale, 224.0);
  EXPECT_DOUBLE_EQ(t.apply({0.0, 0.0})[0], 16.0);
  EXPECT_DOUBLE_EQ(t.apply({0.0, 0.0})[1], 240.0);
  EXPECT_DOUBLE_EQ(t.apply({1.0, 1.0})[0], 240.0);
  EXPECT_DOUBLE_EQ(t.apply({1.0, 1.0})[1], 16.0);
}

TEST(DomainPicture, PngHasTheColoursWhereTheLinesAre) {
  const Scene s = make_scene();
  const DomainPictureOptions o = small_picture();
  const std::string path = tmp("domain_lines.png");
  std::filesystem::remove(path);
  write_domain_png(s.mesh, s.uv, s.lines, path, o);
  const RgbImage img = test::read_png(path);
  ASSERT_EQ(img.width, 256u);
  ASSERT_EQ(img.height, 256u);
  EXPECT_EQ(img.pixels, render_domain(s.mesh, s.uv, s.lines, o).pixels);

  const Rgb white = o.background;
  // Family 0 along y = 128 (pixels 127 and 128 fully covered by a 3-pixel line).
  EXPECT_EQ(img.at(40, 127), o.family_colors[0]);
  EXPECT_EQ(img.at(200, 128), o.family_colors[0]);
  // Family 1 along x = 72.
  EXPECT_EQ(img.at(71, 60), o.family_colors[1]);
  EXPECT_EQ(img.at(72, 200), o.family_colors[1]);
  // Family 2: the square's bottom edge y = 72 and its closing edge x = 184 (3,4)-(3,3).
  EXPECT_EQ(img.at(210, 71), o.family_colors[2]);
  EXPECT_EQ(img.at(183, 40), o.family_colors[2]);
  // Background in the margins and inside a cell, 20 pixels from every edge.
  EXPECT_EQ(img.at(2, 2), white);
  EXPECT_EQ(img.at(250, 5), white);
  EXPECT_EQ(img.at(142, 198), white);
  // The triangulation: a light grey on the grid line x = 128 (pixels 127 and 128).
  const Rgb grey = img.at(128, 205);
  EXPECT_EQ(grey[0], grey[1]);
  EXPECT_EQ(grey[1], grey[2]);
  EXPECT_LT(grey[0], 250);
  EXPECT_GT(grey[0], o.triangulation_color[0]);
  // Nothing drawn: everything is background.
  DomainPictureOptions none = o;
  none.draw_lines = false;
  none.draw_triangulation = false;
  const RgbImage blank = render_domain(s.mesh, s.uv, s.lines, none);
  for (std::uint32_t y = 0; y < 256; y += 5)
    for (std::uint32_t x = 0; x < 256; x += 5) ASSERT_EQ(blank.at(x, y), white);
}

TEST(DomainPicture, FlippedTrianglesAreRed) {
  Scene s = make_scene();
  s.uv[vid(2, 2)] = {0.95, 0.6};  // across its right-hand neighbours
  const OrientationReport o = classify_orientation(s.mesh, s.uv);
  ASSERT_FALSE(o.flipped.empty());
  DomainPictureOptions opt = small_picture();
  opt.draw_lines = false;
  opt.draw_triangulation = false;
  const RgbImage img = render_domain(s.mesh, s.uv, s.lines, opt);
  const DomainTransform t = domain_transform(s.uv, opt);
  std::size_t red = 0;
  for (std::uint32_t f : o.flipped) {
    const auto& tri = s.mesh.triangles[f];
    const Vec2 c = {(s.uv[tri[0]][0] + s.uv[tri[1]][0] + s.uv[tri[2]][0]) / 3,
                    (s.uv[tri[0]][1] + s.uv[tri[1]][1] + s.uv[tri[2]][1]) / 3};
    const auto p = t.apply(c);
    if (img.at(static_cast<std::uint32_t>(p[0]), static_cast<std::uint32_t>(p[1])) ==
        opt.flipped_color)
      ++red;
  }
  EXPECT_EQ(red, o.flipped.size());
  EXPECT_EQ(img.at(2, 2), opt.background);
  // Not asked for: no red.
  opt.mark_flipped = false;
  const RgbImage plain = render_domain(s.mesh, s.uv, s.lines, opt);
  for (std::size_t p = 0; p < plain.pixels.size(); ++p) ASSERT_EQ(plain.pixels[p], 255);
  // The SVG fills them in one path (a batch) and outlines them in another.
  const std::string path = tmp("domain_flipped.svg");
  write_domain_svg(s.mesh, s.uv, s.lines, path, small_picture());
  std::size_t fills = 0, outlines = 0;
  for (const test::SvgPath& p : test::svg_paths(slurp(path))) {
    if (p.filled() && test::svg_color(p.style.at("fill")) == opt.flipped_color) {
      ++fills;
      EXPECT_EQ(count(p.d, "Z"), o.flipped.size());
    }
    if (p.stroked() && test::svg_color(p.style.at("stroke")) == opt.flipped_color) {
      ++outlines;
      EXPECT_EQ(p.style.at("stroke-width"), "1");
    }
  }
  EXPECT_EQ(fills, 1u);
  EXPECT_EQ(outlines, 1u);
}

TEST(DomainPicture, SvgHasOnePathPerLineAtThePicturePositions) {
  Scene s = make_scene();
  // Corners at every vertex of the lines (Cairo joins collinear segments into one).
  s.uv[vid(1, 2)] = {0.26, 0.51};
  s.uv[vid(3, 2)] = {0.75, 0.49};
  const DomainPictureOptions o = small_picture();
  const std::string path = tmp("domain.svg");
  write_domain_svg(s.mesh, s.uv, s.lines, path, o);
  const std::string doc = slurp(path);
  EXPECT_EQ(test::check_well_formed(doc), "svg");
  EXPECT_NE(doc.find("viewBox=\"0 0 256 256\""), std::string::npos);
  EXPECT_NE(doc.find("<title>parameter domain</title>"), std::string::npos);
  EXPECT_EQ(count(doc, "<rect"), 1u);  // the background
  const std::vector<test::SvgPath> paths = test::svg_paths(doc);
  // The triangulation (each of its 40 grid edges and 16 diagonals once), then the lines.
  ASSERT_EQ(paths.size(), 1u + s.lines.polylines.size());
  EXPECT_EQ(test::svg_color(paths[0].style.at("stroke")), o.triangulation_color);
  EXPECT_EQ(paths[0].subpaths(), 56u);
  EXPECT_EQ(count(paths[0].d, "L"), 56u);
  const DomainTransform tf = domain_transform(s.uv, o);
  for (std::size_t l = 0; l < s.lines.polylines.size(); ++l) {
    const test::SvgPath& p = paths[1 + l];
    ASSERT_TRUE(p.stroked());
    EXPECT_FALSE(p.filled());
    EXPECT_EQ(test::svg_color(p.style.at("stroke")), o.family_colors[s.lines.family[l]]);
    EXPECT_EQ(p.style.at("stroke-width"), "3");
    EXPECT_EQ(p.style.at("stroke-linecap"), "round");
    EXPECT_EQ(p.subpaths(), s.lines.closed[l] ? 2u : 1u);  // "Z M" after a closed one
    // The points are the uv points' picture positions (Cairo keeps 1/256 pixel).
    const std::vector<double> xy = test::numbers_of(p.d);
    const auto& line = s.lines.polylines[l];
    // A closed path ends "Z M x0 y0".
    ASSERT_EQ(xy.size(), 2 * line.size() + (s.lines.closed[l] ? 2 : 0));
    for (std::size_t k = 0; k < line.size(); ++k) {
      const auto q = tf.apply(s.uv[line[k]]);
      EXPECT_NEAR(xy[2 * k], q[0], 1.0 / 256);
      EXPECT_NEAR(xy[2 * k + 1], q[1], 1.0 / 256);
    }
    EXPECT_EQ(count(p.d, "Z"), s.lines.closed[l] ? 1u : 0u);
  }
  // Nothing to draw but the background.
  DomainPictureOptions none = o;
  none.draw_lines = false;
  none.draw_triangulation = false;
  write_domain_svg(s.mesh, s.uv, s.lines, path, none);
  EXPECT_TRUE(test::svg_paths(slurp(path)).empty());
}

TEST(DomainPicture, PdfAndPictureByExtension) {
  const Scene s = make_scene();
  const DomainPictureOptions o = small_picture();
  const std::string pdf = tmp("domain.pdf");
  write_domain_pdf(s.mesh, s.uv, s.lines, pdf, o);
  const std::string doc = slurp(pdf);
  test::expect_pdf(doc);
  EXPECT_NE(doc.find("/MediaBox [ 0 0 256 256 ]"), std::string::npos);
  EXPECT_TRUE(test::pdf_title_starts(doc, "parameter domain"));
  // By extension, any case: the same bytes as the named writers.
  for (const char* name : {"pick.PDF", "pick.svg", "pick.png"}) {
    const std::string p = tmp(name);
    write_domain_picture(s.mesh, s.uv, s.lines, p, o);
    const std::string ref = tmp(std::string("ref_") + name);
    switch (picture_format(p)) {
      case PictureFormat::Pdf:
        write_domain_pdf(s.mesh, s.uv, s.lines, ref, o);
        break;
      case PictureFormat::Svg:
        write_domain_svg(s.mesh, s.uv, s.lines, ref, o);
        break;
      case PictureFormat::Png:
        write_domain_png(s.mesh, s.uv, s.lines, ref, o);
        break;
    }
    EXPECT_EQ(slurp(p), slurp(ref)) << name;
  }
  EXPECT_THROW(picture_format("a.jpg"), InvalidInput);
  EXPECT_THROW(picture_format("svg"), InvalidInput);
  EXPECT_THROW(write_domain_picture(s.mesh, s.uv, s.lines, tmp("a.tiff"), o), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(tmp("a.tiff")));
}

TEST(DomainPicture, LinesCrossTheRasterBandsWithoutGaps) {
  // A zigzag line from the bottom left to the top right corner, 40 vertices, crossing every
  // band of rows; the triangulation and the other lines left out.
  Scene s = make_scene();
  DomainLines zig;
  std::vector<Vec2> uv = s.uv;
  TriMesh mesh = s.mesh;
  std::vector<std::uint32_t> line;
  for (int k = 0; k < 40; ++k) {
    const double t = k / 39.0;
    line.push_back(static_cast<std::uint32_t>(uv.size()));
    uv.push_back({t + (k % 2 ? 0.01 : -0.01), t});
    mesh.positions.push_back({0, 0, 0});
  }
  zig.polylines = {line};
  zig.family = {1};
  zig.closed = {false};
  DomainPictureOptions o = small_picture();
  o.size = 300;  // bands of 64 rows and a short last one
  o.draw_triangulation = false;
  const RgbImage img = render_domain(mesh, uv, zig, o);
  const DomainTransform tf = domain_transform(uv, o);
  for (std::uint32_t y = 20; y < 280; ++y) {
    // The line's centre on this row: between the zigzag's vertices, within a pixel or two.
    bool hit = false;
    for (std::uint32_t x = 0; x < 300 && !hit; ++x) hit = img.at(x, y) == o.family_colors[1];
    ASSERT_TRUE(hit) << "row " << y;
  }
  // Outside the line's reach: background.
  EXPECT_EQ(img.at(250, 250), o.background);
  EXPECT_EQ(img.at(40, 40), o.background);
  const auto end = tf.apply(uv[line.back()]);
  EXPECT_EQ(img.at(static_cast<std::uint32_t>(end[0]), static_cast<std::uint32_t>(end[1])),
            o.family_colors[1]);
}

TEST(DomainPicture, SameBytesForAnyThreadCount) {
  Scene s = make_scene();
  s.uv[vid(2, 2)] = {0.95, 0.6};  // flipped triangles too
  const DomainPictureOptions o = small_picture();
  auto draw = [&](int threads, const std::string& tag) {
    std::vector<std::string> out;
    tbb::task_arena arena(threads);
    arena.execute([&] {
      for (const char* ext : {".svg", ".png", ".pdf"}) {
        const std::string p = tmp("threads_" + tag + ext);
        write_domain_picture(s.mesh, s.uv, s.lines, p, o);
        out.push_back(slurp(p));
      }
    });
    return out;
  };
  const std::vector<std::string> one = draw(1, "1");
  EXPECT_EQ(one, draw(2, "2"));
  EXPECT_EQ(one, draw(tbb::this_task_arena::max_concurrency(), "all"));
  EXPECT_EQ(one, draw(1, "again"));
}

TEST(DomainPicture, BadInputAndUnwritablePathsThrow) {
  const Scene s = make_scene();
  DomainLines bad = s.lines;
  bad.family[1] = 3;
  EXPECT_THROW(write_domain_svg(s.mesh, s.uv, bad, tmp("bad.svg"), {}), InvalidInput);
  bad = s.lines;
  bad.closed.pop_back();
  EXPECT_THROW(render_domain(s.mesh, s.uv, bad, {}), InvalidInput);
  bad = s.lines;
  bad.polylines[0].push_back(99);
  EXPECT_THROW(render_domain(s.mesh, s.uv, bad, {}), InvalidInput);
  std::vector<Vec2> uv = s.uv;
  uv[3][0] = std::nan("");
  EXPECT_THROW(render_domain(s.mesh, uv, s.lines, {}), InvalidInput);
  uv.pop_back();
  EXPECT_THROW(write_domain_png(s.mesh, uv, s.lines, tmp("bad.png"), {}), InvalidInput);
  DomainPictureOptions o;
  o.size = 8;
  EXPECT_THROW(o.validate(), InvalidInput);
  o = {};
  o.margin = 600;
  EXPECT_THROW(o.validate(), InvalidInput);

  const std::string missing = tmp("no/such/folder");
  EXPECT_THROW(write_domain_svg(s.mesh, s.uv, s.lines, missing + "/a.svg", {}), IoError);
  EXPECT_THROW(write_domain_png(s.mesh, s.uv, s.lines, missing + "/a.png", {}), IoError);
  EXPECT_THROW(write_domain_pdf(s.mesh, s.uv, s.lines, missing + "/a.pdf", {}), IoError);
  EXPECT_FALSE(std::filesystem::exists(missing + "/a.svg"));
  EXPECT_FALSE(std::filesystem::exists(missing + "/a.png"));
  EXPECT_FALSE(std::filesystem::exists(missing + "/a.pdf"));
}

}  // namespace
}  // namespace isoparam
