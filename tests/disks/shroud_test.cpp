// Shroud smoothing of binary-mask surfaces: the energy goes down, vertices stay on their
// edges, the topology and the network are unchanged, no self-intersection.
#include "isoparam/shroud.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <chrono>

#include "disks_test_util.hpp"
#include "isoparam/error.hpp"
#include "isoparam/self_intersections.hpp"

namespace isoparam {
namespace {

void check_smoothing(const IsoSurface& before, ShroudEnergy energy, const std::string& what) {
  IsoSurface s = before;
  ShroudOptions o;
  o.energy = energy;
  o.max_iterations = 60;
  o.tolerance = 0;  // run until nothing moves (or 60 iterations)
  const ShroudReport r = smooth_shroud(s, o);
  ASSERT_GE(r.energy_history.size(), 5u);
  ASSERT_LE(r.energy_history.size(), 60u);
  EXPECT_LT(r.energy_final, r.energy_initial) << what;
  double prev = r.energy_initial;
  for (double e : r.energy_history) {
    EXPECT_LE(e, prev * (1.0 + 1e-12)) << what;
    prev = e;
  }
  EXPECT_NEAR(shroud_energy(s, energy), r.energy_final, 1e-9 * r.energy_final);
  // Tags and mesh unchanged, every edge vertex inside [delta, 1 - delta] of its edge.
  EXPECT_EQ(s.tags, before.tags);
  EXPECT_EQ(s.mesh.triangles, before.mesh.triangles);
  std::size_t moved = 0;
  for (std::size_t v = 0; v < s.mesh.num_vertices(); ++v) {
    const VertexTag& t = s.tags[v];
    if (!t.on_edge()) continue;
    const Vec3 a = s.lattice.world(t.i(), t.j(), t.k());
    for (int f = 0; f < 3; ++f) {
      const auto uf = static_cast<std::size_t>(f);
      if (f == t.axis()) {
        const double tt = (s.mesh.positions[v][uf] - a[uf]) / s.lattice.spacing[uf];
        EXPECT_GE(tt, o.edge_clamp - 1e-12);
        EXPECT_LE(tt, 1.0 - o.edge_clamp + 1e-12);
      } else {
        EXPECT_EQ(s.mesh.positions[v][uf], before.mesh.positions[v][uf]);
      }
    }
    moved += s.mesh.positions[v] != before.mesh.positions[v] ? 1 : 0;
  }
  EXPECT_GT(moved, s.mesh.num_vertices() / 2) << what;
  const Topology t0 = analyze_topology(before.mesh), t1 = analyze_topology(s.mesh);
  EXPECT_TRUE(t1.is_manifold());
  EXPECT_EQ(t1.euler, t0.euler);
  EXPECT_EQ(t1.components.size(), t0.components.size());
  testing::expect_network_ok(s, what);
  EXPECT_EQ(count_self_intersections(before.mesh, before.lattice), 0u) << what << " (before)";
  EXPECT_EQ(count_self_intersections(s.mesh, s.lattice), 0u) << what << " (after)";
  std::cout << "[ shroud   ] " << what << ": " << s.mesh.num_vertices() << " vertices, energy "
            << r.energy_initial << " -> " << r.energy_final << ", " << r.colours
            << " colours, max move " << r.max_move << ", " << r.seconds << " s\n";
}

TEST(Shroud, SphereMaskMembraneAndUmbrella) {
  const Volume mask = testing::binary_mask(*synthetic::sphere(32, 11.0), 0.0);
  const IsoSurface s = extract_isosurface(mask, 0.5);
  check_smoothing(s, ShroudEnergy::Membrane, "sphere mask 32^3, membrane");
  check_smoothing(s, ShroudEnergy::Umbrella, "sphere mask 32^3, umbrella");
}

TEST(Shroud, TorusMaskKeepsItsGenus) {
  const Volume mask = testing::binary_mask(*synthetic::torus(32, 9.0, 4.0), 0.0);
  const IsoSurface s = extract_isosurface(mask, 0.5);
  ASSERT_EQ(analyze_topology(s.mesh).components.front().genus, 1);
  check_smoothing(s, ShroudEnergy::Membrane, "torus mask, membrane");
}

TEST(Shroud, BrainMaskCrop) {
  if (!testing::have_shared("mricron_ch2_brainmask_181x217x181.nrrd"))
    GTEST_SKIP() << "brain mask not found in " << ISOPARAM_SHARED_DATA;
  const Volume v = read_nrrd(testing::shared_file("mricron_ch2_brainmask_181x217x181.nrrd"));
  McOptions mc;
  mc.region = Box{{20, 60, 70}, {70, 110, 120}};  // a 50^3 piece of the cortex
  const IsoSurface s = extract_isosurface(v, 0.5, mc);
  ASSERT_GT(s.mesh.num_vertices(), 1000u);
  check_smoothing(s, ShroudEnergy::Membrane, "brain mask crop, membrane");
  check_smoothing(s, ShroudEnergy::Umbrella, "brain mask crop, umbrella");
}

TEST(Shroud, SameForAnyThreadCount) {
  const Volume mask = testing::binary_mask(*synthetic::double_torus(32), 0.0);
  const IsoSurface s = extract_isosurface(mask, 0.5);
  IsoSurface a = s, b = s;
  ShroudOptions o;
  o.energy = ShroudEnergy::Umbrella;
  o.max_iterations = 10;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    smooth_shroud(a, o);
  }
  smooth_shroud(b, o);
  EXPECT_EQ(a.mesh.positions, b.mesh.positions);
}

TEST(Shroud, ConvergesAndChecksItsInput) {
  const Volume mask = testing::binary_mask(*synthetic::sphere(20, 6.0), 0.0);
  IsoSurface s = extract_isosurface(mask, 0.5);
  ShroudOptions o;
  o.max_iterations = 1000;
  o.tolerance = 1e-6;
  const ShroudReport r = smooth_shroud(s, o);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.iterations, 1000);
  o.edge_clamp = 0.6;
  EXPECT_THROW(smooth_shroud(s, o), InvalidInput);
  o.edge_clamp = 0.02;
  IsoSurface bad = s;
  bad.mesh.positions[0][0] += 0.3;
  bad.mesh.positions[0][1] += 0.3;
  bad.mesh.positions[0][2] += 0.3;
  EXPECT_THROW(smooth_shroud(bad, o), InvalidInput);
  bad.tags.pop_back();
  EXPECT_THROW(smooth_shroud(bad, o), InvalidInput);
}

TEST(SelfIntersections, FindsCrossingTriangles) {
  IsoSurface s;
  s.lattice.dims = {4, 4, 4};
  s.mesh.positions = {{1, 1, 1.5},   {2, 1, 1.5},   {1.5, 2, 1.5},     // flat triangle
                      {1.5, 1.4, 1}, {1.5, 1.4, 2}, {1.5, 1.9, 1.7}};  // pierces it
  s.mesh.triangles = {{0, 1, 2}, {3, 4, 5}};
  s.tags.assign(6, VertexTag{});
  EXPECT_EQ(count_self_intersections(s.mesh, s.lattice), 1u);
  s.mesh.positions[3] = {1.5, 1.4, 1.6};  // now above it
  EXPECT_EQ(count_self_intersections(s.mesh, s.lattice), 0u);
  // Sharing a vertex is not an intersection; folding onto the neighbour is.
  s.mesh.positions = {{1, 1, 1.5}, {2, 1, 1.5}, {1.5, 2, 1.5}, {1.5, 0.2, 1.5}};
  s.mesh.triangles = {{0, 1, 2}, {1, 0, 3}};
  s.tags.assign(4, VertexTag{});
  EXPECT_EQ(count_self_intersections(s.mesh, s.lattice), 0u);
  s.mesh.positions[3] = {1.5, 1.8, 1.5};  // the second triangle folded onto the first
  EXPECT_EQ(count_self_intersections(s.mesh, s.lattice), 1u);
}

}  // namespace
}  // namespace isoparam
