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
/// With the small handles closed in the volume first (close_handles), measured on the noisy
/// sphere and the ch2 T1 crop (docs/charts.md): per chart of at least kSizedChart
/// vertices, and over all charts. (A chart peeled off by a halving can be a dozen vertices,
/// most of them on its boundary whatever the surface.)
constexpr std::size_t kSizedChart = 1000;
constexpr double kMaxSizedShareHandlesClosed = 0.25;
constexpr double kMaxTotalShareHandlesClosed = 0.15;

/// Every chart is a disk without flipped or degenerate uv triangles, its boundary within
/// the bound, and the charts cover the chosen components up to the dropped pieces.
void expect_clean_charts(const DisksResult& r, const std::string& what,
                         double share_bound = kMaxChartShareNoisy,
                         double sized_bound = kMaxChartShareNoisy,
                         double total_bound = kMaxTotalShare) {
  ASSERT_FALSE(r.charts.empty()) << what;
  double max_share = 0.0, max_sized = 0.0, charts_area = 0.0;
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
    if (c.surface.mesh.num_vertices() >= kSizedChart) {
      EXPECT_LE(c.boundary_share(), sized_bound)
          << what << ": " << c.name << " has " << c.boundary.size() << " of "
          << c.surface.mesh.num_vertices() << " vertices on its boundary";
      max_sized = std::max(max_sized, c.boundary_share());
    }
    max_share = std::max(max_share, c.boundary_share());
    charts_area += c.area;
    vertices += c.surface.mesh.num_vertices();
    boundary += c.boundary.size();
  }
  const double total_share = static_cast<double>(boundary) / static_cast<double>(vertices);
  EXPECT_LE(total_share, total_bound) << what;
  double chosen = 0.0, dropped = 0.0;
  for (std::uint32_t c : r.components) chosen += r.topology.components[c].area;
  for (const DisksStep& s : r.steps)
    if (s.action == "drop_piece")
      for (const auto& [k, x] : s.numbers)
        if (k == "area") dropped += x;
  EXPECT_NEAR(charts_area + dropped, chosen, 1e-6 * chosen) << what;
  std::cout << "[ charts   ] " << what << ": " << r.charts.size() << " charts, " << vertices
            << " vertices, boundary share " << total_share << " in all, at most " << max_share
            << " per chart (" << max_sized << " of " << kSizedChart << "+ vertices), dropped "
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
  const Volume v = testing::noisy_sphere(64, 24.0, 1.3);
  DisksOptions o;
  o.chart_vertices = 5000;
  const DisksResult r = flatten_disks(v, 0.0, o);
  EXPECT_GE(genus_of_largest(r), 20) << "the noise should make many small handles";
  std::cout << "[ charts   ] noisy sphere: genus " << genus_of_largest(r) << "\n";
  expect_clean_charts(r, "noisy sphere 64^3");
}

TEST(ChartsFit, ClosingHandlesShortensTheBoundary) {
  // The same noisy sphere with its small handles closed in the volume first: fewer
  // handles, shorter cut graphs, less of every chart on its boundary.
  const Volume v = testing::noisy_sphere(64, 24.0, 1.3);
  DisksOptions o;
  o.chart_vertices = 5000;
  const DisksResult plain = flatten_disks(v, 0.0, o);
  o.close_handles = true;
  const DisksResult r = flatten_disks(v, 0.0, o);
  ASSERT_FALSE(r.steps.empty());
  EXPECT_EQ(r.steps.front().action, "close_handles");
  EXPECT_GT(r.handles.handles_closed, 0);
  EXPECT_LE(genus_of_largest(r), genus_of_largest(plain) / 4)
      << genus_of_largest(plain) << " -> " << genus_of_largest(r);
  auto total_share = [](const DisksResult& x) {
    std::uint64_t b = 0, nv = 0;
    for (const Chart& c : x.charts) {
      b += c.boundary.size();
      nv += c.surface.mesh.num_vertices();
    }
    return static_cast<double>(b) / static_cast<double>(nv);
  };
  EXPECT_LT(total_share(r), 0.75 * total_share(plain));
  std::cout << "[ charts   ] noisy sphere, handles closed: genus " << genus_of_largest(plain)
            << " -> " << genus_of_largest(r) << ", boundary share of all charts "
            << total_share(plain) << " -> " << total_share(r) << "\n";
  expect_clean_charts(r, "noisy sphere 64^3, handles closed", kMaxChartShareNoisy,
                      kMaxSizedShareHandlesClosed, kMaxTotalShareHandlesClosed);
  DisksOptions both;
  both.close_handles = both.close_tunnels = true;
  EXPECT_THROW(both.validate(), InvalidInput);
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
  const Volume v = testing::noisy_sphere(48, 18.0, 1.3);
  for (const bool close : {false, true}) {
    DisksOptions o;
    o.chart_vertices = 2000;
    o.close_handles = close;
    DisksResult one, all;
    {
      tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
      one = flatten_disks(v, 0.0, o);
    }
    all = flatten_disks(v, 0.0, o);
    ASSERT_GT(one.charts.size(), 2u);
    ASSERT_EQ(one.charts.size(), all.charts.size());
    EXPECT_EQ(one.handles.changed_voxels, all.handles.changed_voxels);
    if (close) {
      EXPECT_GT(one.handles.changed_voxels, 0u);
    }
    for (std::size_t k = 0; k < one.charts.size(); ++k) {
      EXPECT_EQ(one.charts[k].name, all.charts[k].name);
      EXPECT_EQ(one.charts[k].surface.mesh.triangles, all.charts[k].surface.mesh.triangles);
      EXPECT_EQ(one.charts[k].uv, all.charts[k].uv) << one.charts[k].name;
    }
  }
}

/// The real volumes at isovalues across their range: the README's and p10 / p50 / p90 of
/// the voxels above each volume's minimum (docs/charts.md has the table).
struct RealCase {
  const char* file;
  double iso;
  Box crop;  ///< empty: the whole volume
  bool close_handles = false;
};

class ChartsFitReal : public ::testing::TestWithParam<RealCase> {};

TEST_P(ChartsFitReal, EveryChartClean) {
  const RealCase& c = GetParam();
  if (!testing::have_shared(c.file)) GTEST_SKIP() << c.file << " not found in " << ISOPARAM_SHARED_DATA;
  const Volume v = read_nrrd(testing::shared_file(c.file));
  DisksOptions o;
  o.crop = c.crop;
  o.close_handles = c.close_handles;
  const DisksResult r = flatten_disks(v, c.iso, o);
  expect_clean_charts(r,
                      std::string(c.file) + " at " + std::to_string(c.iso) +
                          (c.close_handles ? ", handles closed" : ""),
                      kMaxChartShareNoisy,
                      c.close_handles ? kMaxSizedShareHandlesClosed : kMaxChartShareNoisy,
                      c.close_handles ? kMaxTotalShareHandlesClosed : kMaxTotalShare);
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
                      RealCase{"mricron_ch2better_301x370x316.nrrd", 114, box(100, 130, 120, 200, 230, 200)},
                      RealCase{"mricron_ch2_181x217x181.nrrd", 60, box(40, 40, 60, 140, 180, 140), true},
                      RealCase{"mricron_ch2_181x217x181.nrrd", 90, box(40, 40, 60, 140, 180, 140), true}),
    [](const ::testing::TestParamInfo<RealCase>& p) {
      std::string n = std::string(p.param.file).substr(0, 12) + "_" +
                      std::to_string(p.index);
      for (char& ch : n)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
      return n;
    });

}  // namespace
}  // namespace isoparam
