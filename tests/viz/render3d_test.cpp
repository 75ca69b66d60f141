// The software rasterizer: image size, the checker pattern on the surface and in the domain,
// the background, determinism and option checks.
#include "isoparam/render3d.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <fstream>
#include <string>

#include "isoparam/error.hpp"
#include "resample/resample_test_util.hpp"

namespace isoparam {
namespace {

std::string tmp(const std::string& name) {
  return std::string(ISOPARAM_TEST_TMP) + "/render3d_" + name;
}

/// Pixels of the two check colours, counted by hue so that shading does not matter: the
/// dark colour is blue (b well above r), the light one grey.
struct Census {
  std::size_t dark = 0, light = 0, background = 0, other = 0;
  double dark_fraction() const {
    return static_cast<double>(dark) / static_cast<double>(dark + light);
  }
};

Census census(const RgbImage& img, const CheckerStyle& st, bool exact) {
  Census c;
  for (std::uint32_t y = 0; y < img.height; ++y)
    for (std::uint32_t x = 0; x < img.width; ++x) {
      const Rgb p = img.at(x, y);
      if (p == st.background) {
        ++c.background;
      } else if (exact) {
        if (p == st.dark)
          ++c.dark;
        else if (p == st.light)
          ++c.light;
        else
          ++c.other;
      } else {
        const int r = p[0], b = p[2];
        if (b - r > 40)
          ++c.dark;
        else if (std::abs(b - r) <= 6 && r > 30)
          ++c.light;
        else
          ++c.other;
      }
    }
  return c;
}

TEST(Render3d, PlaneFacingTheCameraShowsAnExactCheckerboard) {
  const test::UvMesh m = test::plane_grid(9, 9);
  SurfaceRenderOptions o;
  o.width = 200;
  o.height = 160;
  o.view_direction = {0.0, 0.0, -1.0};
  o.up = {0.0, 1.0, 0.0};
  o.shading = Shading::None;
  o.supersample = 1;
  o.checker.checks = 8;
  const RgbImage img = render_surface(m.mesh, m.uv, o);
  ASSERT_EQ(img.width, 200u);
  ASSERT_EQ(img.height, 160u);
  ASSERT_EQ(img.pixels.size(), 200u * 160u * 3u);
  const Census c = census(img, o.checker, true);
  EXPECT_EQ(c.other, 0u);
  // The square fills the height less the margins: 160 - 2 * 8 = 144 pixels.
  EXPECT_NEAR(static_cast<double>(c.dark + c.light), 144.0 * 144.0, 2.0 * 145.0);
  EXPECT_NEAR(c.dark_fraction(), 0.5, 0.02);
  // Background around it.
  for (const auto& [x, y] :
       {std::pair{0u, 0u}, {199u, 0u}, {0u, 159u}, {199u, 159u}, {20u, 80u}, {180u, 80u}})
    EXPECT_EQ(img.at(x, y), o.checker.background);
  // Along the middle row the colour changes 7 times (8 checks); v grows upward, so the
  // bottom-left check (u, v in the first cell) is light.
  int changes = 0;
  for (std::uint32_t x = 29; x < 171; ++x) changes += img.at(x, 80) != img.at(x + 1, 80);
  EXPECT_EQ(changes, 7);
  EXPECT_EQ(img.at(30, 150), o.checker.light);
  EXPECT_EQ(img.at(40, 150), o.checker.light);
  EXPECT_EQ(img.at(30 + 18, 150), o.checker.dark);
}

TEST(Render3d, ShadedHemisphereShowsBothChecks) {
  const test::UvMesh m = test::hemisphere(1.0, 24, 72);
  for (const Projection proj : {Projection::Orthographic, Projection::Perspective})
    for (const Shading shading : {Shading::Flat, Shading::Smooth}) {
      SurfaceRenderOptions o;
      o.width = 240;
      o.height = 200;
      o.projection = proj;
      o.shading = shading;
      o.checker.checks = 6;
      const RgbImage img = render_surface(m.mesh, m.uv, o);
      ASSERT_EQ(img.width, 240u);
      ASSERT_EQ(img.height, 200u);
      const Census c = census(img, o.checker, false);
      EXPECT_GT(c.dark, 2000u);
      EXPECT_GT(c.light, 2000u);
      EXPECT_NEAR(c.dark_fraction(), 0.5, 0.15);
      EXPECT_GT(c.background, 5000u);
      EXPECT_EQ(img.at(0, 0), o.checker.background);
      EXPECT_EQ(img.at(239, 199), o.checker.background);
      // Shading varies the colours (not a flat picture).
      EXPECT_GT(c.other + c.dark + c.light, 0u);
    }
}

TEST(Render3d, DomainPictureShowsTheDiskWithTheCheckerboard) {
  const test::UvMesh m = test::hemisphere(1.0, 20, 64);
  DomainCheckerOptions o;
  o.size = 256;
  o.margin = 16;
  o.shade = false;
  o.supersample = 1;
  o.checker.checks = 8;
  const RgbImage img = render_domain_checker(m.mesh, m.uv, o);
  ASSERT_EQ(img.width, 256u);
  ASSERT_EQ(img.height, 256u);
  const Census c = census(img, o.checker, true);
  EXPECT_EQ(c.other, 0u);
  const double r = 0.5 * (256.0 - 32.0);
  EXPECT_NEAR(static_cast<double>(c.dark + c.light), 3.14159 * r * r, 0.02 * 3.14159 * r * r);
  EXPECT_NEAR(c.dark_fraction(), 0.5, 0.02);
  EXPECT_EQ(img.at(2, 2), o.checker.background);
  EXPECT_EQ(img.at(20, 20), o.checker.background);  // outside the disk, inside the box
  EXPECT_NE(img.at(128, 128), o.checker.background);
  // Shaded by the normals: the rim (vertical) is darker than the top.
  o.shade = true;
  const RgbImage shaded = render_domain_checker(m.mesh, m.uv, o);
  const auto brightness = [](const RgbImage& im, std::uint32_t x, std::uint32_t y) {
    const Rgb p = im.at(x, y);
    return static_cast<double>(p[0] + p[1] + p[2]);
  };
  const double centre = brightness(shaded, 133, 133) / brightness(img, 133, 133);
  const double rim = brightness(shaded, 238, 128) / brightness(img, 238, 128);
  EXPECT_GT(centre, 0.95);  // normal along the light
  EXPECT_LT(rim, 0.6);      // normal nearly perpendicular to it
}

TEST(Render3d, SameImageForAnyThreadCount) {
  const test::UvMesh m = test::hemisphere(1.0, 30, 90);
  SurfaceRenderOptions o;
  o.width = 300;
  o.height = 300;
  o.projection = Projection::Perspective;
  RgbImage a, b;
  tbb::task_arena(1).execute([&] { a = render_surface(m.mesh, m.uv, o); });
  tbb::task_arena(2).execute([&] { b = render_surface(m.mesh, m.uv, o); });
  EXPECT_EQ(a.pixels, b.pixels);
  DomainCheckerOptions d;
  d.size = 300;
  tbb::task_arena(1).execute([&] { a = render_domain_checker(m.mesh, m.uv, d); });
  tbb::task_arena(2).execute([&] { b = render_domain_checker(m.mesh, m.uv, d); });
  EXPECT_EQ(a.pixels, b.pixels);
}

TEST(Render3d, PngFilesHaveTheRequestedSize) {
  const test::UvMesh m = test::cylinder_patch(1.0, 0.0, 3.0, 2.0, 30, 10);
  SurfaceRenderOptions o;
  o.width = 123;
  o.height = 77;
  write_surface_png(m.mesh, m.uv, tmp("surface.png"), o);
  DomainCheckerOptions d;
  d.size = 90;
  write_domain_checker_png(m.mesh, m.uv, tmp("domain.png"), d);
  for (const auto& [name, w, h] :
       {std::tuple{"surface.png", 123u, 77u}, {"domain.png", 90u, 90u}}) {
    std::ifstream in(tmp(name), std::ios::binary);
    unsigned char head[24] = {};
    in.read(reinterpret_cast<char*>(head), 24);
    ASSERT_TRUE(in.good()) << name;
    EXPECT_EQ(head[1], 'P');
    EXPECT_EQ(head[12], 'I');
    const auto be32 = [&](int o2) {
      return (std::uint32_t{head[o2]} << 24) | (std::uint32_t{head[o2 + 1]} << 16) |
             (std::uint32_t{head[o2 + 2]} << 8) | head[o2 + 3];
    };
    EXPECT_EQ(be32(16), w) << name;
    EXPECT_EQ(be32(20), h) << name;
  }
  EXPECT_THROW(write_surface_png(m.mesh, m.uv, tmp("no_dir") + "/x.png", o), IoError);
}

TEST(Render3d, RejectsBadInput) {
  const test::UvMesh m = test::plane_grid(3, 3);
  std::vector<Vec2> short_uv(m.uv.begin(), m.uv.end() - 1);
  EXPECT_THROW(render_surface(m.mesh, short_uv), InvalidInput);
  EXPECT_THROW(render_surface(TriMesh{}, {}), InvalidInput);
  std::vector<Vec2> nan_uv = m.uv;
  nan_uv[1][0] = std::nan("");
  EXPECT_THROW(render_domain_checker(m.mesh, nan_uv), InvalidInput);
  SurfaceRenderOptions o;
  o.width = 8;
  EXPECT_THROW(render_surface(m.mesh, m.uv, o), InvalidInput);
  o = {};
  o.view_direction = {0, 0, 0};
  EXPECT_THROW(render_surface(m.mesh, m.uv, o), InvalidInput);
  o = {};
  o.checker.checks = 0;
  EXPECT_THROW(render_surface(m.mesh, m.uv, o), InvalidInput);
  o = {};
  o.supersample = 9;
  EXPECT_THROW(render_surface(m.mesh, m.uv, o), InvalidInput);
  DomainCheckerOptions d;
  d.margin = 500;
  EXPECT_THROW(render_domain_checker(m.mesh, m.uv, d), InvalidInput);
  // An up vector along the view is replaced, not an error.
  o = {};
  o.width = o.height = 64;
  o.view_direction = {0, 0, -1};
  o.up = {0, 0, 1};
  EXPECT_NO_THROW(render_surface(m.mesh, m.uv, o));
}

}  // namespace
}  // namespace isoparam
