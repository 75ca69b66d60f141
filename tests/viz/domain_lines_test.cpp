// The 4*-network lines built from a tagged mesh: checked against an independent list of
// network edges on real extractions (a disk and a closed surface), open lines end on the
// boundary, every edge vertex lies on lines of exactly its two planes, and the result does
// not depend on the number of threads.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <map>
#include <set>

#include "isoparam/error.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/render.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

using PlaneId = std::pair<int, std::int64_t>;  // (family, index)

std::vector<PlaneId> planes(const VertexTag& t) {
  switch (t.kind()) {
    case VertexKind::XEdge:
      return {{1, t.j()}, {2, t.k()}};
    case VertexKind::YEdge:
      return {{0, t.i()}, {2, t.k()}};
    case VertexKind::ZEdge:
      return {{0, t.i()}, {1, t.j()}};
    default:
      return {};
  }
}

struct Expected {
  std::map<PlaneId, std::set<std::pair<std::uint32_t, std::uint32_t>>> edges;  // per plane
  std::set<std::uint32_t> boundary;  // vertices on a boundary edge
};

Expected expected_network(const IsoSurface& s) {
  Expected ex;
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
  for (const auto& t : s.mesh.triangles)
    for (int c = 0; c < 3; ++c) {
      const auto e = std::minmax(t[c], t[(c + 1) % 3]);
      ++uses[{e.first, e.second}];
    }
  for (const auto& [e, n] : uses) {
    if (n == 1) {
      ex.boundary.insert(e.first);
      ex.boundary.insert(e.second);
    }
    for (const PlaneId& p : planes(s.tags[e.first])) {
      const auto q = planes(s.tags[e.second]);
      if (std::find(q.begin(), q.end(), p) != q.end()) ex.edges[p].insert(e);
    }
  }
  return ex;
}

void check_lines(const IsoSurface& s, const DomainLines& L, bool expect_all_closed) {
  ASSERT_EQ(L.family.size(), L.polylines.size());
  ASSERT_EQ(L.closed.size(), L.polylines.size());
  ASSERT_EQ(L.plane.size(), L.polylines.size());
  const Expected ex = expected_network(s);
  std::map<PlaneId, std::set<std::pair<std::uint32_t, std::uint32_t>>> got;
  std::vector<std::set<PlaneId>> vertex_planes(s.mesh.num_vertices());
  std::size_t edges_seen = 0;
  for (std::size_t p = 0; p < L.polylines.size(); ++p) {
    const auto& line = L.polylines[p];
    ASSERT_GE(line.size(), 2u);
    ASSERT_LT(L.family[p], 3);
    const PlaneId plane{L.family[p], L.plane[p]};
    const std::size_t segs = L.closed[p] ? line.size() : line.size() - 1;
    for (std::size_t k = 0; k < segs; ++k) {
      const auto e = std::minmax(line[k], line[(k + 1) % line.size()]);
      EXPECT_TRUE(got[plane].insert({e.first, e.second}).second) << "edge twice in plane";
      ++edges_seen;
    }
    for (std::uint32_t v : line) {
      const auto vp = planes(s.tags[v]);
      EXPECT_NE(std::find(vp.begin(), vp.end(), plane), vp.end()) << "vertex off its line's plane";
      vertex_planes[v].insert(plane);
    }
    if (!L.closed[p]) {
      EXPECT_TRUE(ex.boundary.count(line.front())) << "open line starts inside the surface";
      EXPECT_TRUE(ex.boundary.count(line.back())) << "open line ends inside the surface";
    } else {
      EXPECT_GE(line.size(), 3u);
    }
    if (expect_all_closed) {
      EXPECT_TRUE(L.closed[p]);
    }
  }
  EXPECT_EQ(got, ex.edges);  // exactly the network edges, each once
  std::size_t expected_edges = 0;
  for (const auto& [p, e] : ex.edges) expected_edges += e.size();
  EXPECT_EQ(edges_seen, expected_edges);
  // Theorem 2: every edge vertex lies on lines of both its planes; cell vertices on none.
  for (std::uint32_t v = 0; v < s.mesh.num_vertices(); ++v) {
    const auto vp = planes(s.tags[v]);
    EXPECT_EQ(vertex_planes[v], std::set<PlaneId>(vp.begin(), vp.end())) << "vertex " << v;
  }
  // Ordered by family, then plane index.
  for (std::size_t p = 1; p < L.polylines.size(); ++p)
    EXPECT_LE(std::make_pair(L.family[p - 1], L.plane[p - 1]),
              std::make_pair(L.family[p], L.plane[p]));
}

TEST(DomainLines, Example1DiskMatchesTheNetwork) {
  const auto field = synthetic::example1(32);
  const IsoSurface s = extract_isosurface(*field, synthetic::example1_iso);
  ASSERT_GT(s.mesh.num_triangles(), 500u);
  const DomainLines L = domain_lines(s.mesh, s.tags);
  check_lines(s, L, false);
  std::size_t open = 0;
  for (bool c : L.closed) open += c ? 0 : 1;
  EXPECT_GT(open, 0u);  // lines cut by the bottom face
}

TEST(DomainLines, ClosedSurfaceHasOnlyClosedLines) {
  const auto field = synthetic::sphere(24, 8.3);
  const IsoSurface s = extract_isosurface(*field, synthetic::sphere_iso);
  const DomainLines L = domain_lines(s.mesh, s.tags);
  check_lines(s, L, true);
  // A sphere cut by each plane through it gives one circle per plane: 3 x 16 planes
  // (|i - 11.5| < 8.3 for i = 4 .. 19).
  std::set<std::pair<int, std::int32_t>> distinct;
  for (std::size_t p = 0; p < L.polylines.size(); ++p) distinct.insert({L.family[p], L.plane[p]});
  EXPECT_EQ(distinct.size(), L.polylines.size());
  EXPECT_EQ(L.polylines.size(), 3u * 16u);
}

TEST(DomainLines, SameForAnyThreadCount) {
  const auto field = synthetic::example1(48);
  const IsoSurface s = extract_isosurface(*field, synthetic::example1_iso);
  auto run = [&](int threads) {
    tbb::task_arena arena(threads);
    DomainLines L;
    arena.execute([&] { L = domain_lines(s.mesh, s.tags); });
    return L;
  };
  const DomainLines a = run(1), b = run(2), c = run(tbb::task_arena::automatic);
  EXPECT_EQ(a.polylines, b.polylines);
  EXPECT_EQ(a.polylines, c.polylines);
  EXPECT_EQ(a.closed, c.closed);
  EXPECT_EQ(a.family, c.family);
}

TEST(DomainLines, BadInputThrows) {
  const auto field = synthetic::example1(16);
  IsoSurface s = extract_isosurface(*field, synthetic::example1_iso);
  MeshArray<VertexTag> tags = s.tags;
  tags.pop_back();
  EXPECT_THROW(domain_lines(s.mesh, tags), InvalidInput);
  s.mesh.triangles[0][2] = static_cast<std::uint32_t>(s.mesh.num_vertices());
  EXPECT_THROW(domain_lines(s.mesh, s.tags), InvalidInput);
}

}  // namespace
}  // namespace isoparam
