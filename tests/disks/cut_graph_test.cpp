// Cut graphs: handles and extra boundary loops cut open along the 4*-network.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <chrono>

#include "disks_test_util.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"
#include "isoparam/parameterize.hpp"
#include "isoparam/quality.hpp"
#include "isoparam/surface_ops.hpp"

namespace isoparam {
namespace {

/// The disk is a disk, its network holds, and parameterizing it flips no triangle.
void expect_good_disk(const DiskCut& dc, const IsoSurface& input, const std::string& what) {
  const Topology t = analyze_topology(dc.disk.mesh);
  EXPECT_TRUE(t.is_disk()) << what << ": " << t.summary();
  EXPECT_EQ(t.boundary_loops.size(), 1u);
  EXPECT_EQ(t.euler, 1);
  EXPECT_TRUE(dc.graph.network_only) << what;
  testing::expect_network_ok(dc.disk, what);
  // Copies keep the tag and the position of what they copy; no vertex is new.
  ASSERT_EQ(dc.original_vertex.size(), dc.disk.mesh.num_vertices());
  for (std::size_t v = 0; v < dc.disk.mesh.num_vertices(); ++v) {
    ASSERT_EQ(dc.disk.tags[v], input.tags[dc.original_vertex[v]]);
    ASSERT_EQ(dc.disk.mesh.positions[v], input.mesh.positions[dc.original_vertex[v]]);
  }
  EXPECT_EQ(dc.disk.mesh.num_vertices(), input.mesh.num_vertices() + dc.duplicated_vertices);
  const Parameterization p = parameterize(dc.disk);
  EXPECT_TRUE(p.solve.converged) << what << ": " << p.solve.status;
  const QualityReport q = quality(dc.disk.mesh, p.uv);
  EXPECT_EQ(q.flipped, 0u) << what;
  std::cout << "[ chart    ] " << what << ": " << dc.disk.mesh.num_vertices() << " vertices, cut "
            << dc.cut_edges << " edges (length " << dc.graph.length << "), flipped " << q.flipped
            << ", degenerate " << q.degenerate << "\n";
}

TEST(CutGraph, TorusHasOneHandleAndTwoLoops) {
  const IsoSurface s = extract_isosurface(*synthetic::torus(32, 9.0, 4.0), synthetic::torus_iso);
  const DiskCut dc = cut_to_disk(s);
  EXPECT_EQ(dc.graph.genus, 1u);
  EXPECT_EQ(dc.graph.boundary_loops, 0u);
  // 2 genus arcs through the first base point, one more for each further base point.
  ASSERT_GE(dc.graph.base_points.size(), 1u);
  EXPECT_EQ(dc.graph.arcs.size(), 2u + dc.graph.base_points.size() - 1);
  // The shortest system of loops on this torus: about a meridian (2 pi 4) and a parallel
  // on the inner side (2 pi 5); the cut is far shorter than the surface is large.
  EXPECT_GT(dc.graph.length, 2 * 3.14159 * 3.5);
  EXPECT_LT(dc.graph.length, 2.0 * (2 * 3.14159 * 4.5 + 2 * 3.14159 * 6.0));
  EXPECT_EQ(dc.cut_edges, dc.graph.edges.size());
  // A closed surface cut to a disk by 2g loops: V' = V + (cut vertices' extra copies),
  // boundary = twice the cut.
  const Topology t = analyze_topology(dc.disk.mesh);
  ASSERT_EQ(t.boundary_loops.size(), 1u);
  EXPECT_EQ(t.boundary_loops.front().size(), 2 * dc.graph.edges.size());
  expect_good_disk(dc, s, "torus");
}

TEST(CutGraph, DoubleTorusHasTwoHandles) {
  const IsoSurface s =
      extract_isosurface(*synthetic::double_torus(40), synthetic::double_torus_iso);
  const DiskCut dc = cut_to_disk(s);
  EXPECT_EQ(dc.graph.genus, 2u);
  EXPECT_EQ(dc.graph.arcs.size(), 4u + dc.graph.base_points.size() - 1);
  const Topology t = analyze_topology(dc.disk.mesh);
  EXPECT_EQ(t.boundary_loops.front().size(), 2 * dc.graph.edges.size());
  expect_good_disk(dc, s, "double torus");
}

TEST(CutGraph, ExtraBoundaryLoopsAreJoined) {
  // A sphere cut by two parallel planes: the middle band is an annulus (2 loops, genus 0),
  // opened by one path from loop to loop.
  const IsoSurface s = extract_isosurface(*synthetic::sphere(24, 8.0), synthetic::sphere_iso);
  CutSurface a = cut_along_lattice_plane(s, LatticePlane{2, 8});
  CutSurface b = cut_along_lattice_plane(a.surface, LatticePlane{2, 15});
  const Topology t = analyze_topology(b.surface.mesh);
  ASSERT_EQ(t.components.size(), 3u);
  std::uint32_t band = 3;
  for (std::uint32_t c = 0; c < 3; ++c)
    if (t.components[c].boundary_loops == 2) band = c;
  ASSERT_LT(band, 3u);
  const IsoSurface annulus = select_component(b.surface, t, band);
  const CutGraph g = compute_cut_graph(annulus);
  EXPECT_EQ(g.genus, 0u);
  EXPECT_EQ(g.boundary_loops, 2u);
  ASSERT_EQ(g.arcs.size(), 1u);
  // The path between the planes z = 8 and z = 15 is at least 7 long, and the shortest one
  // runs about straight up.
  EXPECT_GE(g.length, 7.0 - 1e-9);
  EXPECT_LT(g.length, 7.0 * 1.6);
  EXPECT_TRUE(g.base_points.empty());
  const DiskCut dc = cut_to_disk(annulus);
  expect_good_disk(dc, annulus, "annulus");
}

TEST(CutGraph, HandleWithBoundary) {
  // The plane x = 26 cuts a cap off the torus's outer rim: what remains is a torus with one
  // boundary loop (genus 1), opened by two arcs from the boundary (or loops through a base
  // point and one path to the boundary).
  const IsoSurface s = extract_isosurface(*synthetic::torus(32, 9.0, 4.0), synthetic::torus_iso);
  const CutSurface cs = cut_along_lattice_plane(s, LatticePlane{0, 26});  // near the rim
  const Topology t = analyze_topology(cs.surface.mesh);
  ASSERT_EQ(t.components.size(), 2u) << t.summary();
  const IsoSurface big = select_component(cs.surface, t, 0);
  const Topology bt = analyze_topology(big.mesh);
  ASSERT_EQ(bt.components.front().genus, 1);
  ASSERT_EQ(bt.components.front().boundary_loops, 1u);
  const DiskCut dc = cut_to_disk(big);
  EXPECT_EQ(dc.graph.genus, 1u);
  EXPECT_EQ(dc.graph.boundary_loops, 1u);
  expect_good_disk(dc, big, "torus with a boundary loop");
}

TEST(CutGraph, DiskNeedsNoCutAndSphereIsAnError) {
  const IsoSurface s = extract_isosurface(*synthetic::sphere(20, 6.0), synthetic::sphere_iso);
  try {
    (void)compute_cut_graph(s);
    FAIL() << "a sphere has no cut graph";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("genus 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("plane"), std::string::npos) << e.what();
  }
  const IsoSurface disk = extract_isosurface(*synthetic::example1(24), synthetic::example1_iso);
  const CutGraph g = compute_cut_graph(disk);
  EXPECT_TRUE(g.edges.empty());
  const DiskCut dc = cut_to_disk(disk);
  EXPECT_EQ(dc.disk.mesh.triangles, disk.mesh.triangles);
  // Two components at once are refused.
  IsoSurface two = s;
  const IsoSurface other = extract_isosurface(*synthetic::torus(32, 9.0, 4.0), 0.0);
  const auto base = static_cast<std::uint32_t>(two.mesh.num_vertices());
  two.mesh.positions.insert(two.mesh.positions.end(), other.mesh.positions.begin(),
                            other.mesh.positions.end());
  two.tags.insert(two.tags.end(), other.tags.begin(), other.tags.end());
  for (const Triangle& t : other.mesh.triangles)
    two.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  EXPECT_THROW(compute_cut_graph(two), TopologyError);
  CutGraphOptions bad;
  bad.root_candidates = 0;
  EXPECT_THROW(compute_cut_graph(s, bad), InvalidInput);
}

TEST(CutGraph, SameForAnyThreadCount) {
  const IsoSurface s =
      extract_isosurface(*synthetic::double_torus(32), synthetic::double_torus_iso);
  CutGraph one, all;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = compute_cut_graph(s);
  }
  all = compute_cut_graph(s);
  EXPECT_EQ(one.edges, all.edges);
  EXPECT_EQ(one.length, all.length);
  EXPECT_EQ(one.base_points, all.base_points);
}

TEST(CutGraph, SkullToDisk) {
  if (!testing::have_shared("cgal_skull_64.nrrd"))
    GTEST_SKIP() << "cgal_skull_64.nrrd not found in " << ISOPARAM_SHARED_DATA;
  const auto t0 = std::chrono::steady_clock::now();
  const Volume v = read_nrrd(testing::shared_file("cgal_skull_64.nrrd"));
  const IsoSurface all = extract_isosurface(v, 2.9);
  const Topology t = analyze_topology(all.mesh);
  const IsoSurface s = t.components.size() == 1 ? all : select_component(all, t, 0);
  const Topology st = analyze_topology(s.mesh);
  ASSERT_EQ(st.components.front().boundary_loops, 0u);
  // This marching cubes (asymptotic decider) finds genus 2 here; other extractors report
  // up to 5 (the data README's figure), the difference being in ambiguous cells.
  const std::int64_t genus = st.components.front().genus;
  EXPECT_GE(genus, 1) << st.summary();
  const DiskCut dc = cut_to_disk(s);
  EXPECT_EQ(dc.graph.genus, static_cast<std::uint32_t>(genus));
  EXPECT_EQ(dc.graph.arcs.size(),
            2u * static_cast<std::size_t>(genus) + dc.graph.base_points.size() - 1);
  expect_good_disk(dc, s, "skull");
  std::cout << "[ skull    ] " << s.mesh.num_vertices() << " vertices, genus " << genus
            << ", cut length " << dc.graph.length << " mm, " << dc.graph.base_points.size()
            << " base points, " << dc.graph.candidates_tried << " candidates, "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
            << " s\n";
}

}  // namespace
}  // namespace isoparam
