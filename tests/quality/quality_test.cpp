// Quality report: exact values for maps whose distortion is known in closed form, flipped
// and degenerate triangles, bad input, determinism across thread counts, and the JSON.
#include "isoparam/quality.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <barrier>
#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <numbers>
#include <span>
#include <thread>
#include <vector>

#include "isoparam/error.hpp"

namespace isoparam {
namespace {

// An n x n grid of unit squares in a plane of 3-D, each square split by a diagonal whose
// direction alternates; vertex (a, b) has in-plane coordinates (a + jitter, b + jitter).
// The plane is spanned by two orthonormal vectors ex, ey (so in-plane coordinates are an
// isometric uv). Returns the in-plane coordinates as the identity uv.
struct Grid {
  TriMesh mesh;
  std::vector<Vec2> plane_uv;
};

Grid make_grid(int n, double jitter = 0.0) {
  const double s = 1.0 / std::sqrt(3.0), t = 1.0 / std::sqrt(2.0);
  const Vec3 ex{s, s, s};     // unit
  const Vec3 ey{t, -t, 0.0};  // unit, orthogonal to ex
  const Vec3 origin{0.25, -1.5, 2.0};
  Grid g;
  for (int b = 0; b <= n; ++b)
    for (int a = 0; a <= n; ++a) {
      // A fixed pseudo-random jitter (no global state).
      const double ja = jitter * std::sin(12.9898 * a + 78.233 * b);
      const double jb = jitter * std::cos(39.3467 * a + 11.135 * b);
      const double x = a + ja, y = b + jb;
      g.plane_uv.push_back({x, y});
      g.mesh.positions.push_back({origin[0] + x * ex[0] + y * ey[0],
                                  origin[1] + x * ex[1] + y * ey[1],
                                  origin[2] + x * ex[2] + y * ey[2]});
    }
  auto id = [&](int a, int b) { return static_cast<std::uint32_t>(b * (n + 1) + a); };
  for (int b = 0; b < n; ++b)
    for (int a = 0; a < n; ++a) {
      const auto v00 = id(a, b), v10 = id(a + 1, b), v01 = id(a, b + 1), v11 = id(a + 1, b + 1);
      if ((a + b) % 2 == 0) {
        g.mesh.triangles.push_back({v00, v10, v11});
        g.mesh.triangles.push_back({v00, v11, v01});
      } else {
        g.mesh.triangles.push_back({v00, v10, v01});
        g.mesh.triangles.push_back({v10, v11, v01});
      }
    }
  return g;
}

double signed_area(const Vec2& a, const Vec2& b, const Vec2& c) {
  return 0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]));
}

// Interior angle at a of triangle abc, by the law of cosines (independent of the library).
double angle2(const Vec2& a, const Vec2& b, const Vec2& c) {
  const double ab = std::hypot(b[0] - a[0], b[1] - a[1]), ac = std::hypot(c[0] - a[0], c[1] - a[1]);
  const double bc = std::hypot(c[0] - b[0], c[1] - b[1]);
  return std::acos(std::clamp((ab * ab + ac * ac - bc * bc) / (2 * ab * ac), -1.0, 1.0));
}

TEST(Quality, IdentityOfPlanarMeshHasNoDistortion) {
  const Grid g = make_grid(12, 0.2);
  for (double scale : {1.0, 3.5}) {
    std::vector<Vec2> uv = g.plane_uv;
    for (auto& p : uv) p = {scale * p[0], scale * p[1]};
    const QualityReport r = quality(g.mesh, uv);
    EXPECT_EQ(r.triangles, g.mesh.triangles.size());
    EXPECT_EQ(r.valid, r.triangles);
    EXPECT_EQ(r.flipped, 0u);
    EXPECT_EQ(r.degenerate, 0u);
    EXPECT_EQ(r.orientation, 1);
    EXPECT_NEAR(r.conformal_mean, 1.0, 1e-12);
    EXPECT_NEAR(r.conformal_max, 1.0, 1e-12);
    EXPECT_NEAR(r.conformal_area_mean, 1.0, 1e-12);
    EXPECT_NEAR(r.angle_error_mean_deg, 0.0, 1e-10);
    EXPECT_NEAR(r.angle_error_max_deg, 0.0, 1e-10);
    EXPECT_NEAR(r.area_log_mean, 0.0, 1e-12);
    EXPECT_NEAR(r.area_log_max, 0.0, 1e-12);
    EXPECT_NEAR(r.area_log_rms, 0.0, 1e-12);
    EXPECT_NEAR(r.stretch_l2, 1.0, 1e-12);
    EXPECT_NEAR(r.stretch_linf, 1.0, 1e-12);
    double area = 0.0;
    for (const auto& t : g.mesh.triangles)
      area += signed_area(g.plane_uv[t[0]], g.plane_uv[t[1]], g.plane_uv[t[2]]);
    EXPECT_NEAR(r.area_3d, area, 1e-9);
    EXPECT_NEAR(r.area_uv, area * scale * scale, 1e-9 * scale * scale);
    // Every triangle in the first bin of both histograms ([1, 1.1) and [0, 0.2)).
    ASSERT_EQ(r.angle_histogram.counts.size(), 20u);
    EXPECT_EQ(r.angle_histogram.counts[0], r.valid);
    EXPECT_EQ(r.angle_histogram.below + r.angle_histogram.above, 0u);
    std::uint64_t area_total = 0;
    for (auto c : r.area_histogram.counts) area_total += c;
    EXPECT_EQ(area_total, r.valid);
    EXPECT_EQ(r.area_histogram.counts[9] + r.area_histogram.counts[10], r.valid);
  }
}

TEST(Quality, MirroredMapHasNegativeOrientationAndNoFlips) {
  const Grid g = make_grid(6, 0.1);
  std::vector<Vec2> uv = g.plane_uv;
  for (auto& p : uv) p[1] = -p[1];
  const QualityReport r = quality(g.mesh, uv);
  EXPECT_EQ(r.orientation, -1);
  EXPECT_EQ(r.flipped, 0u);
  EXPECT_NEAR(r.conformal_max, 1.0, 1e-12);
  EXPECT_NEAR(r.stretch_l2, 1.0, 1e-12);
}

TEST(Quality, ScaleTwoInXHasKnownDistortion) {
  const Grid g = make_grid(10, 0.25);
  std::vector<Vec2> uv = g.plane_uv;
  for (auto& p : uv) p[0] *= 2.0;
  QualityOptions opt;
  opt.angle_histogram_lo = 1.05;  // 2 falls in the middle of bin 9: [1.95, 2.05)
  opt.angle_histogram_hi = 3.05;
  const QualityReport r = quality(g.mesh, uv, opt);
  EXPECT_EQ(r.flipped, 0u);
  EXPECT_EQ(r.degenerate, 0u);
  // sigma1 = 2, sigma2 = 1 on every triangle.
  EXPECT_NEAR(r.conformal_mean, 2.0, 1e-12);
  EXPECT_NEAR(r.conformal_max, 2.0, 1e-12);
  EXPECT_NEAR(r.conformal_area_mean, 2.0, 1e-12);
  EXPECT_EQ(r.angle_histogram.counts[9], r.valid);
  // Uniform area scaling: no area distortion.
  EXPECT_NEAR(r.area_log_mean, 0.0, 1e-12);
  EXPECT_NEAR(r.area_log_max, 0.0, 1e-12);
  EXPECT_NEAR(r.area_log_rms, 0.0, 1e-12);
  // uv -> 3-D has singular values 1 and 1/2; normalization sqrt(S_uv / S_3d) = sqrt(2).
  EXPECT_NEAR(r.stretch_l2, std::sqrt((1.0 + 0.25) / 2.0 * 2.0), 1e-12);
  EXPECT_NEAR(r.stretch_linf, std::sqrt(2.0), 1e-12);
  // Mean angle difference, computed triangle by triangle with the law of cosines.
  double sum = 0.0, mx = 0.0;
  for (const auto& t : g.mesh.triangles)
    for (int c = 0; c < 3; ++c) {
      const auto a = t[c], b = t[(c + 1) % 3], d = t[(c + 2) % 3];
      const double x = std::abs(angle2(uv[a], uv[b], uv[d]) -
                                angle2(g.plane_uv[a], g.plane_uv[b], g.plane_uv[d]));
      sum += x;
      mx = std::max(mx, x);
    }
  const double deg = 180.0 / std::numbers::pi;
  EXPECT_NEAR(r.angle_error_mean_deg,
              sum / (3.0 * static_cast<double>(g.mesh.triangles.size())) * deg, 1e-9);
  EXPECT_NEAR(r.angle_error_max_deg, mx * deg, 1e-9);
  EXPECT_GT(r.angle_error_mean_deg, 5.0);  // a real difference, not zero
}

TEST(Quality, TwoTrianglesWithDifferentAreaRatios) {
  // Unit square split along (0, 2); vertex 1 moved to (2, 0) in uv: triangle 0 maps by
  // J = [[2, -1], [0, 1]] (sigma^2 = 3 +- sqrt 5), triangle 1 by the identity.
  TriMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  const std::vector<Vec2> uv = {{0, 0}, {2, 0}, {1, 1}, {0, 1}};
  const QualityReport r = quality(m, uv);
  const double s5 = std::sqrt(5.0);
  const double k0 = (3.0 + s5) / 2.0;  // sigma1 / sigma2 of triangle 0
  EXPECT_NEAR(r.conformal_max, k0, 1e-12);
  EXPECT_NEAR(r.conformal_mean, (k0 + 1.0) / 2.0, 1e-12);
  EXPECT_NEAR(r.conformal_area_mean, (k0 + 1.0) / 2.0, 1e-12);
  // S_uv = 1.5, S_3d = 1: r0 = log((1 / 1.5) / 0.5), r1 = log((0.5 / 1.5) / 0.5).
  const double r0 = std::log(4.0 / 3.0), r1 = std::log(2.0 / 3.0);
  EXPECT_NEAR(r.area_log_mean, (std::abs(r0) + std::abs(r1)) / 2.0, 1e-12);
  EXPECT_NEAR(r.area_log_max, std::abs(r1), 1e-12);
  EXPECT_NEAR(r.area_log_rms, std::sqrt(0.5 * r0 * r0 + 0.5 * r1 * r1), 1e-12);
  // Stretch: triangle 0 (Gamma^2 + gamma^2) / 2 = (1/(3-sqrt5) + 1/(3+sqrt5)) / 2 = 3/4.
  EXPECT_NEAR(r.stretch_l2, std::sqrt((0.5 * 0.75 + 0.5 * 1.0) * 1.5), 1e-12);
  EXPECT_NEAR(r.stretch_linf, std::sqrt(1.5) / std::sqrt(3.0 - s5), 1e-12);
  EXPECT_NEAR(r.area_uv, 1.5, 1e-15);
  EXPECT_NEAR(r.area_3d, 1.0, 1e-15);
}

TEST(Quality, FlippedTrianglesAreFoundAndListed) {
  const Grid g = make_grid(8, 0.0);
  std::vector<Vec2> uv = g.plane_uv;
  // Push interior vertex (3, 3) across its right neighbours.
  uv[3 * 9 + 3] = {4.6, 3.2};
  std::vector<std::uint32_t> expected;
  for (std::uint32_t t = 0; t < g.mesh.triangles.size(); ++t) {
    const auto& tri = g.mesh.triangles[t];
    if (signed_area(uv[tri[0]], uv[tri[1]], uv[tri[2]]) < 0) expected.push_back(t);
  }
  ASSERT_FALSE(expected.empty());
  const QualityReport r = quality(g.mesh, uv);
  EXPECT_EQ(r.orientation, 1);
  EXPECT_EQ(r.flipped, expected.size());
  EXPECT_EQ(r.flipped_triangles, expected);
  const OrientationReport o = classify_orientation(g.mesh, uv);
  EXPECT_EQ(o.orientation, 1);
  EXPECT_EQ(o.flipped, expected);
  // Mirrored, the same triangles are the flipped ones (the majority turns with the map).
  for (auto& p : uv) p[0] = -p[0];
  EXPECT_EQ(quality(g.mesh, uv).flipped_triangles, expected);
  EXPECT_EQ(quality(g.mesh, uv).orientation, -1);
}

TEST(Quality, DegenerateTrianglesAreCountedAndExcluded) {
  TriMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0},   // good
                 {2, 0, 0}, {3, 0, 0}, {2, 1, 0},   // collinear in uv
                 {4, 0, 0}, {5, 0, 0}, {6, 0, 0},   // zero 3-D area
                 {7, 0, 0}, {8, 0, 0}, {7, 1, 0}};  // non-finite uv
  m.triangles = {{0, 1, 2}, {3, 4, 5}, {6, 7, 8}, {9, 10, 11}};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Vec2> uv = {{0, 0}, {1, 0}, {0, 1}, {0, 0}, {1, 1},   {2, 2},
                                {0, 0}, {1, 0}, {0, 1}, {0, 0}, {nan, 0}, {0, 1}};
  const QualityReport r = quality(m, uv);
  EXPECT_EQ(r.triangles, 4u);
  EXPECT_EQ(r.valid, 1u);
  EXPECT_EQ(r.degenerate, 3u);
  EXPECT_EQ(r.degenerate_uv, 1u);
  EXPECT_EQ(r.degenerate_3d, 1u);
  EXPECT_EQ(r.nonfinite, 1u);
  EXPECT_EQ(r.degenerate_triangles, (std::vector<std::uint32_t>{1, 2, 3}));
  EXPECT_EQ(r.flipped, 0u);
  // The statistics are those of triangle 0 alone (the identity).
  EXPECT_NEAR(r.conformal_max, 1.0, 1e-12);
  EXPECT_NEAR(r.stretch_linf, 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.area_3d, 0.5);
  // A tiny but real uv triangle counts as degenerate below the relative threshold only.
  TriMesh m2;
  m2.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  m2.triangles = {{0, 1, 2}, {1, 3, 2}};
  const std::vector<Vec2> uv2 = {{0, 0}, {1, 0}, {0, 1}, {1e-12, 1.0 - 1e-12 + 1e-13}};
  // Triangle 1 is a needle: uv area about 5e-14 against a longest edge of sqrt 2.
  EXPECT_EQ(quality(m2, uv2).degenerate_uv, 1u);
  QualityOptions exact;
  exact.degenerate_relative_area = 0.0;
  EXPECT_EQ(quality(m2, uv2, exact).degenerate_uv, 0u);
}

TEST(Quality, TinyWellShapedTrianglesAreNotDegenerate) {
  // Size does not make a triangle degenerate, shape does: a triangle 1e-7 across, away from
  // the origin, next to one of size 1 (as marching cubes makes near lattice points).
  TriMesh m;
  const double h = 1e-7;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}, {5 + h, 5, 5}, {5, 5 + h, 5}};
  m.triangles = {{0, 1, 2}, {3, 4, 5}};
  const std::vector<Vec2> uv = {{0, 0},          {1, 0}, {0, 1}, {0.02, 0.01}, {0.02 + 2 * h, 0.01},
                                {0.02, 0.01 + h}};
  const QualityReport r = quality(m, uv);
  EXPECT_EQ(r.degenerate, 0u);
  EXPECT_EQ(r.valid, 2u);
  EXPECT_NEAR(r.conformal_max, 2.0, 1e-6);  // the small one is scaled by 2 along x
  // A needle of the same size is degenerate.
  std::vector<Vec2> needle = uv;
  needle[5] = {0.02 + h, 0.01 + 1e-20};
  const QualityReport n = quality(m, needle);
  EXPECT_EQ(n.degenerate_uv, 1u);
  EXPECT_EQ(n.degenerate_triangles, std::vector<std::uint32_t>{1});
}

TEST(Quality, NoValidTriangleGivesNaNStatistics) {
  TriMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  m.triangles = {{0, 1, 2}};
  const std::vector<Vec2> uv = {{0, 0}, {1, 0}, {0, 1}};
  const QualityReport r = quality(m, uv);
  EXPECT_EQ(r.valid, 0u);
  EXPECT_TRUE(std::isnan(r.stretch_l2));
  const auto j = nlohmann::json::parse(to_json(r));
  EXPECT_TRUE(j["stretch"]["l2"].is_null());
  // An empty mesh is fine too.
  const QualityReport e = quality(TriMesh{}, {});
  EXPECT_EQ(e.triangles, 0u);
  EXPECT_EQ(e.flipped, 0u);
}

TEST(Quality, BadInputThrows) {
  const Grid g = make_grid(2);
  std::vector<Vec2> uv = g.plane_uv;
  uv.pop_back();
  EXPECT_THROW(quality(g.mesh, uv), InvalidInput);
  TriMesh m = g.mesh;
  m.triangles[3][1] = 1000;
  try {
    quality(m, g.plane_uv);
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("triangle 3"), std::string::npos) << e.what();
  }
  QualityOptions bad;
  bad.histogram_bins = 0;
  EXPECT_THROW(quality(g.mesh, g.plane_uv, bad), InvalidInput);
  bad = {};
  bad.angle_histogram_lo = 0.5;
  EXPECT_THROW(bad.validate(), InvalidInput);
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST(Quality, SameBitsForAnyThreadCount) {
  const Grid g = make_grid(160, 0.3);  // 51200 triangles, several blocks
  std::vector<Vec2> uv = g.plane_uv;
  for (auto& p : uv) p = {p[0] + 0.2 * std::sin(p[1] * 0.3), p[1] + 0.1 * p[0] * p[0] / 160.0};
  auto run = [&](int threads) {
    tbb::task_arena arena(threads);
    QualityReport r;
    arena.execute([&] { r = quality(g.mesh, uv); });
    return r;
  };
  const QualityReport a = run(1), b = run(2), c = run(tbb::task_arena::automatic);
  for (const QualityReport* x : {&b, &c}) {
    EXPECT_EQ(to_json(a), to_json(*x));
    for (auto [p, q] : {std::pair{a.stretch_l2, x->stretch_l2},
                        {a.area_log_rms, x->area_log_rms},
                        {a.conformal_mean, x->conformal_mean},
                        {a.area_3d, x->area_3d}})
      EXPECT_TRUE(same_bits(p, q));
    EXPECT_EQ(a.flipped_triangles, x->flipped_triangles);
  }
  EXPECT_GT(a.conformal_max, 1.01);  // a real map, not the identity
}

// quality() with a reduction: the parts of a mesh (three unequal runs of its triangles,
// each on its own thread standing in for a process; the reduction sums the parts in part
// order between two barriers) get the whole mesh's report: the same counts, histograms and
// orientation, sums equal up to rounding, and each part's own flipped triangles.
TEST(Quality, PartsWithAReductionGiveTheWholeReport) {
  const Grid g = make_grid(60, 0.3);  // 7200 triangles
  std::vector<Vec2> uv = g.plane_uv;
  for (auto& p : uv) p = {p[0] + 0.2 * std::sin(p[1] * 0.3), p[1] + 0.1 * p[0] * p[0] / 60.0};
  uv[20 * 61 + 20] = {22.5, 20.4};  // some flipped triangles
  const QualityReport whole = quality(g.mesh, uv);
  ASSERT_GT(whole.flipped, 0u);
  constexpr int kParts = 3;
  const std::size_t cut[kParts + 1] = {0, 1000, 4100, g.mesh.triangles.size()};
  std::vector<TriMesh> parts(kParts);
  for (int k = 0; k < kParts; ++k) {
    parts[k].positions = g.mesh.positions;
    parts[k].triangles.assign(g.mesh.triangles.begin() + static_cast<std::ptrdiff_t>(cut[k]),
                              g.mesh.triangles.begin() + static_cast<std::ptrdiff_t>(cut[k + 1]));
  }
  std::barrier<> sync(kParts);
  std::vector<std::uint64_t> counts[kParts];
  std::vector<double> sums[kParts], maxima[kParts];
  auto reduce_for = [&](int k) -> QualityReduce {
    return [&, k](std::span<std::uint64_t> c, std::span<double> s, std::span<double> m) {
      counts[k].assign(c.begin(), c.end());
      sums[k].assign(s.begin(), s.end());
      maxima[k].assign(m.begin(), m.end());
      sync.arrive_and_wait();
      for (std::size_t i = 0; i < c.size(); ++i) {
        c[i] = 0;
        for (int q = 0; q < kParts; ++q) c[i] += counts[q][i];
      }
      for (std::size_t i = 0; i < s.size(); ++i) {
        s[i] = 0.0;
        for (int q = 0; q < kParts; ++q) s[i] += sums[q][i];
      }
      for (std::size_t i = 0; i < m.size(); ++i)
        for (int q = 0; q < kParts; ++q) m[i] = std::max(m[i], maxima[q][i]);
      sync.arrive_and_wait();  // every part has read the others' before the next call
    };
  };
  QualityReport r[kParts];
  {
    std::vector<std::jthread> threads;
    for (int k = 0; k < kParts; ++k)
      threads.emplace_back([&, k] { r[k] = quality(parts[k], uv, {}, reduce_for(k)); });
  }
  std::vector<std::uint32_t> flipped;
  for (int k = 0; k < kParts; ++k) {
    EXPECT_EQ(r[k].triangles, whole.triangles);
    EXPECT_EQ(r[k].valid, whole.valid);
    EXPECT_EQ(r[k].orientation, whole.orientation);
    EXPECT_EQ(r[k].flipped, whole.flipped);
    EXPECT_EQ(r[k].degenerate, whole.degenerate);
    EXPECT_EQ(r[k].angle_histogram.counts, whole.angle_histogram.counts);
    EXPECT_EQ(r[k].area_histogram.counts, whole.area_histogram.counts);
    EXPECT_EQ(r[k].conformal_max, whole.conformal_max);
    for (auto [p, q] : {std::pair{r[k].area_3d, whole.area_3d},
                        {r[k].area_uv, whole.area_uv},
                        {r[k].conformal_mean, whole.conformal_mean},
                        {r[k].area_log_rms, whole.area_log_rms},
                        {r[k].area_log_max, whole.area_log_max},  // against the whole's totals
                        {r[k].stretch_l2, whole.stretch_l2}})
      EXPECT_NEAR(p, q, 1e-12 * std::abs(q));
    EXPECT_EQ(to_json(r[k]), to_json(r[0]));  // every part the same report
    for (std::uint32_t t : r[k].flipped_triangles)
      flipped.push_back(t + static_cast<std::uint32_t>(cut[k]));
  }
  EXPECT_EQ(flipped, whole.flipped_triangles);
}

TEST(Quality, JsonHasTheKeysAndRoundTrips) {
  const Grid g = make_grid(5, 0.2);
  std::vector<Vec2> uv = g.plane_uv;
  for (auto& p : uv) p = {p[0] * 1.7 + 0.1 * p[1] * p[1], p[1] * 0.9};
  const QualityReport r = quality(g.mesh, uv);
  const auto j = nlohmann::json::parse(to_json(r));
  for (const char* k :
       {"triangles", "valid", "orientation", "flipped", "degenerate", "degenerate_uv",
        "degenerate_3d", "nonfinite", "area_3d", "area_uv", "angle", "area", "stretch"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["flipped"].get<std::uint64_t>(), r.flipped);
  EXPECT_TRUE(same_bits(j["stretch"]["l2"].get<double>(), r.stretch_l2));
  EXPECT_TRUE(same_bits(j["angle"]["conformal_mean"].get<double>(), r.conformal_mean));
  EXPECT_TRUE(same_bits(j["area"]["log_rms"].get<double>(), r.area_log_rms));
  EXPECT_EQ(j["angle"]["histogram"]["counts"].size(), 20u);
  EXPECT_EQ(j["area"]["histogram"]["counts"].get<std::vector<std::uint64_t>>(),
            r.area_histogram.counts);
}

}  // namespace
}  // namespace isoparam
