// Choosing components: by index, area rank, seed point, all above a fraction.
#include <gtest/gtest.h>

#include <cmath>

#include "disks_test_util.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"
#include "isoparam/surface_ops.hpp"

namespace isoparam {
namespace {

/// A big sphere (radius 7 at x = 10) with a small sphere cavity inside it (radius 3), and a
/// smaller separate sphere (radius 4 at x = 30): three closed components.
IsoSurface spheres() {
  Lattice lat;
  lat.dims = {42, 22, 22};
  lat.spacing = {0.5, 0.5, 0.5};
  lat.origin = {-1, 2, 3};
  auto f = [](double i, double j, double k) {
    const double a = 7.0 - std::hypot(i - 10, j - 10.5, k - 10.5);
    const double cavity = std::hypot(i - 9, j - 10.5, k - 10.5) - 3.0;
    const double b = 4.0 - std::hypot(i - 30, j - 10.5, k - 10.5);
    return std::max(std::min(a, cavity), b);
  };
  const ProceduralField field(lat, f, "two spheres and a cavity");
  return extract_isosurface(field, 0.0);
}

TEST(Components, SeedInsideNearestAndRank) {
  const IsoSurface s = spheres();
  const Topology t = analyze_topology(s.mesh);
  ASSERT_EQ(t.components.size(), 3u) << t.summary();
  // Components by triangles: 0 big sphere, 1 the small separate one, 2 the cavity.
  const std::uint32_t big = 0, small = 1, cavity = 2;
  ASSERT_GT(t.components[big].area, t.components[small].area);
  ASSERT_GT(t.components[small].area, t.components[cavity].area);
  std::string how;
  EXPECT_EQ(select_by_seed(s, t, {15, 10, 10}, &how), big);  // in the big sphere's wall
  EXPECT_EQ(how, "inside");
  EXPECT_EQ(select_by_seed(s, t, {9, 10, 10}, &how), cavity);  // in the cavity
  EXPECT_EQ(how, "inside");
  EXPECT_EQ(select_by_seed(s, t, {30, 10, 11}, &how), small);
  EXPECT_EQ(how, "inside");
  EXPECT_EQ(select_by_seed(s, t, {41, 0, 0}, &how), small);  // outside all: nearest
  EXPECT_EQ(how, "nearest");
  EXPECT_EQ(component_by_area_rank(t, 0), big);
  EXPECT_EQ(component_by_area_rank(t, 2), cavity);
  EXPECT_THROW(component_by_area_rank(t, 3), InvalidInput);

  ComponentChoice all;
  all.rule = ComponentRule::All;
  all.min_area_fraction = 0.25;
  const auto chosen = choose_components(s, t, all);
  // The cavity has (3/7)^2 = 18% of the big sphere's area, the small sphere 33%.
  EXPECT_EQ(chosen, (std::vector<std::uint32_t>{big, small}));
  ComponentChoice seed = parse_component_choice("seed:30,10,11");
  EXPECT_EQ(choose_components(s, t, seed), (std::vector<std::uint32_t>{small}));
  EXPECT_THROW(choose_components(s, t, parse_component_choice("3")), InvalidInput);
  // Tags go with the selected sub-mesh.
  const IsoSurface sub = select_component(s, t, small);
  ASSERT_EQ(sub.tags.size(), sub.mesh.num_vertices());
  for (const VertexTag& tag : sub.tags) EXPECT_GE(tag.i(), 24);
}

TEST(Components, ParseForms) {
  EXPECT_EQ(parse_component_choice("largest").rule, ComponentRule::Largest);
  EXPECT_EQ(parse_component_choice("all").rule, ComponentRule::All);
  ComponentChoice c = parse_component_choice("7");
  EXPECT_EQ(c.rule, ComponentRule::Index);
  EXPECT_EQ(c.index, 7u);
  c = parse_component_choice("rank:2");
  EXPECT_EQ(c.rule, ComponentRule::Rank);
  EXPECT_EQ(c.index, 2u);
  c = parse_component_choice("seed:90,-3,4");
  EXPECT_EQ(c.rule, ComponentRule::Seed);
  EXPECT_EQ(c.seed, (Index3{90, -3, 4}));
  EXPECT_EQ(c.describe(), "seed 90,-3,4");
  for (const char* bad :
       {"", "-1", "x", "rank:", "rank:a", "seed:1,2", "seed:1,2,3,4", "seed:a,b,c"})
    EXPECT_THROW(parse_component_choice(bad), InvalidInput) << bad;
}

}  // namespace
}  // namespace isoparam
