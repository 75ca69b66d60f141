// The inverse map: reproduction of planes and cylinders, the domain mask, attributes,
// orientation, determinism and option checks.
#include "isoparam/resample.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <numbers>

#include "isoparam/distance.hpp"
#include "isoparam/error.hpp"
#include "resample/resample_test_util.hpp"

namespace isoparam {
namespace {

using test::UvMesh;

Vec3 lin(const Vec3& o, const Vec3& e1, const Vec3& e2, double x, double y) {
  return {o[0] + x * e1[0] + y * e2[0], o[1] + x * e1[1] + y * e2[1], o[2] + x * e1[2] + y * e2[2]};
}

TEST(Resample, TiltedPlaneIsReproducedToRoundoff) {
  const Vec3 o{3.0, -2.0, 7.5}, e1{0.6, 0.8, 0.0}, e2{-0.48, 0.36, 0.8};  // orthonormal
  const UvMesh m = test::plane_grid(9, 7, o, e1, e2, -1.5, 2.5, 0.25, 3.0);
  ResampleOptions opt;
  opt.rows = 23;
  opt.cols = 37;
  const ResampledGrid g = resample(m.mesh, m.uv, opt);
  ASSERT_EQ(g.rows, 23u);
  ASSERT_EQ(g.cols, 37u);
  EXPECT_EQ(g.box, (UvBox{-1.5, 0.25, 2.5, 3.0}));
  EXPECT_EQ(g.inside_count, 23u * 37u);  // the corners and edges of the box included
  EXPECT_EQ(g.outside_count, 0u);
  EXPECT_EQ(g.orientation, 1);
  const Vec3 n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
               e1[0] * e2[1] - e1[1] * e2[0]};
  const double scale = 10.0;  // |o| + extent
  for (std::uint32_t r = 0; r < g.rows; ++r)
    for (std::uint32_t c = 0; c < g.cols; ++c) {
      const Vec2 uv = g.uv(r, c);
      const Vec3 want = lin(o, e1, e2, uv[0], uv[1]);
      const Vec3& got = g.positions[g.index(r, c)];
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(got[a], want[a], 1e-12 * scale) << r << ' ' << c;
      const double off = (got[0] - o[0]) * n[0] + (got[1] - o[1]) * n[1] + (got[2] - o[2]) * n[2];
      EXPECT_LT(std::abs(off), 1e-12 * scale);
      const Vec3& w = g.weights[g.index(r, c)];
      EXPECT_GE(std::min({w[0], w[1], w[2]}), 0.0);
      EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-15);
    }
  // The box's corners are met exactly.
  EXPECT_EQ(g.uv(0, 0), (Vec2{-1.5, 0.25}));
  EXPECT_EQ(g.uv(22, 36), (Vec2{2.5, 3.0}));
}

TEST(Resample, CylinderPatchGridPointsLieOnTheExactSurface) {
  // Grid columns at the mesh's angles: every grid point lies on a ruling of the cylinder.
  const double R = 2.5, t0 = 0.2, t1 = 1.9, H = 3.0;
  const UvMesh m = test::cylinder_patch(R, t0, t1, H, 17, 5);
  ResampleOptions opt;
  opt.cols = 17;
  opt.rows = 41;
  const ResampledGrid g = resample(m.mesh, m.uv, opt);
  EXPECT_EQ(g.inside_count, 17u * 41u);
  for (std::uint32_t r = 0; r < g.rows; ++r)
    for (std::uint32_t c = 0; c < g.cols; ++c) {
      const Vec3& p = g.positions[g.index(r, c)];
      const Vec2 uv = g.uv(r, c);
      EXPECT_NEAR(std::hypot(p[0], p[1]), R, 1e-12 * R);
      EXPECT_NEAR(std::atan2(p[1], p[0]), uv[0], 1e-12);
      EXPECT_NEAR(p[2], uv[1], 1e-12 * H);
    }
}

TEST(Resample, CylinderPatchAnyGridLiesOnTheTriangles) {
  const double R = 2.5, t0 = 0.2, t1 = 1.9, H = 3.0;
  const UvMesh m = test::cylinder_patch(R, t0, t1, H, 17, 5);
  ResampleOptions opt;
  opt.cols = 50;
  opt.rows = 31;
  const ResampledGrid g = resample(m.mesh, m.uv, opt);
  EXPECT_EQ(g.inside_count, 50u * 31u);
  const TriangleTree tree(m.mesh);
  const std::vector<double> d = distances_to_surface(tree, g.positions);
  const double chord = R * (1.0 - std::cos(0.5 * (t1 - t0) / 16.0));
  for (std::size_t i = 0; i < d.size(); ++i) {
    EXPECT_LT(d[i], 1e-12 * R) << i;
    const double rho = std::hypot(g.positions[i][0], g.positions[i][1]);
    EXPECT_LE(rho, R * (1.0 + 1e-14));
    EXPECT_GE(rho, R - chord - 1e-12);
  }
}

TEST(Resample, HemisphereOnTheUnitDiskMarksOutsidePoints) {
  const std::uint32_t segments = 48;
  const UvMesh m = test::hemisphere(1.0, 16, segments);
  ResampleOptions opt;
  opt.rows = 61;
  opt.cols = 61;
  opt.domain = GridDomain::UnitDisk;
  const ResampledGrid g = resample(m.mesh, m.uv, opt);
  EXPECT_EQ(g.box, (UvBox{-1.0, -1.0, 1.0, 1.0}));
  const double inner = std::cos(std::numbers::pi / segments);  // the polygon's inradius
  std::uint64_t inside = 0;
  for (std::uint32_t r = 0; r < g.rows; ++r)
    for (std::uint32_t c = 0; c < g.cols; ++c) {
      const std::size_t i = g.index(r, c);
      const Vec2 uv = g.uv(r, c);
      const double rad = std::hypot(uv[0], uv[1]);
      if (rad > 1.0 + 1e-12) {
        EXPECT_EQ(g.inside[i], 0) << r << ' ' << c;
      }
      if (rad < inner - 1e-9) {
        EXPECT_EQ(g.inside[i], 1) << r << ' ' << c;
      }
      if (g.inside[i]) {
        ++inside;
        const Vec3& p = g.positions[i];
        // uv = (x, y): barycentric interpolation reproduces linear functions.
        EXPECT_NEAR(p[0], uv[0], 1e-12);
        EXPECT_NEAR(p[1], uv[1], 1e-12);
        EXPECT_LE(std::hypot(p[0], p[1], p[2]), 1.0 + 1e-12);
        EXPECT_NE(g.triangle[i], kNoTriangle);
      } else {
        EXPECT_TRUE(std::isnan(g.positions[i][0]));
        EXPECT_EQ(g.triangle[i], kNoTriangle);
      }
    }
  EXPECT_EQ(inside, g.inside_count);
  EXPECT_EQ(g.inside_count + g.outside_count, 61u * 61u);
  // About as many lattice points as the disk's area in grid cells: pi 30^2.
  EXPECT_NEAR(static_cast<double>(g.inside_count), std::numbers::pi * 900.0, 40.0);
  EXPECT_EQ(g.stats.multiply_covered, 0u);
}

TEST(Resample, AttributesAreInterpolatedLikePositions) {
  const UvMesh m = test::hemisphere(2.0, 10, 32);
  std::vector<double> f(m.mesh.num_vertices()), h(m.mesh.num_vertices());
  for (std::size_t v = 0; v < f.size(); ++v) {
    const Vec3& p = m.mesh.positions[v];
    f[v] = 0.5 * p[0] - 2.0 * p[1] + 3.0 * p[2] + 1.0;  // linear in the position
    h[v] = static_cast<double>(v % 7);
  }
  const std::span<const double> attrs[] = {f, h};
  ResampleOptions opt;
  opt.rows = 40;
  opt.cols = 33;
  const ResampledGrid g = resample(m.mesh, m.uv, opt, attrs);
  ASSERT_EQ(g.attributes.size(), 2u);
  const std::vector<double> h2 = interpolate_attribute(g, m.mesh, h);
  for (std::size_t i = 0; i < g.positions.size(); ++i) {
    if (!g.inside[i]) {
      EXPECT_TRUE(std::isnan(g.attributes[0][i]));
      EXPECT_TRUE(std::isnan(h2[i]));
      continue;
    }
    const Vec3& p = g.positions[i];
    EXPECT_NEAR(g.attributes[0][i], 0.5 * p[0] - 2.0 * p[1] + 3.0 * p[2] + 1.0, 1e-12);
    EXPECT_EQ(std::memcmp(&g.attributes[1][i], &h2[i], sizeof(double)), 0);
    EXPECT_GE(g.attributes[1][i], 0.0);
    EXPECT_LE(g.attributes[1][i], 6.0);
  }
}

TEST(Resample, SameResultForAnyThreadCount) {
  const UvMesh m = test::hemisphere(1.0, 40, 120);
  ResampleOptions opt;
  opt.rows = 157;
  opt.cols = 143;
  opt.domain = GridDomain::UnitDisk;
  ResampledGrid g1, g2;
  tbb::task_arena(1).execute([&] { g1 = resample(m.mesh, m.uv, opt); });
  tbb::task_arena(2).execute([&] { g2 = resample(m.mesh, m.uv, opt); });
  ASSERT_EQ(g1.positions.size(), g2.positions.size());
  EXPECT_EQ(
      std::memcmp(g1.positions.data(), g2.positions.data(), g1.positions.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(g1.triangle, g2.triangle);
  EXPECT_EQ(std::memcmp(g1.weights.data(), g2.weights.data(), g1.weights.size() * sizeof(Vec3)), 0);
  EXPECT_EQ(g1.stats.bucket_entries, g2.stats.bucket_entries);
  EXPECT_EQ(g1.stats.candidates_tested, g2.stats.candidates_tested);
}

TEST(Resample, PointsOnSharedEdgesAndVerticesAreInside) {
  // Grid points exactly on the mesh's vertices and edges (grid = mesh lattice, refined 2x).
  const UvMesh m = test::plane_grid(5, 5);
  ResampleOptions opt;
  opt.rows = 9;
  opt.cols = 9;
  opt.inside_tolerance = 0.0;  // even without slack
  const ResampledGrid g = resample(m.mesh, m.uv, opt);
  EXPECT_EQ(g.inside_count, 81u);
  for (std::uint32_t r = 0; r < 9; ++r)
    for (std::uint32_t c = 0; c < 9; ++c) {
      const Vec3& p = g.positions[g.index(r, c)];
      EXPECT_EQ(p[0], c / 8.0);
      EXPECT_EQ(p[1], r / 8.0);
      EXPECT_EQ(p[2], 0.0);
    }
}

TEST(Resample, GridMeshKeepsNumberingAndOrientation) {
  for (const bool mirror : {false, true}) {
    UvMesh m = test::hemisphere(1.0, 12, 40);
    if (mirror)
      for (Vec2& p : m.uv) p[0] = -p[0];  // a clockwise map
    ResampleOptions opt;
    opt.rows = 25;
    opt.cols = 21;
    opt.domain = GridDomain::UnitDisk;
    const ResampledGrid g = resample(m.mesh, m.uv, opt);
    EXPECT_EQ(g.orientation, mirror ? -1 : 1);
    const auto quads = grid_quads(g);
    std::size_t full_cells = 0;
    for (std::uint32_t r = 0; r + 1 < g.rows; ++r)
      for (std::uint32_t c = 0; c + 1 < g.cols; ++c)
        full_cells += g.inside[g.index(r, c)] && g.inside[g.index(r, c + 1)] &&
                      g.inside[g.index(r + 1, c)] && g.inside[g.index(r + 1, c + 1)];
    EXPECT_EQ(quads.size(), full_cells);
    const TriMesh gm = grid_mesh(g);
    ASSERT_EQ(gm.num_vertices(), 25u * 21u);
    EXPECT_EQ(gm.num_triangles(), 2 * quads.size());
    for (std::size_t i = 0; i < gm.num_vertices(); ++i)
      for (int a = 0; a < 3; ++a) EXPECT_TRUE(std::isfinite(gm.positions[i][a]));
    for (const Triangle& t : gm.triangles) {
      for (std::uint32_t v : t) EXPECT_EQ(g.inside[v], 1);
      const Vec3 &a = gm.positions[t[0]], &b = gm.positions[t[1]], &c = gm.positions[t[2]];
      const Vec3 ab{b[0] - a[0], b[1] - a[1], b[2] - a[2]},
          ac{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      const Vec3 n{ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2],
                   ab[0] * ac[1] - ab[1] * ac[0]};
      const Vec3 centre{(a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3,
                        (a[2] + b[2] + c[2]) / 3};
      EXPECT_GT(n[0] * centre[0] + n[1] * centre[1] + n[2] * centre[2], 0.0)
          << "faces point outward";
    }
    // Placeholders: an outside vertex takes the position of an inside one.
    const std::vector<Vec3> ph = placeholder_positions(g);
    for (std::size_t i = 0; i < ph.size(); ++i) {
      if (g.inside[i]) {
        EXPECT_EQ(ph[i], g.positions[i]);
        continue;
      }
      bool found = false;
      for (std::size_t j = 0; j < ph.size() && !found; ++j)
        found = g.inside[j] && g.positions[j] == ph[i];
      EXPECT_TRUE(found) << i;
    }
  }
}

TEST(Resample, FoldedMapsPickTheDeepestTriangle) {
  // Two overlapping copies of a square in uv, at different heights: every interior point is
  // covered twice and is counted; the point goes to one of them, deterministically.
  UvMesh a = test::plane_grid(3, 3);
  const UvMesh b = test::plane_grid(3, 3, {0, 0, 1});
  const auto base = static_cast<std::uint32_t>(a.mesh.num_vertices());
  a.mesh.positions.insert(a.mesh.positions.end(), b.mesh.positions.begin(), b.mesh.positions.end());
  a.uv.insert(a.uv.end(), b.uv.begin(), b.uv.end());
  for (Triangle t : b.mesh.triangles)
    a.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  ResampleOptions opt;
  opt.rows = 10;
  opt.cols = 10;
  const ResampledGrid g = resample(a.mesh, a.uv, opt);
  EXPECT_EQ(g.inside_count, 100u);
  EXPECT_GT(g.stats.multiply_covered, 0u);
  for (std::size_t i = 0; i < g.positions.size(); ++i)
    EXPECT_TRUE(g.positions[i][2] == 0.0 || g.positions[i][2] == 1.0);
}

TEST(Resample, DegenerateUvTrianglesAreSkipped) {
  UvMesh m = test::plane_grid(4, 4);
  m.mesh.positions.push_back({5, 5, 5});
  m.uv.push_back({0.5, 0.5});
  const auto v = static_cast<std::uint32_t>(m.uv.size() - 1);
  m.mesh.triangles.push_back({v, v, v});  // zero uv area
  const ResampledGrid g = resample(m.mesh, m.uv);
  EXPECT_EQ(g.stats.degenerate_uv_triangles, 1u);
  for (const Vec3& p : g.positions) EXPECT_LT(p[2], 1e-12);
}

TEST(Resample, RejectsBadInput) {
  const UvMesh m = test::plane_grid(3, 3);
  std::vector<Vec2> short_uv(m.uv.begin(), m.uv.end() - 1);
  EXPECT_THROW(resample(m.mesh, short_uv), InvalidInput);
  ResampleOptions opt;
  opt.rows = 1;
  EXPECT_THROW(resample(m.mesh, m.uv, opt), InvalidInput);
  opt = {};
  opt.domain = GridDomain::Custom;
  opt.box = {1.0, 0.0, 0.0, 1.0};
  EXPECT_THROW(resample(m.mesh, m.uv, opt), InvalidInput);
  opt.box = {0.0, 0.0, 1.0, std::numeric_limits<double>::infinity()};
  EXPECT_THROW(resample(m.mesh, m.uv, opt), InvalidInput);
  opt = {};
  opt.inside_tolerance = 0.5;
  EXPECT_THROW(resample(m.mesh, m.uv, opt), InvalidInput);
  opt = {};
  opt.rows = opt.cols = 65536;
  EXPECT_THROW(opt.validate(), InvalidInput);
  TriMesh bad = m.mesh;
  bad.triangles.push_back({0, 1, 99});
  EXPECT_THROW(resample(bad, m.uv), InvalidInput);
  bad = m.mesh;
  bad.positions[2][1] = std::nan("");
  EXPECT_THROW(resample(bad, m.uv), InvalidInput);
  std::vector<double> attr(m.uv.size(), 0.0);
  attr[3] = std::numeric_limits<double>::infinity();
  const std::span<const double> attrs[] = {attr};
  EXPECT_THROW(resample(m.mesh, m.uv, {}, attrs), InvalidInput);
  const std::vector<Vec2> flat(m.uv.size(), Vec2{0.5, 0.5});
  EXPECT_THROW(resample(m.mesh, flat), InvalidInput);  // no extent for the bounds box
  EXPECT_EQ(parse_grid_domain("disk"), GridDomain::UnitDisk);
  EXPECT_EQ(to_string(GridDomain::UnitSquare), "square");
  EXPECT_THROW(parse_grid_domain("circle"), InvalidInput);
}

TEST(Resample, CustomBoxLargerThanTheDomain) {
  const UvMesh m = test::plane_grid(6, 6);
  ResampleOptions opt;
  opt.domain = GridDomain::Custom;
  opt.box = {-1.0, -1.0, 2.0, 2.0};
  opt.rows = 31;
  opt.cols = 31;
  const ResampledGrid g = resample(m.mesh, m.uv, opt);
  // Grid points at multiples of 0.1 in [-1, 2]: those in [0, 1]^2 are inside (11 x 11).
  EXPECT_EQ(g.inside_count, 121u);
}

}  // namespace
}  // namespace isoparam
