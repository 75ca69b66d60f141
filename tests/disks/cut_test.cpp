// Cuts along mesh edges, lattice planes and general planes.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "disks_test_util.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"
#include "isoparam/surface_ops.hpp"

namespace isoparam {
namespace {

IsoSurface sphere_surface(std::int64_t n = 24, double r = 8.0) {
  return extract_isosurface(*synthetic::sphere(n, r), synthetic::sphere_iso);
}

std::size_t vertices_on_plane(const IsoSurface& s, const LatticePlane& p) {
  std::size_t n = 0;
  for (const VertexTag& t : s.tags) {
    if (!t.on_edge() || t.axis() == p.family) continue;
    const std::int32_t c = p.family == 0 ? t.i() : p.family == 1 ? t.j() : t.k();
    n += c == p.index ? 1 : 0;
  }
  return n;
}

TEST(LatticePlaneCut, SphereGivesTwoDisks) {
  const IsoSurface s = sphere_surface();
  for (std::uint8_t family = 0; family < 3; ++family) {
    const LatticePlane plane{family, 11};
    const CutSurface cs = cut_along_lattice_plane(s, plane);
    const Topology t = analyze_topology(cs.surface.mesh);
    ASSERT_EQ(t.components.size(), 2u) << t.summary();
    // The cut curve is one closed polygon: its vertices are duplicated once each.
    EXPECT_EQ(cs.duplicated_vertices, vertices_on_plane(s, plane));
    EXPECT_EQ(cs.cut_edges, vertices_on_plane(s, plane));  // a closed polygon: E = V
    EXPECT_EQ(cs.surface.mesh.num_vertices(), s.mesh.num_vertices() + cs.duplicated_vertices);
    EXPECT_EQ(cs.surface.mesh.num_triangles(), s.mesh.num_triangles());
    EXPECT_GT(cs.cut_length, 2.0 * 3.0 * 7.0);  // about 2 pi r at the plane
    for (std::uint32_t c = 0; c < 2; ++c) {
      const IsoSurface piece = select_component(cs.surface, t, c);
      const Topology pt = analyze_topology(piece.mesh);
      EXPECT_TRUE(pt.is_disk()) << pt.summary();
      testing::expect_network_ok(piece, "hemisphere");
    }
    // Copies keep the position and the tag of what they copy.
    for (std::size_t v = 0; v < cs.surface.mesh.num_vertices(); ++v) {
      const std::uint32_t o = cs.original_vertex[v];
      EXPECT_EQ(cs.surface.tags[v], s.tags[o]);
      EXPECT_EQ(cs.surface.mesh.positions[v], s.mesh.positions[o]);
      if (v < s.mesh.num_vertices()) {
        EXPECT_EQ(o, v);
      }
    }
    // Each piece lies on one side of the plane.
    std::vector<int> side(cs.surface.mesh.num_vertices(), 0);
    const double x0 = s.lattice.world(11, 11, 11)[family];
    for (std::size_t tr = 0; tr < cs.surface.mesh.num_triangles(); ++tr) {
      const std::uint32_t c = t.component_of_vertex[cs.surface.mesh.triangles[tr][0]];
      for (std::uint32_t v : cs.surface.mesh.triangles[tr]) {
        const double x = cs.surface.mesh.positions[v][family];
        if (x == x0) continue;
        const int sd = x > x0 ? 1 : -1;
        EXPECT_TRUE(side[c] == 0 || side[c] == sd);
        side[c] = sd;
      }
    }
  }
}

TEST(LatticePlaneCut, PlaneMissingTheSurfaceChangesNothing) {
  const IsoSurface s = sphere_surface();
  const CutSurface cs = cut_along_lattice_plane(s, LatticePlane{0, 1});
  EXPECT_EQ(cs.cut_edges, 0u);
  EXPECT_EQ(cs.duplicated_vertices, 0u);
  EXPECT_EQ(cs.surface.mesh.triangles, s.mesh.triangles);
  EXPECT_THROW(cut_along_lattice_plane(s, LatticePlane{3, 1}), InvalidInput);
}

TEST(CutAlongEdges, EmptyCutIsTheIdentityAndBadEdgesThrow) {
  const IsoSurface s = sphere_surface(16, 5.0);
  const CutSurface cs = cut_along_edges(s, {});
  EXPECT_EQ(cs.surface.mesh.triangles, s.mesh.triangles);
  EXPECT_EQ(cs.surface.mesh.positions, s.mesh.positions);
  EXPECT_EQ(cs.cut_length, 0.0);
  const Triangle& t = s.mesh.triangles[0];
  // A vertex paired with itself is no edge; nor are two far apart vertices.
  const std::array<std::uint32_t, 2> bad[] = {{t[0], t[0]}};
  EXPECT_THROW(cut_along_edges(s, bad), InvalidInput);
  // One cut edge alone (a slit with two interior ends) duplicates nothing: each end has one
  // wedge (its triangles still joined around it).
  const std::array<std::uint32_t, 2> one[] = {{t[0], t[1]}};
  const CutSurface slit = cut_along_edges(s, one);
  EXPECT_EQ(slit.cut_edges, 0u);
  EXPECT_EQ(slit.duplicated_vertices, 0u);
}

TEST(CutAlongEdges, PathFromBoundaryToBoundaryCutsADiskInTwo) {
  // A hemisphere (disk) cut along a network line of another plane from rim to rim.
  const IsoSurface s = sphere_surface();
  const CutSurface half = cut_along_lattice_plane(s, LatticePlane{2, 11});
  const Topology t = analyze_topology(half.surface.mesh);
  const IsoSurface disk = select_component(half.surface, t, 0);
  const CutSurface quarters = cut_along_lattice_plane(disk, LatticePlane{0, 11});
  const Topology qt = analyze_topology(quarters.surface.mesh);
  ASSERT_EQ(qt.components.size(), 2u);
  for (std::uint32_t c = 0; c < 2; ++c) {
    const IsoSurface q = select_component(quarters.surface, qt, c);
    EXPECT_TRUE(analyze_topology(q.mesh).is_disk());
    testing::expect_network_ok(q, "quarter sphere");
  }
}

TEST(GeneralPlaneCut, SnapsToTheNetworkAndGivesTwoDisks) {
  const IsoSurface s = sphere_surface();
  const Vec3 c = s.lattice.world(11.5, 11.5, 11.5);
  const Vec3 n{1.0, 0.7, 0.3};
  const double d = n[0] * c[0] + n[1] * c[1] + n[2] * c[2];
  const CutSurface cs = cut_along_plane(s, n, d);
  const Topology t = analyze_topology(cs.surface.mesh);
  ASSERT_EQ(t.components.size(), 2u) << t.summary();
  for (std::uint32_t k = 0; k < 2; ++k) {
    const IsoSurface piece = select_component(cs.surface, t, k);
    EXPECT_TRUE(analyze_topology(piece.mesh).is_disk());
    testing::expect_network_ok(piece, "general plane piece");
  }
  // The cut runs along network edges only: both pieces keep a valid 4*-network (checked
  // above), and every cut edge joins two vertices on a common lattice plane.
  EXPECT_GT(cs.cut_edges, 0u);
  for (std::size_t v = s.mesh.num_vertices(); v < cs.surface.mesh.num_vertices(); ++v)
    EXPECT_TRUE(cs.surface.tags[v].on_edge());
}

TEST(GeneralPlaneCut, LatticePlaneAsGeneralPlaneIsTheSameCut) {
  const IsoSurface s = sphere_surface();
  const double x = s.lattice.world(11, 0, 0)[0];
  const CutSurface a = cut_along_plane(s, Vec3{1, 0, 0}, x);
  const CutSurface b = cut_along_lattice_plane(s, LatticePlane{0, 11});
  EXPECT_EQ(a.surface.mesh.triangles, b.surface.mesh.triangles);
  EXPECT_EQ(a.cut_edges, b.cut_edges);
  EXPECT_THROW(cut_along_plane(s, Vec3{0, 0, 0}, 1.0), InvalidInput);
}

TEST(PlaneCutParse, FormsAndErrors) {
  PlaneCut c = parse_plane_cut("x=90");
  EXPECT_TRUE(c.lattice);
  EXPECT_EQ(c.plane.family, 0);
  EXPECT_EQ(c.plane.index, 90);
  EXPECT_EQ(c.describe(), "x = 90");
  c = parse_plane_cut("z = -3");
  EXPECT_EQ(c.plane.family, 2);
  EXPECT_EQ(c.plane.index, -3);
  c = parse_plane_cut("n=1,0.5,-2:10.25");
  EXPECT_FALSE(c.lattice);
  EXPECT_EQ(c.normal, (Vec3{1, 0.5, -2}));
  EXPECT_EQ(c.offset, 10.25);
  for (const char* bad :
       {"", "x", "x=", "x=1.5", "w=3", "n=1,2:3", "n=0,0,0:1", "n=1,2,3", "n=1,2,3:z"})
    EXPECT_THROW(parse_plane_cut(bad), InvalidInput) << bad;
}

}  // namespace
}  // namespace isoparam
