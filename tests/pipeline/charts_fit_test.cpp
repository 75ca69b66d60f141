// Charts that fit the surface: every chart of the chain flip-free and free of degenerate uv
// triangles with a modest boundary, on high-genus synthetic surfaces and on the real
// volumes of ../shared/data.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include "disks/disks_test_util.hpp"
#include "isoparam/charts.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"

namespace isoparam {
namespace {

/// Bounds on the boundary share (boundary vertices / vertices) that the chain reaches by
/// default (docs/charts.md has the measured figures): over all charts together, and per
/// chart where the surface's handles are sparse (the gyroid). A chart of a region dense
/// with small handles (a noisy scan) is opened by a long cut graph and can hold far more;
/// kMaxChartShareNoisy is the figure measured there, not a goal.
constexpr double kMaxTotalShare = 0.35;
constexpr double kMaxChartShare = 0.25;
constexpr double kMaxChartShareNoisy = 0.95;

/// A sphere of radius r in an n^3 float volume, its field perturbed by a fixed hash noise
/// of amplitude `noise` (voxels): the level set gets many small handles and bubbles, like a
/// noisy scan's.
Volume noisy_sphere(std::int64_t n, double r, double noise) {
  Lattice lat;
  lat.dims = {n, n, n};
  std::vector<float> data(static_cast<std::size_t>(n * n * n));
  const double c = 0.5 * static_cast<double>(n - 1);
  std::size_t idx = 0;
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i, ++idx) {
        std::uint64_t h = static_cast<std::uint64_t>(idx) * 0x9E3779B97F4A7C15ull;
        h ^= h >> 31;
        h *= 0xBF58476D1CE4E5B9ull;
        h ^= h >> 29;
        const double u = static_cast<double>(h >> 11) / 9007199254740992.0;  // [0, 1)
        const double dx = static_cast<double>(i) - c, dy = static_cast<double>(j) - c,
                     dz = static_cast<double>(k) - c;
        data[idx] = static_cast<float>(r - std::sqrt(dx * dx + dy * dy + dz * dz) +
                                       noise * (2.0 * u - 1.0));
      }
  return Volume(lat, Volume::Storage(std::move(data)), "noisy sphere");
}

/// Every chart is a disk without flipped or degenerate uv triangles, its boundary within
/// the bound, and the charts cover the chosen components up to the dropped pieces.
void expect_clean_charts(const DisksResult& r, const std::string& what,
                         double share_bound = kMaxChartShareNoisy) {
  ASSERT_FALSE(r.charts.empty()) << what;
  double max_share = 0.0, charts_area = 0.0;
  std::uint64_t vertices = 0, boundary = 0;
  for (const Chart& c : r.charts) {
    EXPECT_EQ(c.boundary_loops, 1u) << what << ": " << c.name;
    EXPECT_EQ(c.euler, 1) << what << ": " << c.name;
    EXPECT_EQ(c.quality.flipped, 0u) << what << ": " << c.name;
    EXPECT_EQ(c.quality.degenerate_uv, 0u) << what << ": " << c.name;
    EXPECT_EQ(c.quality.nonfinite, 0u) << what << ": " << c.name;
    EXPECT_LE(c.boundary_share(), share_bound)
        << what << ": " << c.name << " has " << c.boundary.size() << " of "
        << c.surface.mesh.num_vertices() << " vertices on its boundary";
    max_share = std::max(max_share, c.boundary_share());
    charts_area += c.area;
    vertices += c.surface.mesh.num_vertices();
    boundary += c.boundary.size();
  }
  const double total_share = static_cast<double>(boundary) / static_cast<double>(vertices);
  EXPECT_LE(total_share, kMaxTotalShare) << what;
  double chosen = 0.0, dropped = 0.0;
  for (std::uint32_t c : r.components) chosen += r.topology.components[c].area;
  for (const DisksStep& s : r.steps)
    if (s.action == "drop_piece")
      for (const auto& [k, x] : s.numbers)
        if (k == "area") dropped += x;
  EXPECT_NEAR(charts_area + dropped, chosen, 1e-6 * chosen) << what;
  std::cout << "[ charts   ] " << what << ": " << r.charts.size() << " charts, " << vertices
            << " vertices, boundary share " << total_share << " in all, at most " << max_share
            << " per chart, dropped "
            << (chosen > 0 ? 100.0 * dropped / chosen : 0.0) << "% of the area, "
            << r.timings.total << " s\n";
}

std::int64_t genus_of_largest(const DisksResult& r) {
  return r.topology.components[r.components.front()].genus;
}

TEST(ChartsFit, GyroidHighGenus) {
  // Three periods: genus 94 and 13 boundary loops in the large piece.
  const auto g = synthetic::gyroid(72, 3.0);
  DisksOptions o;
  o.chart_vertices = 6000;
  const DisksResult r = flatten_disks(*g, synthetic::gyroid_iso, o);
  EXPECT_GE(genus_of_largest(r), 90);
  EXPECT_GT(r.charts.size(), 3u);
  expect_clean_charts(r, "gyroid 72^3, 3 periods", kMaxChartShare);
}

TEST(ChartsFit, NoisySphereWithSmallHandles) {
  const Volume v = noisy_sphere(64, 24.0, 1.3);
  DisksOptions o;
  o.chart_vertices = 5000;
  const DisksResult r = flatten_disks(v, 0.0, o);
  EXPECT_GE(genus_of_largest(r), 20) << "the noise should make many small handles";
  std::cout << "[ charts   ] noisy sphere: genus " << genus_of_largest(r) << "\n";
  expect_clean_charts(r, "noisy sphere 64^3");
}

TEST(ChartsFit, OneDiskOptionStillFlattensSmallPieces) {
  // chart_vertices 0 keeps one disk per piece; flips are still halved away.
  const auto g = synthetic::gyroid(40, 2.0);
  DisksOptions o;
  o.chart_vertices = 0;
  const DisksResult r = flatten_disks(*g, synthetic::gyroid_iso, o);
  expect_clean_charts(r, "gyroid 40^3, one disk per piece", kMaxChartShare);
  EXPECT_THROW(
      {
        DisksOptions bad;
        bad.chart_vertices = 10;
        bad.validate();
      },
      InvalidInput);
}

TEST(ChartsFit, SameChartsForAnyThreadCount) {
  const Volume v = noisy_sphere(48, 18.0, 1.3);
  DisksOptions o;
  o.chart_vertices = 2000;
  DisksResult one, all;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    one = flatten_disks(v, 0.0, o);
  }
  all = flatten_disks(v, 0.0, o);
  ASSERT_GT(one.charts.size(), 2u);
  ASSERT_EQ(one.charts.size(), all.charts.size());
  for (std::size_t k = 0; k < one.charts.size(); ++k) {
    EXPECT_EQ(one.charts[k].name, all.charts[k].name);
    EXPECT_EQ(one.charts[k].surface.mesh.triangles, all.charts[k].surface.mesh.triangles);
    EXPECT_EQ(one.charts[k].uv, all.charts[k].uv) << one.charts[k].name;
  }
}

/// The real volumes at isovalues across their range: the README's and p10 / p50 / p90 of
/// the voxels above each volume's minimum (docs/charts.md has the table).
struct RealCase {
  const char* file;
  double iso;
  Box crop;  ///< empty: the whole volume
};

class ChartsFitReal : public ::testing::TestWithParam<RealCase> {};

TEST_P(ChartsFitReal, EveryChartClean) {
  const RealCase& c = GetParam();
  if (!testing::have_shared(c.file)) GTEST_SKIP() << c.file << " not found in " << ISOPARAM_SHARED_DATA;
  const Volume v = read_nrrd(testing::shared_file(c.file));
  DisksOptions o;
  o.crop = c.crop;
  const DisksResult r = flatten_disks(v, c.iso, o);
  expect_clean_charts(r, std::string(c.file) + " at " + std::to_string(c.iso));
}

Box box(std::int64_t x0, std::int64_t y0, std::int64_t z0, std::int64_t x1, std::int64_t y1,
        std::int64_t z1) {
  Box b;
  b.lo = {x0, y0, z0};
  b.hi = {x1, y1, z1};
  return b;
}

INSTANTIATE_TEST_SUITE_P(
    SharedData, ChartsFitReal,
    ::testing::Values(RealCase{"mricron_ch2_181x217x181.nrrd", 60, box(40, 40, 60, 140, 180, 140)},
                      RealCase{"mricron_ch2_181x217x181.nrrd", 90, box(40, 40, 60, 140, 180, 140)},
                      RealCase{"mricron_ch2_181x217x181.nrrd", 24, box(40, 40, 60, 140, 180, 140)},
                      RealCase{"mricron_ch2_181x217x181.nrrd", 116, box(40, 40, 60, 140, 180, 140)},
                      RealCase{"mricron_ch2_brainmask_181x217x181.nrrd", 0.5, {}},
                      RealCase{"cgal_skull_64.nrrd", 2.69343e-06, {}},
                      RealCase{"cgal_skull_64.nrrd", 0.0206188, {}},
                      RealCase{"cgal_skull_64.nrrd", 2.63671, {}},
                      RealCase{"dxsamples_mri_head_128x128x16.nrrd", 2349, {}},
                      RealCase{"dxsamples_mri_head_128x128x16.nrrd", 8184, {}},
                      RealCase{"dxsamples_mri_head_128x128x16.nrrd", 19258, {}},
                      RealCase{"mricron_ch2better_301x370x316.nrrd", 74, box(100, 130, 120, 200, 230, 200)},
                      RealCase{"mricron_ch2better_301x370x316.nrrd", 93, box(100, 130, 120, 200, 230, 200)},
                      RealCase{"mricron_ch2better_301x370x316.nrrd", 114, box(100, 130, 120, 200, 230, 200)}),
    [](const ::testing::TestParamInfo<RealCase>& p) {
      std::string n = std::string(p.param.file).substr(0, 12) + "_" +
                      std::to_string(p.index);
      for (char& ch : n)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return n;
    });

}  // namespace
}  // namespace isoparam
