// Exhaustive checks of the marching cubes case table: every one of the 256 corner sign
// patterns with every one of the 64 face decisions, against an independent construction.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <functional>
#include <map>
#include <set>
#include <vector>

#include "mc/table.hpp"

namespace isoparam::detail {
namespace {

// Independent cube description: corner positions and edges by corner pairs.
std::array<int, 3> corner(int c) { return {c & 1, (c >> 1) & 1, (c >> 2) & 1}; }

int edge_of(int a, int b) {
  for (int e = 0; e < 12; ++e)
    if ((kEdgeCorners[e][0] == a && kEdgeCorners[e][1] == b) ||
        (kEdgeCorners[e][0] == b && kEdgeCorners[e][1] == a))
      return e;
  return -1;
}

// The faces an edge lies on, from geometry: the coordinate shared by both corners.
std::set<int> faces_of(int e) {
  std::set<int> f;
  const auto p = corner(kEdgeCorners[e][0]), q = corner(kEdgeCorners[e][1]);
  for (int a = 0; a < 3; ++a)
    if (p[a] == q[a]) f.insert(2 * a + p[a]);
  return f;
}

bool share_face(int e1, int e2) {
  auto a = faces_of(e1), b = faces_of(e2);
  for (int f : a)
    if (b.count(f)) return true;
  return false;
}

using Seg = std::pair<int, int>;
Seg useg(int a, int b) { return {std::min(a, b), std::max(a, b)}; }

// The segments of face f, from the four signs and the decision bit only.
std::set<Seg> face_segments(unsigned signs, unsigned decisions, int f) {
  const auto& q = kFaceCorners[f];
  auto in = [&](int m) { return ((signs >> q[((m % 4) + 4) % 4]) & 1) != 0; };
  std::vector<int> crossing;
  for (int m = 0; m < 4; ++m)
    if (in(m) != in(m + 1)) crossing.push_back(edge_of(q[m], q[(m + 1) % 4]));
  std::set<Seg> s;
  if (crossing.size() == 2) s.insert(useg(crossing[0], crossing[1]));
  if (crossing.size() == 4) {
    const bool inside_joined = (decisions >> f) & 1;
    for (int m = 0; m < 4; ++m)
      if (in(m) != inside_joined)  // this corner is cut off
        s.insert(useg(edge_of(q[(m + 3) % 4], q[m]), edge_of(q[m], q[(m + 1) % 4])));
  }
  return s;
}

// Brute force: can this polygon be triangulated with chords between edges on no common
// face? (Exponential recursion over sub-polygons; loops have at most 12 vertices.)
bool can_triangulate(const std::vector<int>& poly) {
  const std::size_t n = poly.size();
  if (n <= 3) return true;
  // The side (poly[0], poly[n-1]) belongs to exactly one triangle (0, k, n-1).
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const bool c1 = (k == 1) || !share_face(poly[0], poly[k]);
    const bool c2 = (k == n - 2) || !share_face(poly[k], poly[n - 1]);
    if (!c1 || !c2) continue;
    std::vector<int> left(poly.begin(), poly.begin() + static_cast<long>(k) + 1);
    std::vector<int> right(poly.begin() + static_cast<long>(k), poly.end());
    if (can_triangulate(left) && can_triangulate(right)) return true;
  }
  return false;
}

TEST(McTable, HasTheDocumentedNumberOfCellVertexEntries) {
  const McTable& t = McTable::get();
  // 256 sign patterns expanded over the decisions of their ambiguous faces.
  std::size_t canonical = 0;
  for (unsigned s = 0; s < 256; ++s) canonical += std::size_t{1} << __builtin_popcount(t.ambiguous_faces(s));
  EXPECT_EQ(canonical, 656u);
  EXPECT_EQ(t.entries_with_cell_vertices(), 116u);  // DESIGN.md: an independent enumeration found 116
}

TEST(McTable, EveryConfigurationIsConsistent) {
  const McTable& t = McTable::get();
  std::size_t cell_vertex_entries = 0;
  for (unsigned s = 0; s < 256; ++s) {
    for (unsigned d = 0; d < 64; ++d) {
      SCOPED_TRACE("signs " + std::to_string(s) + " decisions " + std::to_string(d));
      const McCase& c = t.lookup(s, d);
      // Vertices exactly on sign-changing edges.
      for (int e = 0; e < 12; ++e) {
        const bool ch = ((s >> kEdgeCorners[e][0]) & 1) != ((s >> kEdgeCorners[e][1]) & 1);
        ASSERT_EQ(ch, ((c.edge_mask >> e) & 1) != 0);
      }
      // Loops: their sides are exactly the union of the faces' segments, and each face's
      // segments depend on that face alone.
      std::set<Seg> sides;
      std::map<Seg, std::pair<int, int>> directed_side;  // side -> (from, to)
      int loop_vertices = 0;
      for (int l = 0; l < c.num_loops; ++l) {
        const int n = c.loop_sizes[l];
        ASSERT_GE(n, 3);
        loop_vertices += n;
        for (int i = 0; i < n; ++i) {
          const int a = c.loops[l][i], b = c.loops[l][(i + 1) % n];
          ASSERT_TRUE(share_face(a, b)) << "loop side leaves the cell surface";
          sides.insert(useg(a, b));
          directed_side[useg(a, b)] = {a, b};
        }
      }
      ASSERT_EQ(loop_vertices, __builtin_popcount(c.edge_mask));
      std::set<Seg> expected;
      for (int f = 0; f < 6; ++f) {
        auto fs = face_segments(s, d, f);
        expected.insert(fs.begin(), fs.end());
      }
      ASSERT_EQ(sides, expected);
      // Triangles: each loop side used once, in the loop's direction; every other edge
      // twice, in opposite directions; no in-face diagonal; no triangle in a face.
      std::map<std::pair<int, int>, int> used;
      for (int k = 0; k < c.num_triangles; ++k) {
        const auto& tri = c.triangles[k];
        for (int m = 0; m < 3; ++m) ++used[{tri[m], tri[(m + 1) % 3]}];
        if (tri[0] < 12 && tri[1] < 12 && tri[2] < 12) {
          std::set<int> common = faces_of(tri[0]);
          for (int m = 1; m < 3; ++m) {
            auto fm = faces_of(tri[m]);
            std::set<int> keep;
            for (int f : common)
              if (fm.count(f)) keep.insert(f);
            common = keep;
          }
          ASSERT_TRUE(common.empty()) << "triangle lies in a face";
        }
      }
      for (auto& [e, n] : used) {
        const int a = e.first, b = e.second;
        const bool is_side = a < 12 && b < 12 && sides.count(useg(a, b));
        if (is_side) {
          ASSERT_EQ(n, 1);
          ASSERT_EQ(directed_side[useg(a, b)], std::make_pair(a, b)) << "side used against the loop";
          ASSERT_EQ(used.count({b, a}), 0u);
        } else {
          ASSERT_EQ(n, 1);
          ASSERT_EQ(used.count({b, a}), 1u) << "interior edge not shared by two triangles";
          if (a < 12 && b < 12) {
            ASSERT_FALSE(share_face(a, b)) << "diagonal lies in a face";
          }
        }
      }
      for (const Seg& sd : sides) ASSERT_EQ(used.count(directed_side[sd]), 1u) << "side unused";
      // Cell vertices exactly where brute force finds no valid triangulation.
      int needed = 0;
      for (int l = 0; l < c.num_loops; ++l) {
        std::vector<int> poly(c.loops[l].begin(), c.loops[l].begin() + c.loop_sizes[l]);
        if (!can_triangulate(poly)) {
          ++needed;
          std::uint16_t mask = 0;
          for (int v : poly) mask |= std::uint16_t(1u << v);
          bool found = false;
          for (int m = 0; m < c.num_cell_vertices; ++m) found |= c.cell_vertex_loops[m] == mask;
          ASSERT_TRUE(found) << "untriangulable loop without a cell vertex";
        }
      }
      ASSERT_EQ(needed, c.num_cell_vertices);
      if ((d & ~t.ambiguous_faces(s)) == 0 && c.num_cell_vertices > 0) ++cell_vertex_entries;
    }
  }
  EXPECT_EQ(cell_vertex_entries, 116u);
}

TEST(McTable, NormalsPointAwayFromASingleInsideCorner) {
  const McTable& t = McTable::get();
  for (int c = 0; c < 8; ++c) {
    const McCase& cs = t.lookup(1u << c, 0);
    ASSERT_EQ(cs.num_triangles, 1);
    auto mid = [](int e) {
      const auto p = corner(kEdgeCorners[e][0]), q = corner(kEdgeCorners[e][1]);
      return std::array<double, 3>{(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0, (p[2] + q[2]) / 2.0};
    };
    // The triangle's normal, dotted with the direction from corner c to the cube's centre.
    auto toward_centre = [&](const McCase& k) {
      const auto a = mid(k.triangles[0][0]), b = mid(k.triangles[0][1]), d = mid(k.triangles[0][2]);
      const std::array<double, 3> u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v{d[0] - a[0], d[1] - a[1], d[2] - a[2]};
      const std::array<double, 3> n{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
      const auto p = corner(c);
      double dotp = 0;
      for (int q = 0; q < 3; ++q) dotp += n[q] * (0.5 - p[q]);
      return dotp;
    };
    EXPECT_GT(toward_centre(cs), 0.0) << "corner " << c;
    // The complement (one outside corner) points toward that corner, away from the centre.
    const McCase& inv = t.lookup(255u ^ (1u << c), 0);
    ASSERT_EQ(inv.num_triangles, 1);
    EXPECT_LT(toward_centre(inv), 0.0) << "complement of corner " << c;
  }
}

}  // namespace
}  // namespace isoparam::detail
