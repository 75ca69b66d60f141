#include "isoparam/topology.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "isoparam/error.hpp"

namespace isoparam {
namespace {

using Loop = std::vector<std::uint32_t>;

TriMesh make(std::vector<Vec3> p, std::vector<Triangle> t) {
  TriMesh m;
  m.positions.assign(p.begin(), p.end());
  m.triangles.assign(t.begin(), t.end());
  return m;
}

// Vertices on a unit-ish grid just for positions; topology tests mostly ignore them.
std::vector<Vec3> points(std::size_t n) {
  std::vector<Vec3> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = {double(i), double(i * i % 7), double(i % 3)};
  return p;
}

// nu x nv quads of a torus (both directions periodic), two triangles each.
TriMesh torus_grid(std::uint32_t nu, std::uint32_t nv, double R = 3.0, double r = 1.0) {
  TriMesh m;
  for (std::uint32_t j = 0; j < nv; ++j)
    for (std::uint32_t i = 0; i < nu; ++i) {
      const double a = 2 * std::numbers::pi * i / nu, b = 2 * std::numbers::pi * j / nv;
      m.positions.push_back({(R + r * std::cos(b)) * std::cos(a),
                             (R + r * std::cos(b)) * std::sin(a), r * std::sin(b)});
    }
  auto id = [&](std::uint32_t i, std::uint32_t j) { return (j % nv) * nu + (i % nu); };
  for (std::uint32_t j = 0; j < nv; ++j)
    for (std::uint32_t i = 0; i < nu; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

// An annulus in the plane z = 0: m segments around, `rings` rings of quads, facing +z.
TriMesh annulus(std::uint32_t m, std::uint32_t rings) {
  TriMesh mesh;
  for (std::uint32_t r = 0; r <= rings; ++r)
    for (std::uint32_t i = 0; i < m; ++i) {
      const double a = 2 * std::numbers::pi * i / m, rad = 1.0 + r;
      mesh.positions.push_back({rad * std::cos(a), rad * std::sin(a), 0.0});
    }
  auto id = [&](std::uint32_t i, std::uint32_t r) { return r * m + i % m; };
  for (std::uint32_t r = 0; r < rings; ++r)
    for (std::uint32_t i = 0; i < m; ++i) {
      // Counter-clockwise seen from +z: inner i -> outer i -> outer i+1.
      mesh.triangles.push_back({id(i, r), id(i, r + 1), id(i + 1, r + 1)});
      mesh.triangles.push_back({id(i, r), id(i + 1, r + 1), id(i + 1, r)});
    }
  return mesh;
}

TEST(Topology, SingleTriangle) {
  const TriMesh m = make({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}});
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.vertices, 3u);
  EXPECT_EQ(t.edges, 3u);
  EXPECT_EQ(t.triangles, 1u);
  EXPECT_EQ(t.boundary_edges, 3u);
  EXPECT_EQ(t.euler, 1);
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_EQ(t.components[0].genus, 0);
  EXPECT_EQ(t.components[0].boundary_loops, 1u);
  EXPECT_DOUBLE_EQ(t.components[0].area, 0.5);
  EXPECT_EQ(t.components[0].bbox_min, (Vec3{0, 0, 0}));
  EXPECT_EQ(t.components[0].bbox_max, (Vec3{1, 1, 0}));
  ASSERT_EQ(t.boundary_loops.size(), 1u);
  EXPECT_EQ(t.boundary_loops[0], (Loop{0, 1, 2}));
  EXPECT_TRUE(t.is_disk());
  EXPECT_TRUE(t.is_manifold());
  EXPECT_TRUE(t.is_oriented());
  EXPECT_FALSE(t.is_closed());
  EXPECT_EQ(t.summary(),
            "3 vertices, 1 triangle: 1 component, 1 boundary loop, euler 1 (largest: 1 triangle, "
            "genus 0, 1 loop)");
}

TEST(Topology, LoopStartsAtSmallestVertexAndFollowsTriangles) {
  // Same triangle, listed so that the halfedges run 2 -> 0 -> 1.
  const TriMesh m = make(points(3), {{2, 0, 1}});
  const Topology t = analyze_topology(m);
  ASSERT_EQ(t.boundary_loops.size(), 1u);
  EXPECT_EQ(t.boundary_loops[0], (Loop{0, 1, 2}));
  const TriMesh flipped = make(points(3), {{0, 2, 1}});
  EXPECT_EQ(analyze_topology(flipped).boundary_loops[0], (Loop{0, 2, 1}));
}

TEST(Topology, QuadStrip) {
  // Two rows of 5 vertices (0..4 bottom, 5..9 top), 4 quads, 8 triangles.
  std::vector<Vec3> p;
  for (int r = 0; r < 2; ++r)
    for (int i = 0; i < 5; ++i) p.push_back({double(i), double(r), 0.0});
  std::vector<Triangle> tris;
  for (std::uint32_t i = 0; i < 4; ++i) {
    tris.push_back({i, i + 1, i + 6});
    tris.push_back({i, i + 6, i + 5});
  }
  const Topology t = analyze_topology(make(p, tris));
  EXPECT_EQ(t.vertices, 10u);
  EXPECT_EQ(t.edges, 17u);
  EXPECT_EQ(t.boundary_edges, 10u);
  EXPECT_EQ(t.euler, 1);
  EXPECT_TRUE(t.is_disk());
  ASSERT_EQ(t.boundary_loops.size(), 1u);
  EXPECT_EQ(t.boundary_loops[0], (Loop{0, 1, 2, 3, 4, 9, 8, 7, 6, 5}));
  EXPECT_DOUBLE_EQ(t.components[0].area, 4.0);
}

TEST(Topology, Tetrahedron) {
  const TriMesh m = make({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}},
                         {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}});
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.vertices, 4u);
  EXPECT_EQ(t.edges, 6u);
  EXPECT_EQ(t.triangles, 4u);
  EXPECT_EQ(t.euler, 2);
  EXPECT_TRUE(t.is_closed());
  EXPECT_TRUE(t.is_manifold());
  EXPECT_TRUE(t.is_oriented());
  EXPECT_FALSE(t.is_disk());
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_EQ(t.components[0].genus, 0);
  EXPECT_TRUE(t.boundary_loops.empty());
  EXPECT_NEAR(t.components[0].area, 1.5 + std::sqrt(3.0) / 2, 1e-15);
}

TEST(Topology, Octahedron) {
  const TriMesh m = make(
      {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}},
      {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}});
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.vertices, 6u);
  EXPECT_EQ(t.edges, 12u);
  EXPECT_EQ(t.triangles, 8u);
  EXPECT_EQ(t.euler, 2);
  EXPECT_EQ(t.misoriented_edges, 0u);
  EXPECT_TRUE(t.is_closed());
  EXPECT_EQ(t.components[0].genus, 0);
  EXPECT_NEAR(t.components[0].area, 8 * std::sqrt(3.0) / 2, 1e-14);
}

TEST(Topology, CubeSurface) {
  std::vector<Vec3> p;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) p.push_back({double(i), double(j), double(k)});
  auto v = [](int i, int j, int k) { return std::uint32_t(i + 2 * j + 4 * k); };
  std::vector<Triangle> t;
  auto quad = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) {
    t.push_back({a, b, c});
    t.push_back({a, c, d});
  };
  quad(v(0, 0, 0), v(0, 1, 0), v(1, 1, 0), v(1, 0, 0));  // z = 0, normal -z
  quad(v(0, 0, 1), v(1, 0, 1), v(1, 1, 1), v(0, 1, 1));  // z = 1, +z
  quad(v(0, 0, 0), v(1, 0, 0), v(1, 0, 1), v(0, 0, 1));  // y = 0, -y
  quad(v(0, 1, 0), v(0, 1, 1), v(1, 1, 1), v(1, 1, 0));  // y = 1, +y
  quad(v(0, 0, 0), v(0, 0, 1), v(0, 1, 1), v(0, 1, 0));  // x = 0, -x
  quad(v(1, 0, 0), v(1, 1, 0), v(1, 1, 1), v(1, 0, 1));  // x = 1, +x
  const Topology top = analyze_topology(make(p, t));
  EXPECT_EQ(top.vertices, 8u);
  EXPECT_EQ(top.edges, 18u);
  EXPECT_EQ(top.triangles, 12u);
  EXPECT_EQ(top.euler, 2);
  EXPECT_TRUE(top.is_closed());
  EXPECT_TRUE(top.is_oriented());
  EXPECT_TRUE(top.is_manifold());
  EXPECT_DOUBLE_EQ(top.components[0].area, 6.0);
  EXPECT_EQ(top.components[0].bbox_max, (Vec3{1, 1, 1}));
}

TEST(Topology, TorusGrid) {
  const Topology t = analyze_topology(torus_grid(6, 4));
  EXPECT_EQ(t.vertices, 24u);
  EXPECT_EQ(t.edges, 72u);
  EXPECT_EQ(t.triangles, 48u);
  EXPECT_EQ(t.euler, 0);
  EXPECT_TRUE(t.is_closed());
  EXPECT_TRUE(t.is_manifold());
  EXPECT_TRUE(t.is_oriented());
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_EQ(t.components[0].genus, 1);
  EXPECT_EQ(t.summary(),
            "24 vertices, 48 triangles: 1 component, 0 boundary loops, euler 0 (largest: 48 "
            "triangles, genus 1, 0 loops)");
}

TEST(Topology, AnnulusHasTwoOrientedLoops) {
  const std::uint32_t m = 8;
  const Topology t = analyze_topology(annulus(m, 2));
  EXPECT_EQ(t.vertices, 3 * m);
  EXPECT_EQ(t.edges, 7 * m);
  EXPECT_EQ(t.triangles, 4 * m);
  EXPECT_EQ(t.euler, 0);
  EXPECT_EQ(t.boundary_edges, 2 * m);
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_EQ(t.components[0].boundary_loops, 2u);
  EXPECT_EQ(t.components[0].genus, 0);
  EXPECT_FALSE(t.is_disk());
  ASSERT_EQ(t.boundary_loops.size(), 2u);
  // Inner ring (0..7) runs clockwise seen from +z (surface on the left), outer ring
  // (16..23) counter-clockwise.
  EXPECT_EQ(t.boundary_loops[0], (Loop{0, 7, 6, 5, 4, 3, 2, 1}));
  EXPECT_EQ(t.boundary_loops[1], (Loop{16, 17, 18, 19, 20, 21, 22, 23}));
}

TEST(Topology, TwoComponentsSortedByTriangles) {
  // A triangle on vertices 0..2 and a tetrahedron on 3..6: the tetrahedron is larger.
  const TriMesh m = make(points(7), {{0, 1, 2}, {3, 5, 4}, {3, 4, 6}, {3, 6, 5}, {4, 5, 6}});
  const Topology t = analyze_topology(m);
  ASSERT_EQ(t.components.size(), 2u);
  EXPECT_EQ(t.components[0].triangles, 4u);
  EXPECT_EQ(t.components[0].euler, 2);
  EXPECT_EQ(t.components[0].vertices, 4u);
  EXPECT_EQ(t.components[0].edges, 6u);
  EXPECT_EQ(t.components[0].first_vertex, 3u);
  EXPECT_EQ(t.components[1].triangles, 1u);
  EXPECT_EQ(t.components[1].euler, 1);
  EXPECT_EQ(t.components[1].boundary_loops, 1u);
  EXPECT_EQ(t.component_of_vertex, (std::vector<std::uint32_t>{1, 1, 1, 0, 0, 0, 0}));
  EXPECT_EQ(t.euler, 3);
  EXPECT_FALSE(t.is_disk());
  EXPECT_EQ(t.summary(),
            "7 vertices, 5 triangles: 2 components, 1 boundary loop, euler 3 (largest: 4 "
            "triangles, genus 0, 0 loops)");

  // Equal sizes: the component with the smaller vertex comes first.
  const TriMesh ties = make(points(6), {{3, 4, 5}, {0, 2, 1}});
  const Topology tt = analyze_topology(ties);
  ASSERT_EQ(tt.components.size(), 2u);
  EXPECT_EQ(tt.components[0].first_vertex, 0u);
  EXPECT_EQ(tt.components[1].first_vertex, 3u);
  ASSERT_EQ(tt.boundary_loops.size(), 2u);
  EXPECT_EQ(tt.boundary_loops[0], (Loop{0, 2, 1}));
  EXPECT_EQ(tt.boundary_loops[1], (Loop{3, 4, 5}));
}

TEST(Topology, BowtieVertex) {
  const TriMesh m = make(points(5), {{0, 1, 2}, {0, 3, 4}});
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.nonmanifold_vertices, 1u);
  EXPECT_EQ(t.nonmanifold_edges, 0u);
  EXPECT_EQ(t.edges, 6u);
  EXPECT_EQ(t.euler, 1);
  EXPECT_FALSE(t.is_manifold());
  EXPECT_FALSE(t.is_disk());
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_FALSE(t.components[0].manifold);
  // Each fan's boundary closes in its own fan.
  ASSERT_EQ(t.boundary_loops.size(), 2u);
  EXPECT_EQ(t.boundary_loops[0], (Loop{0, 1, 2}));
  EXPECT_EQ(t.boundary_loops[1], (Loop{0, 3, 4}));
  EXPECT_NE(t.summary().find("1 non-manifold vertex"), std::string::npos);

  // Through the pinch, the walk stays in the fan it arrived in: two squares (each two
  // triangles) meeting at vertex 2, which is not the smallest of either loop.
  // At vertex 2 the other fan's outgoing edge 2 -> 3 comes first in edge order.
  const TriMesh m2 = make(points(7), {{0, 1, 2}, {0, 2, 6}, {2, 3, 4}, {2, 4, 5}});
  const Topology t2 = analyze_topology(m2);
  EXPECT_EQ(t2.nonmanifold_vertices, 1u);
  ASSERT_EQ(t2.boundary_loops.size(), 2u);
  EXPECT_EQ(t2.boundary_loops[0], (Loop{0, 1, 2, 6}));
  EXPECT_EQ(t2.boundary_loops[1], (Loop{2, 3, 4, 5}));
}

TEST(Topology, EdgeWithThreeTriangles) {
  const TriMesh m = make(points(5), {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.nonmanifold_edges, 1u);
  EXPECT_EQ(t.nonmanifold_vertices, 2u);  // both ends of the edge
  EXPECT_EQ(t.misoriented_edges, 0u);     // not counted on non-manifold edges
  EXPECT_EQ(t.edges, 7u);
  EXPECT_EQ(t.boundary_edges, 6u);
  EXPECT_EQ(t.euler, 1);
  EXPECT_FALSE(t.is_manifold());
  const EdgeList e = build_edges(m);
  ASSERT_EQ(e.edges.size(), 7u);
  EXPECT_EQ(e.edges[0], (std::array<std::uint32_t, 2>{0, 1}));
  EXPECT_EQ(e.face_count[0], 3u);
  // The six boundary edges are covered by one loop and one open chain.
  ASSERT_EQ(t.boundary_loops.size(), 2u);
  EXPECT_EQ(t.boundary_loops[0], (Loop{0, 3, 1, 2}));
  EXPECT_EQ(t.boundary_loops[1], (Loop{0, 4, 1}));
}

TEST(Topology, FlippedTriangleIsMisoriented) {
  // A square split along 0-2; the second triangle flipped.
  const TriMesh m = make({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 3, 2}});
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.misoriented_edges, 1u);
  EXPECT_TRUE(t.is_manifold());
  EXPECT_FALSE(t.is_oriented());
  EXPECT_FALSE(t.is_disk());
  EXPECT_EQ(t.euler, 1);
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_FALSE(t.components[0].oriented);
  ASSERT_EQ(t.boundary_loops.size(), 1u);
  EXPECT_EQ(t.boundary_loops[0], (Loop{0, 1, 2, 3}));
  EXPECT_NE(t.summary().find("1 misoriented edge"), std::string::npos);
  // Consistent orientation: no misoriented edge.
  const TriMesh ok = make({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 2, 3}});
  EXPECT_TRUE(analyze_topology(ok).is_disk());
}

TEST(Topology, IsolatedVertex) {
  const TriMesh m = make(points(4), {{0, 1, 2}});
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.isolated_vertices, 1u);
  EXPECT_EQ(t.vertices, 4u);
  EXPECT_EQ(t.euler, 2);
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_EQ(t.components[0].vertices, 3u);
  EXPECT_EQ(t.components[0].euler, 1);
  EXPECT_EQ(t.component_of_vertex[3], kNoComponent);
  EXPECT_FALSE(t.is_disk());
  EXPECT_TRUE(t.is_manifold());
}

TEST(Topology, DegenerateTriangleIsLeftOut) {
  const TriMesh m = make(points(4), {{0, 1, 2}, {1, 3, 3}});
  const Topology t = analyze_topology(m);
  EXPECT_EQ(t.degenerate_triangles, 1u);
  EXPECT_EQ(t.triangles, 2u);
  EXPECT_EQ(t.edges, 3u);
  EXPECT_EQ(t.isolated_vertices, 1u);  // vertex 3 is only in the degenerate triangle
  EXPECT_EQ(t.euler, 4 - 3 + 1);
  EXPECT_FALSE(t.is_manifold());
  EXPECT_EQ(build_edges(m).edges.size(), 3u);
}

TEST(Topology, RejectsOutOfRangeIndex) {
  const TriMesh m = make(points(3), {{0, 1, 2}, {0, 1, 3}});
  try {
    analyze_topology(m);
    FAIL() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("triangle 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(build_edges(m), InvalidInput);
}

TEST(Topology, EmptyMesh) {
  const Topology t = analyze_topology(TriMesh{});
  EXPECT_EQ(t.vertices, 0u);
  EXPECT_TRUE(t.components.empty());
  EXPECT_FALSE(t.is_disk());
  EXPECT_EQ(t.summary(), "0 vertices, 0 triangles: 0 components, 0 boundary loops, euler 0");
}

TEST(Topology, BuildEdgesSortedWithCounts) {
  const TriMesh m = make(points(4), {{0, 1, 2}, {0, 2, 3}});
  const EdgeList e = build_edges(m);
  const std::vector<std::array<std::uint32_t, 2>> want{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {2, 3}};
  EXPECT_EQ(e.edges, want);
  EXPECT_EQ(e.face_count, (std::vector<std::uint32_t>{1, 2, 1, 1, 1}));
}

TEST(Topology, ExtractComponent) {
  const TriMesh m = make(points(7), {{0, 1, 2}, {3, 5, 4}, {3, 4, 6}, {3, 6, 5}, {4, 5, 6}});
  const Topology t = analyze_topology(m);
  std::vector<std::uint32_t> old;
  const TriMesh tet = extract_component(m, t, 0, &old);
  EXPECT_EQ(old, (std::vector<std::uint32_t>{3, 4, 5, 6}));
  ASSERT_EQ(tet.num_triangles(), 4u);
  EXPECT_EQ(tet.triangles[0], (Triangle{0, 2, 1}));
  EXPECT_EQ(tet.positions[0], m.positions[3]);
  const Topology tt = analyze_topology(tet);
  EXPECT_EQ(tt.euler, 2);
  EXPECT_TRUE(tt.is_closed());
  const TriMesh tri = extract_component(m, t, 1);
  EXPECT_TRUE(analyze_topology(tri).is_disk());
  EXPECT_THROW(extract_component(m, t, 2, nullptr), InvalidInput);
  EXPECT_THROW(extract_component(make(points(3), {{0, 1, 2}}), t, 0, nullptr), InvalidInput);
}

TEST(Topology, GenusOfComponentsAndLargeLoops) {
  // A torus (genus 1) and an annulus (2 loops) in one mesh.
  TriMesh a = torus_grid(10, 6);
  const TriMesh b = annulus(12, 3);
  const auto off = static_cast<std::uint32_t>(a.positions.size());
  a.positions.insert(a.positions.end(), b.positions.begin(), b.positions.end());
  for (Triangle tri : b.triangles)
    a.triangles.push_back({tri[0] + off, tri[1] + off, tri[2] + off});
  const Topology t = analyze_topology(a);
  ASSERT_EQ(t.components.size(), 2u);
  EXPECT_EQ(t.components[0].triangles, 120u);
  EXPECT_EQ(t.components[0].genus, 1);
  EXPECT_EQ(t.components[1].triangles, 72u);
  EXPECT_EQ(t.components[1].genus, 0);
  EXPECT_EQ(t.components[1].boundary_loops, 2u);
  ASSERT_EQ(t.boundary_loops.size(), 2u);
  EXPECT_EQ(t.boundary_loops[0].front(), off);
  EXPECT_EQ(t.boundary_loops[0].size(), 12u);
  EXPECT_EQ(t.boundary_loops[1].front(), off + 36);
}

// Several million triangles: report the time (not asserted) and check the invariants.
// Many components whose vertex ids are shuffled, so that every block of triangles and of
// vertices meets many of them: the components (numbers, smallest vertices, sizes, areas)
// and boundary loops are the same under 1, 2 and 4 threads.
TEST(Topology, ShuffledComponentsSameForAnyThreadCount) {
  const std::uint32_t pieces = 300;
  const TriMesh one_piece = annulus(40, 6);
  TriMesh m;
  for (std::uint32_t p = 0; p < pieces; ++p) {
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    for (Vec3 q : one_piece.positions) {
      q[2] += 10.0 * p;
      m.positions.push_back(q);
    }
    // Every third piece keeps only its first half of triangles (other areas and loops).
    const std::size_t nt = p % 3 == 0 ? one_piece.triangles.size() / 2 : one_piece.triangles.size();
    for (std::size_t t = 0; t < nt; ++t) {
      const Triangle& tri = one_piece.triangles[t];
      m.triangles.push_back({tri[0] + base, tri[1] + base, tri[2] + base});
    }
  }
  // A fixed permutation of the vertex ids (a linear congruential shuffle).
  const auto nv = static_cast<std::uint32_t>(m.positions.size());
  std::vector<std::uint32_t> perm(nv);
  for (std::uint32_t i = 0; i < nv; ++i) perm[i] = i;
  std::uint64_t x = 12345;
  for (std::uint32_t i = nv - 1; i > 0; --i) {
    x = x * 6364136223846793005ull + 1442695040888963407ull;
    std::swap(perm[i], perm[static_cast<std::uint32_t>((x >> 33) % (i + 1))]);
  }
  TriMesh shuffled;
  shuffled.positions.resize(nv);
  for (std::uint32_t i = 0; i < nv; ++i) shuffled.positions[perm[i]] = m.positions[i];
  for (const Triangle& t : m.triangles) shuffled.triangles.push_back({perm[t[0]], perm[t[1]], perm[t[2]]});

  Topology serial;
  tbb::task_arena(1).execute([&] { serial = analyze_topology(shuffled); });
  ASSERT_EQ(serial.components.size(), pieces);
  for (const int threads : {2, 4}) {
    Topology t;
    tbb::task_arena(threads).execute([&] { t = analyze_topology(shuffled); });
    EXPECT_EQ(t.component_of_vertex, serial.component_of_vertex) << threads;
    EXPECT_EQ(t.boundary_loops, serial.boundary_loops) << threads;
    ASSERT_EQ(t.components.size(), serial.components.size());
    for (std::size_t c = 0; c < t.components.size(); ++c) {
      EXPECT_EQ(t.components[c].first_vertex, serial.components[c].first_vertex);
      EXPECT_EQ(t.components[c].vertices, serial.components[c].vertices);
      EXPECT_EQ(t.components[c].triangles, serial.components[c].triangles);
      EXPECT_EQ(t.components[c].edges, serial.components[c].edges);
      EXPECT_EQ(t.components[c].boundary_loops, serial.components[c].boundary_loops);
      EXPECT_EQ(t.components[c].area, serial.components[c].area);
    }
  }
  // Each component's smallest vertex is its first vertex (vertices of no triangle aside).
  for (std::uint32_t v = 0; v < nv; ++v) {
    const std::uint32_t c = serial.component_of_vertex[v];
    if (c == kNoComponent) continue;
    ASSERT_LT(c, serial.components.size());
    EXPECT_LE(serial.components[c].first_vertex, v);
    EXPECT_EQ(serial.component_of_vertex[serial.components[c].first_vertex], c);
  }
}

TEST(Topology, LargeTorusTimingAndThreadIndependence) {
  const TriMesh m = torus_grid(1000, 1000);  // 1M vertices, 2M triangles
  const auto t0 = std::chrono::steady_clock::now();
  const Topology t = analyze_topology(m);
  const auto t1 = std::chrono::steady_clock::now();
  std::printf("analyze_topology: %zu triangles in %.1f ms\n", m.num_triangles(),
              std::chrono::duration<double, std::milli>(t1 - t0).count());
  EXPECT_EQ(t.euler, 0);
  EXPECT_EQ(t.edges, 3000000u);
  ASSERT_EQ(t.components.size(), 1u);
  EXPECT_EQ(t.components[0].genus, 1);
  EXPECT_TRUE(t.is_manifold());
  EXPECT_TRUE(t.is_oriented());

  // A disk with a long boundary, under one thread and under all: identical.
  // An annulus cut open along one radial strip of quads: a disk (a "C").
  const std::uint32_t m_around = 1500, rings = 150;
  const TriMesh ring = annulus(m_around, rings);
  TriMesh disk;
  disk.positions = ring.positions;
  for (std::size_t q = 0; q < ring.triangles.size(); ++q)
    if ((q / 2) % m_around != m_around - 1) disk.triangles.push_back(ring.triangles[q]);
  Topology one;
  tbb::task_arena(1).execute([&] { one = analyze_topology(disk); });
  const Topology all = analyze_topology(disk);
  EXPECT_TRUE(all.is_disk()) << all.summary();
  EXPECT_EQ(one.boundary_loops, all.boundary_loops);
  EXPECT_EQ(one.component_of_vertex, all.component_of_vertex);
  EXPECT_EQ(one.components[0].area, all.components[0].area);
  EXPECT_EQ(all.boundary_loops[0].size(), 2u * (m_around - 1) + 2u * rings);
}

}  // namespace
}  // namespace isoparam
