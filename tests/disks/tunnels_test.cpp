// Closing tunnels in binary masks; the local Euler characteristic it relies on.
#include <gtest/gtest.h>

#include <random>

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

}  // namespace
}  // namespace isoparam
