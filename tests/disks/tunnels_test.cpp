// Closing tunnels in binary masks; the local Euler characteristic it relies on.
#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "disks_test_util.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"

namespace isoparam {
namespace {

std::int64_t extracted_euler(const Volume& mask) {
  return analyze_topology(extract_isosurface(mask, 0.5).mesh).euler;
}

TEST(MaskEuler, MatchesTheExtractedSurface) {
  // Random masks hit every cell configuration and many ambiguous faces.
  for (unsigned seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    const double density = 0.2 + 0.1 * seed;
    std::bernoulli_distribution in(density);
    Lattice lat;
    lat.dims = {13, 11, 12};
    std::vector<std::uint8_t> bits(static_cast<std::size_t>(lat.points()));
    for (auto& b : bits) b = in(rng) ? 1 : 0;
    const Volume v(lat, Volume::Storage(bits), "random mask");
    EXPECT_EQ(mask_surface_euler(v), extracted_euler(v)) << "seed " << seed;
  }
  // Shapes, and a non-binary volume binarized at its isovalue.
  const Volume torus = testing::binary_mask(*synthetic::torus(32, 9.0, 4.0), 0.0);
  EXPECT_EQ(mask_surface_euler(torus), 0);
  EXPECT_EQ(extracted_euler(torus), 0);
  const Volume dt = testing::binary_mask(*synthetic::double_torus(32), 0.0);
  EXPECT_EQ(mask_surface_euler(dt), -2);
  const Volume sphere = materialize(*synthetic::sphere(20, 6.0));
  EXPECT_EQ(mask_surface_euler(sphere, 0.0), 2);
}

TEST(GreyEuler, MatchesTheExtractedSurface) {
  // Random grey values: every cell configuration and both decisions on ambiguous faces.
  for (unsigned seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> val(-1.0f, 1.0f);
    Lattice lat;
    lat.dims = {13, 11, 12};
    std::vector<float> data(static_cast<std::size_t>(lat.points()));
    for (auto& x : data) x = val(rng);
    const Volume v(lat, Volume::Storage(data), "random field");
    const double iso = 0.1 * (static_cast<double>(seed) - 3.0);
    EXPECT_EQ(grey_surface_euler(v, iso), analyze_topology(extract_isosurface(v, iso).mesh).euler)
        << "seed " << seed;
  }
  const Volume ns = testing::noisy_sphere(40, 14.0, 1.3);
  EXPECT_EQ(grey_surface_euler(ns, 0.0), analyze_topology(extract_isosurface(ns, 0.0).mesh).euler);
}

TEST(CloseTunnels, TorusWithANarrowHoleBecomesASphere) {
  // Hole radius R - r = 2.5 voxels: a closing by a ball of radius 3 plugs it.
  const Volume mask = testing::binary_mask(*synthetic::torus(32, 7.0, 4.5), 0.0);
  ASSERT_EQ(analyze_topology(extract_isosurface(mask, 0.5).mesh).components.front().genus, 1);
  TunnelClosingReport r;
  TunnelClosingOptions o;
  o.max_changed_fraction = 0.2;
  const Volume closed = close_tunnels(mask, o, &r);
  EXPECT_EQ(r.genus_before, 1);
  EXPECT_EQ(r.genus_after, 0);
  EXPECT_GT(r.changed_voxels, 0u);
  EXPECT_LE(r.changed_voxels, r.budget);
  EXPECT_FALSE(r.changed_box.empty());
  ASSERT_FALSE(r.steps.empty());
  EXPECT_EQ(r.steps.back().genus_after, 0);
  // Only voxels were added, all inside the reported box, and the count matches.
  std::uint64_t added = 0;
  const auto a = mask.data<std::uint8_t>(), b = closed.data<std::uint8_t>();
  for (std::int64_t k = 0; k < 32; ++k)
    for (std::int64_t j = 0; j < 32; ++j)
      for (std::int64_t i = 0; i < 32; ++i) {
        const auto p = static_cast<std::size_t>(mask.lattice().linear(i, j, k));
        EXPECT_GE(b[p], a[p]);
        if (b[p] != a[p]) {
          ++added;
          EXPECT_TRUE(r.changed_box.contains({i, j, k}));
        }
      }
  EXPECT_EQ(added, r.changed_voxels);
  const Topology t = analyze_topology(extract_isosurface(closed, 0.5).mesh);
  EXPECT_EQ(t.components.front().genus, 0);
  EXPECT_EQ(t.components.front().boundary_loops, 0u);
  // The plug is small: it fills the hole's throat only.
  EXPECT_LT(r.changed_voxels, 2000u);
  std::cout << "[ tunnels  ] torus R 7 r 4.5: " << r.changed_voxels << " voxels added (budget "
            << r.budget << "), genus " << r.genus_before << " -> " << r.genus_after << " at radius "
            << r.steps.back().radius << ", box " << r.changed_box.to_string() << "\n";
}

TEST(CloseTunnels, BudgetIsABound) {
  const Volume mask = testing::binary_mask(*synthetic::torus(32, 7.0, 4.5), 0.0);
  TunnelClosingReport r;
  TunnelClosingOptions o;
  o.max_changed_voxels = 3;
  const Volume closed = close_tunnels(mask, o, &r);
  EXPECT_LE(r.changed_voxels, 3u);
  EXPECT_TRUE(r.budget_exhausted);
  EXPECT_EQ(r.genus_after, 1);
  EXPECT_EQ(r.budget, 3u);
}

TEST(CloseTunnels, WideHoleStaysOpenAndSphereIsUntouched) {
  // Hole radius 5: balls up to radius 2 cannot plug it.
  const Volume torus = testing::binary_mask(*synthetic::torus(32, 9.0, 4.0), 0.0);
  TunnelClosingReport r;
  TunnelClosingOptions o;
  o.max_radius = 2;
  (void)close_tunnels(torus, o, &r);
  EXPECT_EQ(r.genus_after, 1);
  EXPECT_EQ(r.changed_voxels, 0u);
  EXPECT_EQ(r.steps.size(), 2u);
  const Volume sphere = testing::binary_mask(*synthetic::sphere(20, 6.0), 0.0);
  (void)close_tunnels(sphere, o, &r);
  EXPECT_EQ(r.genus_before, 0);
  EXPECT_TRUE(r.steps.empty());
  EXPECT_EQ(r.changed_voxels, 0u);
}

TEST(CloseTunnels, BadInput) {
  const Volume sphere = testing::binary_mask(*synthetic::sphere(20, 6.0), 0.0);
  TunnelClosingOptions o;
  o.max_radius = 0;
  EXPECT_THROW(close_tunnels(sphere, o), InvalidInput);
  o = {};
  o.component = 5;
  EXPECT_THROW(close_tunnels(sphere, o), InvalidInput);
  o = {};
  o.iso = 2.0;  // nothing inside
  EXPECT_THROW(close_tunnels(sphere, o), InvalidInput);
}

std::int64_t largest_genus(const Volume& v, double iso) {
  return analyze_topology(extract_isosurface(v, iso).mesh).components.front().genus;
}

/// Only the reported voxels changed, each to the other side of iso, inside the reported
/// box; the counts and the mask's Euler characteristic match the report.
void expect_consistent(const Volume& before, const Volume& after, double iso,
                       const HandleClosingReport& r) {
  const auto a = before.data<float>(), b = after.data<float>();
  const Lattice& lat = before.lattice();
  std::uint64_t filled = 0, carved = 0;
  for (std::int64_t k = 0; k < lat.dims[2]; ++k)
    for (std::int64_t j = 0; j < lat.dims[1]; ++j)
      for (std::int64_t i = 0; i < lat.dims[0]; ++i) {
        const auto p = static_cast<std::size_t>(lat.linear(i, j, k));
        if (a[p] == b[p]) continue;
        EXPECT_TRUE(r.changed_box.contains({i, j, k}));
        const bool was_in = static_cast<double>(a[p]) > iso, is_in = static_cast<double>(b[p]) > iso;
        EXPECT_NE(was_in, is_in) << "voxel " << i << "," << j << "," << k << " changed within its side";
        (is_in ? filled : carved) += 1;
        // A closing only raises values, an opening only lowers them.
        if (is_in) {
          EXPECT_GT(b[p], a[p]);
        } else {
          EXPECT_LT(b[p], a[p]);
        }
      }
  EXPECT_EQ(filled, r.filled_voxels);
  EXPECT_EQ(carved, r.carved_voxels);
  EXPECT_EQ(filled + carved, r.changed_voxels);
  EXPECT_LE(r.changed_voxels, r.budget);
  EXPECT_EQ(grey_surface_euler(before, iso), r.euler_before);
  EXPECT_EQ(grey_surface_euler(after, iso), r.euler_after);
  EXPECT_EQ(analyze_topology(extract_isosurface(after, iso).mesh).euler, r.euler_after);
  EXPECT_EQ(r.handles_closed, (r.euler_after - r.euler_before) / 2);
}

TEST(CloseHandles, NoisySphereLosesMostOfItsHandles) {
  const Volume v = testing::noisy_sphere(64, 24.0, 1.3);
  const std::int64_t g0 = largest_genus(v, 0.0);
  ASSERT_GE(g0, 20) << "the noise should make many small handles";
  HandleClosingReport r;
  const Volume closed = close_handles(v, 0.0, {}, &r);
  expect_consistent(v, closed, 0.0, r);
  const std::int64_t g1 = largest_genus(closed, 0.0);
  EXPECT_LE(g1, g0 / 4) << "genus " << g0 << " -> " << g1;
  EXPECT_GT(r.handles_closed, 0);
  EXPECT_GT(r.filled_voxels, 0u);
  EXPECT_GT(r.carved_voxels, 0u);
  // Few voxels change: the sphere holds about 58000.
  EXPECT_LT(r.changed_voxels, r.inside_before / 50);
  std::cout << "[ handles  ] noisy sphere 64^3: genus " << g0 << " -> " << g1 << ", "
            << r.filled_voxels << " voxels filled, " << r.carved_voxels << " carved, euler "
            << r.euler_before << " -> " << r.euler_after << "\n";
}

TEST(CloseHandles, FillsATunnelOrCarvesABridgeByItsSide) {
  // A torus with a narrow hole (radius 2.5) in grey values: filling plugs the hole. Its
  // negation has the same surface with the solid outside: the hole is then a bridge of the
  // solid, and only carving removes it.
  const Volume torus = materialize(*synthetic::torus(32, 7.0, 4.5));
  std::vector<float> neg(torus.data<float>().begin(), torus.data<float>().end());
  for (float& x : neg) x = -x;
  const Volume negated(torus.lattice(), Volume::Storage(std::move(neg)), "negated torus");
  ASSERT_EQ(largest_genus(torus, 0.0), 1);
  ASSERT_EQ(largest_genus(negated, 0.0), 1);
  HandleClosingOptions o;
  o.max_radius = 3;
  o.max_changed_fraction = 0.2;
  o.max_set_voxels = 0;
  HandleClosingReport r;
  Volume out = close_handles(torus, 0.0, o, &r);
  expect_consistent(torus, out, 0.0, r);
  EXPECT_EQ(largest_genus(out, 0.0), 0);
  EXPECT_EQ(r.carved_voxels, 0u);
  EXPECT_EQ(r.handles_closed, 1);
  o.fill = false;
  out = close_handles(torus, 0.0, o, &r);
  EXPECT_EQ(r.changed_voxels, 0u);
  EXPECT_EQ(largest_genus(out, 0.0), 1);
  out = close_handles(negated, 0.0, o, &r);
  expect_consistent(negated, out, 0.0, r);
  EXPECT_EQ(largest_genus(out, 0.0), 0);
  EXPECT_GT(r.carved_voxels, 0u);
  EXPECT_EQ(r.filled_voxels, 0u);
}

TEST(CloseHandles, KeepsTheVoxelTypeAndItsValues) {
  // uint8 data: every changed voxel takes one of the field's own values.
  const Volume v = testing::noisy_sphere(40, 14.0, 1.3);
  std::vector<std::uint8_t> bytes;
  for (const float x : v.data<float>())
    bytes.push_back(static_cast<std::uint8_t>(std::clamp(std::lround(100.0 + 20.0 * x), 0L, 255L)));
  const Volume u(v.lattice(), Volume::Storage(bytes), "uint8 noisy sphere");
  HandleClosingReport r;
  const Volume out = close_handles(u, 100.0, {}, &r);
  ASSERT_EQ(out.type(), VoxelType::UInt8);
  ASSERT_GT(r.changed_voxels, 0u);
  EXPECT_LT(largest_genus(out, 100.0), largest_genus(u, 100.0));
  EXPECT_EQ(grey_surface_euler(out, 100.0), r.euler_after);
}

TEST(CloseHandles, SameVolumeForAnyThreadCount) {
  const Volume v = testing::noisy_sphere(48, 18.0, 1.3);
  HandleClosingReport r1, r2;
  std::vector<float> one;
  {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
    const Volume a = close_handles(v, 0.0, {}, &r1);
    one.assign(a.data<float>().begin(), a.data<float>().end());
  }
  const Volume b = close_handles(v, 0.0, {}, &r2);
  EXPECT_GT(r1.changed_voxels, 0u);
  EXPECT_EQ(r1.changed_voxels, r2.changed_voxels);
  EXPECT_TRUE(std::equal(one.begin(), one.end(), b.data<float>().begin()));
}

TEST(CloseHandles, RegionLimitsTheChanges) {
  const Volume v = testing::noisy_sphere(48, 18.0, 1.3);
  HandleClosingOptions o;
  o.region = Box{{0, 0, 0}, {48, 48, 24}};
  HandleClosingReport r;
  const Volume out = close_handles(v, 0.0, o, &r);
  ASSERT_GT(r.changed_voxels, 0u);
  EXPECT_LE(r.changed_box.hi[2], 24);
}

TEST(CloseHandles, BadInput) {
  const Volume v = testing::noisy_sphere(16, 5.0, 0.5);
  HandleClosingOptions o;
  o.max_radius = 0;
  EXPECT_THROW(close_handles(v, 0.0, o), InvalidInput);
  o = {};
  o.fill = o.carve = false;
  EXPECT_THROW(close_handles(v, 0.0, o), InvalidInput);
  o = {};
  o.region = Box{{0, 0, 0}, {17, 16, 16}};
  EXPECT_THROW(close_handles(v, 0.0, o), InvalidInput);
  o = {};
  o.max_search_voxels = 0;
  EXPECT_THROW(close_handles(v, 0.0, o), InvalidInput);
  o = {};
  o.max_changed_fraction = 1.5;
  EXPECT_THROW(close_handles(v, 0.0, o), InvalidInput);
  EXPECT_THROW(close_handles(v, std::nan(""), {}), InvalidInput);
}

}  // namespace
}  // namespace isoparam
