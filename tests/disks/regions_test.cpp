// Compact regions of a surface along its 4*-network (partition_regions, cut_into_regions).
#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "disks/detail/mesh_graph.hpp"
#include "disks_test_util.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"
#include "isoparam/surface_ops.hpp"

namespace isoparam {
namespace {

TEST(Regions, CompactConnectedAlongTheNetwork) {
  const auto g = synthetic::gyroid(48, 2.0);
  const IsoSurface s = extract_isosurface(*g, synthetic::gyroid_iso);
  const Topology t = analyze_topology(s.mesh);
  const IsoSurface big = select_component(s, t, 0);
  const RegionPartition p = partition_regions(big, 12);
  ASSERT_EQ(p.count, 12u);
  ASSERT_EQ(p.region.size(), big.mesh.num_triangles());
  std::vector<std::uint64_t> per(p.count, 0);
  for (std::uint32_t r : p.region) {
    ASSERT_LT(r, p.count);
    ++per[r];
  }
  for (std::uint32_t r = 0; r < p.count; ++r) EXPECT_GT(per[r], 0u) << "region " << r;
  // The border runs along 4*-network edges only.
  for (const auto& e : p.border)
    EXPECT_TRUE(detail::on_common_plane(big.tags[e[0]], big.tags[e[1]]))
        << e[0] << "-" << e[1];
  // Cutting along it leaves one component per region (each region is connected), and the
  // network of every piece is still valid.
  const CutSurface cs = cut_along_edges(big, p.border);
  const Topology ct = analyze_topology(cs.surface.mesh);
  EXPECT_EQ(ct.components.size(), p.count);
  testing::expect_network_ok(cs.surface, "regions");
  // Deterministic; asking for more regions than cell patches gives one per patch at most.
  const RegionPartition again = partition_regions(big, 12);
  EXPECT_EQ(again.region, p.region);
  EXPECT_EQ(again.border, p.border);
  const RegionPartition one = partition_regions(big, 1);
  EXPECT_EQ(one.count, 1u);
  EXPECT_TRUE(one.border.empty());
  EXPECT_THROW(partition_regions(big, 0), InvalidInput);
}

TEST(Regions, CutIntoRegionsGivesOnePiecePerRegion) {
  const auto t = synthetic::torus(40, 12.0, 5.0);
  const IsoSurface s = extract_isosurface(*t, synthetic::torus_iso);
  RegionPartition p;
  const CutSurface cs = cut_into_regions(s, 5, &p);
  EXPECT_EQ(p.count, 5u);
  EXPECT_GT(cs.cut_edges, 0u);
  const Topology ct = analyze_topology(cs.surface.mesh);
  EXPECT_EQ(ct.components.size(), 5u);
  std::uint64_t genus = 0;
  for (const ComponentInfo& c : ct.components) genus += static_cast<std::uint64_t>(c.genus);
  EXPECT_LE(genus, 1u) << "five regions of a torus hold at most its one handle";
}

}  // namespace
}  // namespace isoparam
