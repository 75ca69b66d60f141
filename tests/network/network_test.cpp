// The 4*-network builder and Theorem 2 (valence 4 at interior edge vertices, each edge
// vertex on exactly two planes, network edges exactly the mesh edges in a lattice plane),
// on hand-made meshes, every synthetic field, and real volumes.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <filesystem>
#include <set>

#include "isoparam/error.hpp"
#include "isoparam/network.hpp"
#include "isoparam/topology.hpp"
#include "solve/test_surfaces.hpp"

namespace isoparam {
namespace {

using testing::plane_surface;

/// Independent check of the CSR lines against the per-vertex arrays.
void expect_consistent(const FourStarNetwork& net, const IsoSurface& s) {
  ASSERT_EQ(net.line_offsets.size(), net.num_lines() + 1);
  ASSERT_EQ(net.line_offsets.back(), net.line_vertices.size());
  std::vector<int> seen(s.mesh.num_vertices(), 0);
  for (std::size_t l = 0; l < net.num_lines(); ++l) {
    const std::uint32_t n = net.line_size(l);
    EXPECT_EQ(net.line_colour[l], static_cast<std::uint8_t>(net.line_plane[l] & 1));
    if (l > 0) {  // sorted by (family, plane)
      const bool order = net.line_family[l - 1] < net.line_family[l] ||
                         (net.line_family[l - 1] == net.line_family[l] &&
                          net.line_plane[l - 1] <= net.line_plane[l]);
      EXPECT_TRUE(order) << "line " << l;
    }
    for (std::uint32_t p = 0; p < n; ++p) {
      const std::uint32_t v = net.line_begin(l)[p];
      ++seen[v];
      const auto planes = vertex_planes(s.tags[v]);
      const int slot = planes[0].family == net.line_family[l] ? 0 : 1;
      EXPECT_EQ(planes[slot].family, net.line_family[l]);
      EXPECT_EQ(planes[slot].index, net.line_plane[l]);
      EXPECT_EQ(net.line_of[v][slot], l);
      EXPECT_EQ(net.pos_in_line[v][slot], p);
      const std::uint32_t next = p + 1 < n ? net.line_begin(l)[p + 1]
                                 : net.line_closed[l] ? net.line_begin(l)[0]
                                                      : kNoVertex;
      EXPECT_EQ(net.neighbour[v][2 * slot + 1], next);
    }
  }
  // Each edge vertex on exactly two lines, cell vertices on none.
  for (std::uint32_t v = 0; v < s.mesh.num_vertices(); ++v)
    EXPECT_EQ(seen[v], s.tags[v].on_edge() ? 2 : 0) << "vertex " << v;
}

/// check_network given the mesh's boundary loops (from its topology).
NetworkReport check_with_topology(const FourStarNetwork& net, const IsoSurface& s) {
  const Topology t = analyze_topology(s.mesh);
  std::vector<std::uint32_t> boundary;
  for (const auto& loop : t.boundary_loops) boundary.insert(boundary.end(), loop.begin(), loop.end());
  return check_network(net, s, boundary);
}

/// On a network from build_network, check_network finds what validate_network finds.
void expect_check_agrees(const FourStarNetwork& net, const IsoSurface& s) {
  const NetworkReport full = validate_network(net, s), fast = check_with_topology(net, s);
  EXPECT_EQ(fast.ok(), full.ok()) << fast.summary() << " / " << full.summary();
  EXPECT_EQ(fast.summary(), full.summary());
}

TEST(Network, PlaneCutHasTheNetworkWeCanWriteDown) {
  const int nx = 7, ny = 5;
  const IsoSurface s = plane_surface(nx, ny);
  const FourStarNetwork net = build_network(s);
  const NetworkReport rep = validate_network(net, s);
  EXPECT_TRUE(rep.ok()) << rep.summary();
  EXPECT_EQ(rep.lines, static_cast<std::uint64_t>(nx + ny));
  EXPECT_EQ(rep.open_lines, rep.lines);
  EXPECT_EQ(rep.interior_edge_vertices, static_cast<std::uint64_t>((nx - 2) * (ny - 2)));
  EXPECT_EQ(rep.boundary_vertices, static_cast<std::uint64_t>(2 * (nx + ny) - 4));
  EXPECT_EQ(net.network_edges, static_cast<std::uint64_t>(nx * (ny - 1) + ny * (nx - 1)));
  EXPECT_EQ(net.boundary_edges, static_cast<std::uint64_t>(2 * (nx - 1) + 2 * (ny - 1)));
  expect_consistent(net, s);
  // Lines 0..nx-1 are the planes x = i (ny vertices, j increasing), then y = j.
  for (int i = 0; i < nx; ++i) {
    EXPECT_EQ(net.line_family[static_cast<std::size_t>(i)], 0);
    EXPECT_EQ(net.line_plane[static_cast<std::size_t>(i)], i);
    ASSERT_EQ(net.line_size(static_cast<std::size_t>(i)), static_cast<std::uint32_t>(ny));
    for (int j = 0; j < ny; ++j)
      EXPECT_EQ(net.line_begin(static_cast<std::size_t>(i))[j], static_cast<std::uint32_t>(i + nx * j));
  }
  for (int j = 0; j < ny; ++j) {
    const auto l = static_cast<std::size_t>(nx + j);
    EXPECT_EQ(net.line_family[l], 1);
    EXPECT_EQ(net.line_plane[l], j);
    EXPECT_EQ(net.line_colour[l], j & 1);
    EXPECT_EQ(net.line_size(l), static_cast<std::uint32_t>(nx));
  }
  // An interior vertex: valence 4 with the lattice neighbours.
  const std::uint32_t v = 2 + nx * 2;
  EXPECT_FALSE(net.on_boundary[v]);
  EXPECT_EQ(net.neighbour[v], (std::array<std::uint32_t, 4>{v - nx, v + nx, v - 1, v + 1}));
}

TEST(Network, DetectsBrokenInputs) {
  // Tags that do not match the mesh.
  IsoSurface s = plane_surface(5, 5);
  s.tags.pop_back();
  EXPECT_THROW(build_network(s), InvalidInput);
  // A third neighbour in one plane: the edge (1,1)-(3,1) lies in y = 1.
  s = plane_surface(5, 5);
  s.mesh.triangles.push_back({6, 8, 12});
  try {
    build_network(s);
    FAIL() << "accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("more than two network neighbours"), std::string::npos)
        << e.what();
  }
  // A vertex whose position is off its tag's planes, and a wrong tag: the validator sees both.
  // check_network (the per-vertex checks, boundary from the topology) sees each of them too.
  s = plane_surface(5, 5);
  s.mesh.positions[12][0] += 0.25;
  NetworkReport rep = validate_network(build_network(s), s);
  EXPECT_FALSE(rep.ok());
  EXPECT_EQ(rep.off_plane, 1u) << rep.summary();
  EXPECT_EQ(check_with_topology(build_network(s), s).off_plane, 1u);
  s = plane_surface(5, 5);
  s.tags[12] = VertexTag{2, 2, 2, VertexKind::XEdge};  // claims planes y = 2, z = 2
  EXPECT_FALSE(validate_network(build_network(s), s).ok());
  EXPECT_FALSE(check_with_topology(build_network(s), s).ok());
  // A hole (two triangles removed): the rim of the hole becomes boundary, Theorem 2 holds.
  s = plane_surface(6, 6);
  s.mesh.triangles.erase(s.mesh.triangles.begin() + 2 * (2 + 5 * 2), s.mesh.triangles.begin() + 2 * (2 + 5 * 2) + 2);
  rep = validate_network(build_network(s), s);
  EXPECT_TRUE(rep.ok()) << rep.summary();
  EXPECT_EQ(rep.interior_edge_vertices, 16u - 4u);
  expect_check_agrees(build_network(s), s);
  // A network whose interior vertex lost a neighbour: the validator reports its valence.
  s = plane_surface(5, 5);
  FourStarNetwork net = build_network(s);
  net.neighbour[12][0] = kNoVertex;
  rep = validate_network(net, s);
  EXPECT_EQ(rep.bad_valence, 1u) << rep.summary();
  EXPECT_EQ(check_with_topology(net, s).bad_valence, 1u);
  // The boundary given must be the mesh's: without the hole's rim, its vertices disagree.
  s = plane_surface(6, 6);
  s.mesh.triangles.erase(s.mesh.triangles.begin() + 2 * (2 + 5 * 2), s.mesh.triangles.begin() + 2 * (2 + 5 * 2) + 2);
  const Topology t = analyze_topology(s.mesh);
  ASSERT_EQ(t.boundary_loops.size(), 2u);
  const auto& outer = t.boundary_loops[0].size() > t.boundary_loops[1].size() ? t.boundary_loops[0] : t.boundary_loops[1];
  rep = check_network(build_network(s), s, outer);
  EXPECT_EQ(rep.bad_boundary, 4u) << rep.summary();
}

struct Case {
  const char* name;
  IsoSurface (*make)();
  bool closed;  // no boundary expected
};

IsoSurface sphere_surface() {
  auto f = synthetic::sphere(24, 9.0);
  return testing::extract(*f, 0.0);
}
IsoSurface torus_surface() {
  auto f = synthetic::torus(32, 9.0, 4.0);
  return testing::extract(*f, 0.0);
}
IsoSurface double_torus_surface() {
  auto f = synthetic::double_torus(32);
  return testing::extract(*f, 0.0);
}
IsoSurface gyroid_surface() {
  auto f = synthetic::gyroid(32, 2.0);
  return testing::extract(*f, 0.0);
}
IsoSurface mold_full() {
  auto f = synthetic::mold();
  return testing::extract(*f, 0.0);
}

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class Theorem2 : public ::testing::TestWithParam<Case> {};

TEST_P(Theorem2, HoldsOnSyntheticFields) {
  const Case& c = GetParam();
  const IsoSurface s = c.make();
  ASSERT_GT(s.mesh.num_triangles(), 0u);
  const FourStarNetwork net = build_network(s);
  const NetworkReport rep = validate_network(net, s);
  EXPECT_TRUE(rep.ok()) << c.name << ": " << rep.summary();
  EXPECT_EQ(rep.edge_vertices + rep.cell_vertices, s.mesh.num_vertices());
  EXPECT_EQ(rep.cell_vertices, s.stats.cell_vertices);
  EXPECT_EQ(rep.network_edges, net.network_edges);
  if (c.closed) {
    EXPECT_EQ(rep.boundary_vertices, 0u);
    EXPECT_EQ(rep.open_lines, 0u);
  } else {
    EXPECT_GT(rep.boundary_vertices, 0u);
    EXPECT_GT(rep.open_lines, 0u);
  }
  EXPECT_GE(rep.min_line, 2u);
  expect_consistent(net, s);
  expect_check_agrees(net, s);
}

INSTANTIATE_TEST_SUITE_P(
    Synthetic, Theorem2,
    ::testing::Values(Case{"example1", [] { return testing::example1_surface(); }, false},
                      Case{"mold", &mold_full, false},
                      Case{"mold_small", [] { return testing::mold_surface(); }, false},
                      Case{"sphere_cap", [] { return testing::sphere_cap_surface(); }, false},
                      Case{"gyroid_patch", &testing::gyroid_patch_surface, false},
                      Case{"sphere", &sphere_surface, true}, Case{"torus", &torus_surface, true},
                      Case{"double_torus", &double_torus_surface, true},
                      Case{"gyroid", &gyroid_surface, false}),
    [](const auto& p) { return std::string(p.param.name); });

TEST(Network, CheckReportsAndStopsWhenTheHookSaysSo) {
  const IsoSurface s = testing::example1_surface(48);
  const FourStarNetwork net = build_network(s);
  const Topology t = analyze_topology(s.mesh);
  int calls = 0;
  const ProgressHook stop = [&](std::string_view stage, double fraction) {
    ++calls;
    EXPECT_EQ(stage, "network");
    EXPECT_EQ(fraction, 1.0);
    return false;
  };
  EXPECT_THROW(check_network(net, s, t.boundary_loops.at(0), stop), Cancelled);
  EXPECT_EQ(calls, 1);
  EXPECT_TRUE(check_network(net, s, t.boundary_loops.at(0), [](std::string_view, double) { return true; }).ok());
}

TEST(Network, SameForAnyThreadCount) {
  // Large enough for many blocks of triangles (their edges claimed concurrently).
  const IsoSurface s = testing::example1_surface(160);
  ASSERT_GT(s.mesh.num_triangles(), std::size_t{4} << 14);
  FourStarNetwork a;
  tbb::task_arena(1).execute([&] { a = build_network(s); });
  const NetworkReport full = validate_network(a, s);
  EXPECT_TRUE(full.ok()) << full.summary();
  EXPECT_EQ(a.network_edges, full.network_edges);
  EXPECT_EQ(a.boundary_edges, full.boundary_edges);
  for (const int threads : {2, 4}) {
    FourStarNetwork b;
    tbb::task_arena(threads).execute([&] { b = build_network(s); });
    EXPECT_EQ(a.line_offsets, b.line_offsets) << threads;
    EXPECT_EQ(a.line_vertices, b.line_vertices) << threads;
    EXPECT_EQ(a.line_family, b.line_family) << threads;
    EXPECT_EQ(a.line_plane, b.line_plane) << threads;
    EXPECT_EQ(a.line_closed, b.line_closed) << threads;
    EXPECT_EQ(a.neighbour, b.neighbour) << threads;
    EXPECT_EQ(a.line_of, b.line_of) << threads;
    EXPECT_EQ(a.pos_in_line, b.pos_in_line) << threads;
    EXPECT_EQ(a.on_boundary, b.on_boundary) << threads;
    EXPECT_EQ(a.network_edges, b.network_edges) << threads;
    EXPECT_EQ(a.boundary_edges, b.boundary_edges) << threads;
  }
  // check_network runs over blocks of vertices and of lines in parallel: with violations in
  // every block (vertices moved off their planes), its counts and first examples are the
  // serial validate_network's, under any number of threads.
  IsoSurface moved = s;
  std::uint64_t n_moved = 0;
  // About a dozen, so that the first eight examples come from several blocks.
  const auto stride = static_cast<std::uint32_t>(moved.mesh.num_vertices() / 12);
  for (std::uint32_t v = 0; v < moved.mesh.num_vertices(); v += stride)
    if (moved.tags[v].on_edge()) {
      moved.mesh.positions[v][moved.tags[v].axis() == 0 ? 1 : 0] += 0.3;
      ++n_moved;
    }
  ASSERT_GT(n_moved, 8u);
  ASSERT_GT(moved.mesh.num_vertices(), std::size_t{2} << 14);  // three blocks of 2^14 vertices or more
  const NetworkReport serial = validate_network(a, moved);
  EXPECT_EQ(serial.off_plane, n_moved);
  for (const int threads : {1, 2, 4}) {
    NetworkReport fast;
    tbb::task_arena(threads).execute([&] { fast = check_with_topology(a, moved); });
    EXPECT_EQ(fast.summary(), serial.summary()) << threads;
  }
}

struct RealCase {
  const char* name;
  const char* file;
  double iso;
  Box crop;  // extraction region (empty: all)
};

void PrintTo(const RealCase& c, std::ostream* os) { *os << c.name; }

class Theorem2Real : public ::testing::TestWithParam<RealCase> {};

TEST_P(Theorem2Real, HoldsOnRealVolumes) {
  const RealCase& c = GetParam();
  const std::string path = testing::shared_data(c.file);
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  const Volume v = read_nrrd(path);
  const IsoSurface s = testing::extract(v, c.iso, c.crop);
  ASSERT_GT(s.mesh.num_triangles(), 1000u);
  const FourStarNetwork net = build_network(s);
  const NetworkReport rep = validate_network(net, s);
  EXPECT_TRUE(rep.ok()) << c.file << ": " << rep.summary();
  EXPECT_EQ(rep.edge_vertices + rep.cell_vertices, s.mesh.num_vertices());
  expect_check_agrees(net, s);
}

INSTANTIATE_TEST_SUITE_P(
    Real, Theorem2Real,
    ::testing::Values(RealCase{"skull", "cgal_skull_64.nrrd", 2.9, {}},
                      RealCase{"brainmask_crop", "mricron_ch2_brainmask_181x217x181.nrrd", 0.5,
                               Box{{40, 40, 60}, {140, 180, 150}}},
                      RealCase{"mri_head", "dxsamples_mri_head_128x128x16.nrrd", 8000.0, {}},
                      RealCase{"ch2_crop", "mricron_ch2_181x217x181.nrrd", 60.0,
                               Box{{60, 60, 60}, {120, 130, 110}}}),
    [](const auto& p) { return std::string(p.param.name); });

}  // namespace
}  // namespace isoparam
