// Domain pictures: the PNG decodes (read back with libpng) to the rendered raster, with the
// family colours on the lines, grey on the triangulation, red in flipped triangles and the
// background elsewhere; the SVG is well formed, has one element per network line and keeps
// the uv coordinates exactly; bad input and unwritable paths throw.
#include "isoparam/render.hpp"

#include <gtest/gtest.h>
#include <png.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "isoparam/error.hpp"
#include "isoparam/quality.hpp"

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

RgbImage read_png(const std::string& path) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) {
    ADD_FAILURE() << "libpng cannot read " << path << ": " << image.message;
    return {};
  }
  image.format = PNG_FORMAT_RGB;
  RgbImage img;
  img.width = image.width;
  img.height = image.height;
  img.pixels.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, img.pixels.data(), 0, nullptr)) {
    ADD_FAILURE() << "libpng cannot decode " << path << ": " << image.message;
    png_image_free(&image);
    return {};
  }
  return img;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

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
  const RgbImage img = read_png(path);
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
  // The SVG has one polygon per flipped triangle.
  const std::string path = tmp("domain_flipped.svg");
  write_domain_svg(s.mesh, s.uv, s.lines, path, small_picture());
  EXPECT_EQ(count(slurp(path), "<polygon"), o.flipped.size());
}

// Checks that the tags nest properly; returns the root element's name.
std::string check_well_formed(const std::string& doc) {
  std::vector<std::string> stack;
  std::string root;
  std::size_t p = 0;
  while ((p = doc.find('<', p)) != std::string::npos) {
    const std::size_t e = doc.find('>', p);
    if (e == std::string::npos) {
      ADD_FAILURE() << "unterminated tag at " << p;
      return {};
    }
    const std::string tag = doc.substr(p + 1, e - p - 1);
    p = e + 1;
    if (count(tag, "\"") % 2 != 0) ADD_FAILURE() << "unbalanced quotes in <" << tag << ">";
    if (tag[0] == '?') continue;
    if (tag[0] == '/') {
      if (stack.empty() || stack.back() != tag.substr(1)) {
        ADD_FAILURE() << "mismatched </" << tag.substr(1) << ">";
        return {};
      }
      stack.pop_back();
      continue;
    }
    const std::string name = tag.substr(0, tag.find_first_of(" />"));
    if (stack.empty()) {
      if (!root.empty()) ADD_FAILURE() << "two root elements";
      root = name;
    }
    if (tag.back() != '/') stack.push_back(name);
  }
  EXPECT_TRUE(stack.empty()) << "unclosed <" << (stack.empty() ? "" : stack.back()) << ">";
  return root;
}

std::vector<double> numbers_of(const std::string& text) {
  std::vector<double> out;
  const char* p = text.data();
  const char* end = p + text.size();
  while (p < end) {
    while (p < end && *p == ' ') ++p;
    if (p == end) break;
    double x = 0;
    const auto r = std::from_chars(p, end, x);
    if (r.ec != std::errc()) break;
    out.push_back(x);
    p = r.ptr;
  }
  return out;
}

TEST(DomainPicture, SvgIsWellFormedWithOnePolylinePerLine) {
  Scene s = make_scene();
  // Coordinates that need all 17 digits.
  s.uv[vid(1, 2)] = {0.25 + 1.0 / 3e3, 0.5 - 1e-9 / 7};
  const std::string path = tmp("domain.svg");
  write_domain_svg(s.mesh, s.uv, s.lines, path, small_picture());
  const std::string doc = slurp(path);
  EXPECT_EQ(check_well_formed(doc), "svg");
  EXPECT_EQ(count(doc, "<polyline"), s.lines.polylines.size());
  EXPECT_EQ(count(doc, "<path"), 1u);
  EXPECT_EQ(count(doc, "<polygon"), 0u);
  // The triangulation path has each edge once: 40 grid edges + 16 diagonals.
  const std::size_t d0 = doc.find(" d=\"") + 4;
  EXPECT_EQ(count(doc.substr(d0, doc.find('"', d0) - d0), "M"), 56u);
  // The first polyline's points are the uv values, exactly.
  const std::size_t p0 = doc.find("points=\"", doc.find("<polyline")) + 8;
  const std::vector<double> xy = numbers_of(doc.substr(p0, doc.find('"', p0) - p0));
  ASSERT_EQ(xy.size(), 2 * s.lines.polylines[0].size());
  for (std::size_t k = 0; k < s.lines.polylines[0].size(); ++k) {
    EXPECT_EQ(xy[2 * k], s.uv[s.lines.polylines[0][k]][0]);
    EXPECT_EQ(xy[2 * k + 1], s.uv[s.lines.polylines[0][k]][1]);
  }
  // The closed square repeats its first point: 5 points.
  const std::size_t p2 = doc.find("points=\"", doc.rfind("<polyline")) + 8;
  EXPECT_EQ(numbers_of(doc.substr(p2, doc.find('"', p2) - p2)).size(), 10u);
  EXPECT_NE(doc.find("matrix(224 0 0 -224 16 240)"), std::string::npos);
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
  EXPECT_FALSE(std::filesystem::exists(missing + "/a.svg"));
  EXPECT_FALSE(std::filesystem::exists(missing + "/a.png"));
}

}  // namespace
}  // namespace isoparam
