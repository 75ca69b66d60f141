#include "table.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>

#include "isoparam/vec.hpp"

namespace isoparam::detail {
namespace {

using P3 = Vec3;

P3 corner_pos(int c) { return {double(c & 1), double((c >> 1) & 1), double((c >> 2) & 1)}; }

P3 edge_mid(int e) {
  const P3 a = corner_pos(kEdgeCorners[e][0]), b = corner_pos(kEdgeCorners[e][1]);
  return {(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2};
}

using namespace vec;  // sub, cross, dot, norm

int edge_between(int c0, int c1) {
  for (int e = 0; e < 12; ++e) {
    const auto& ec = kEdgeCorners[e];
    if ((ec[0] == c0 && ec[1] == c1) || (ec[0] == c1 && ec[1] == c0)) return e;
  }
  throw std::logic_error("mc table: corners not adjacent");
}

// faces_of_edge[e]: bit mask of the two faces containing edge e.
std::array<unsigned, 12> faces_of_edges() {
  std::array<unsigned, 12> m{};
  for (int f = 0; f < 6; ++f)
    for (int q = 0; q < 4; ++q)
      m[edge_between(kFaceCorners[f][q], kFaceCorners[f][(q + 1) % 4])] |= 1u << f;
  return m;
}

unsigned ambiguous_faces_of(unsigned signs) {
  unsigned mask = 0;
  for (int f = 0; f < 6; ++f) {
    const auto& q = kFaceCorners[f];
    const bool s0 = (signs >> q[0]) & 1, s1 = (signs >> q[1]) & 1, s2 = (signs >> q[2]) & 1,
               s3 = (signs >> q[3]) & 1;
    if (s0 == s2 && s1 == s3 && s0 != s1) mask |= 1u << f;
  }
  return mask;
}

// Minimal-area triangulation (at edge-midpoint geometry) of a loop, using only diagonals
// that join vertices on no common face. Returns false if none exists.
bool triangulate_loop(const std::vector<int>& loop, const std::array<unsigned, 12>& edge_faces,
                      std::vector<std::array<int, 3>>& out) {
  const int n = static_cast<int>(loop.size());
  auto valid = [&](int i, int j) {
    if (j - i == 1 || (i == 0 && j == n - 1)) return true;  // a side: a face segment
    return (edge_faces[loop[i]] & edge_faces[loop[j]]) == 0;
  };
  std::vector<P3> p(n);
  for (int i = 0; i < n; ++i) p[i] = edge_mid(loop[i]);
  auto area = [&](int a, int b, int c) { return 0.5 * norm(cross(sub(p[b], p[a]), sub(p[c], p[a]))); };
  constexpr double inf = std::numeric_limits<double>::infinity();
  std::vector<double> cost(n * n, inf);
  std::vector<int> split(n * n, -1);
  for (int i = 0; i + 1 < n; ++i) cost[i * n + i + 1] = 0.0;
  for (int len = 2; len < n; ++len)
    for (int i = 0; i + len < n; ++i) {
      const int j = i + len;
      if (!valid(i, j)) continue;
      for (int k = i + 1; k < j; ++k) {
        const double c = cost[i * n + k] + cost[k * n + j];
        if (c == inf) continue;
        // Strictly smaller wins, so ties keep the smallest k: deterministic.
        const double total = c + area(i, k, j);
        if (total < cost[i * n + j] - 1e-12) {
          cost[i * n + j] = total;
          split[i * n + j] = k;
        }
      }
    }
  if (cost[n - 1] == inf) return false;
  // Unfold.
  std::vector<std::array<int, 2>> stack{{0, n - 1}};
  while (!stack.empty()) {
    auto [i, j] = stack.back();
    stack.pop_back();
    if (j - i < 2) continue;
    const int k = split[i * n + j];
    out.push_back({loop[i], loop[k], loop[j]});
    stack.push_back({i, k});
    stack.push_back({k, j});
  }
  return true;
}

McCase build_case(unsigned signs, unsigned decisions, const std::array<unsigned, 12>& edge_faces) {
  McCase cs;
  std::array<int, 12> next;
  next.fill(-1);
  std::array<int, 12> prev;
  prev.fill(-1);
  for (int f = 0; f < 6; ++f) {
    const auto& q = kFaceCorners[f];
    auto inside = [&](int m) { return ((signs >> q[(m + 4) % 4]) & 1) != 0; };
    auto face_edge = [&](int m) { return edge_between(q[(m + 4) % 4], q[(m + 5) % 4]); };
    std::vector<std::array<int, 2>> segs;  // pairs of edges
    std::vector<int> cut_corner;           // corner separated by the segment, or -1
    int changing = 0;
    for (int m = 0; m < 4; ++m) changing += inside(m) != inside(m + 1);
    if (changing == 2) {
      int a = -1, b = -1;
      for (int m = 0; m < 4; ++m)
        if (inside(m) != inside(m + 1)) (a < 0 ? a : b) = face_edge(m);
      segs.push_back({a, b});
      cut_corner.push_back(-1);
    } else if (changing == 4) {
      const bool inside_joined = (decisions >> f) & 1;
      for (int m = 0; m < 4; ++m) {
        // Cut off the corners of the pair that is *not* joined.
        if (inside(m) != inside_joined) {
          segs.push_back({face_edge(m - 1), face_edge(m)});
          cut_corner.push_back(q[m]);
        }
      }
    }
    // Outward normal of face f.
    P3 n{0, 0, 0};
    n[f / 2] = (f % 2) ? 1.0 : -1.0;
    for (std::size_t s = 0; s < segs.size(); ++s) {
      int a = segs[s][0], b = segs[s][1];
      const P3 pa = edge_mid(a), pb = edge_mid(b);
      const P3 mid{(pa[0] + pb[0]) / 2, (pa[1] + pb[1]) / 2, (pa[2] + pb[2]) / 2};
      const P3 w = cross(sub(pb, pa), n);  // must point to the inside corners
      double side;
      if (cut_corner[s] >= 0) {
        const double sgn = ((signs >> cut_corner[s]) & 1) ? 1.0 : -1.0;
        side = sgn * dot(w, sub(corner_pos(cut_corner[s]), mid));
      } else {
        int ref = -1;
        for (int m = 0; m < 4; ++m)
          if (inside(m)) ref = q[m];
        side = dot(w, sub(corner_pos(ref), mid));
      }
      if (side < 0) std::swap(a, b);
      if (next[a] != -1 || prev[b] != -1) throw std::logic_error("mc table: inconsistent segments");
      next[a] = b;
      prev[b] = a;
    }
  }
  for (int e = 0; e < 12; ++e) {
    const bool changes = ((signs >> kEdgeCorners[e][0]) & 1) != ((signs >> kEdgeCorners[e][1]) & 1);
    if (changes) cs.edge_mask |= std::uint16_t(1u << e);
    if (changes != (next[e] >= 0) || changes != (prev[e] >= 0))
      throw std::logic_error("mc table: vertex without two segments");
  }
  std::array<bool, 12> seen{};
  std::vector<std::array<int, 3>> tris;
  for (int e = 0; e < 12; ++e) {
    if (next[e] < 0 || seen[e]) continue;
    std::vector<int> loop;
    for (int v = e; !seen[v]; v = next[v]) {
      seen[v] = true;
      loop.push_back(v);
    }
    const int li = cs.num_loops++;
    cs.loop_sizes[li] = static_cast<std::uint8_t>(loop.size());
    for (std::size_t i = 0; i < loop.size(); ++i) cs.loops[li][i] = static_cast<std::uint8_t>(loop[i]);
    if (!triangulate_loop(loop, edge_faces, tris)) {
      const int m = cs.num_cell_vertices++;
      if (m >= 2) throw std::logic_error("mc table: more than two cell vertices");
      std::uint16_t mask = 0;
      for (int v : loop) mask |= std::uint16_t(1u << v);
      cs.cell_vertex_loops[m] = mask;
      for (std::size_t i = 0; i < loop.size(); ++i)
        tris.push_back({12 + m, loop[i], loop[(i + 1) % loop.size()]});
    }
  }
  if (tris.size() > cs.triangles.size()) throw std::logic_error("mc table: too many triangles");
  cs.num_triangles = static_cast<std::uint8_t>(tris.size());
  for (std::size_t t = 0; t < tris.size(); ++t)
    for (int c = 0; c < 3; ++c) cs.triangles[t][c] = static_cast<std::uint8_t>(tris[t][c]);
  return cs;
}

std::string case_key(const McCase& c) {
  return std::string(reinterpret_cast<const char*>(&c), sizeof(McCase));
}

}  // namespace

McTable::McTable() : index_(256 * 64, 0) {
  const auto edge_faces = faces_of_edges();
  std::map<std::string, std::uint16_t> ids;
  for (unsigned s = 0; s < 256; ++s) {
    ambiguous_mask_[s] = ambiguous_faces_of(s);
    for (unsigned d = 0; d < 64; ++d) {
      if (d & ~ambiguous_mask_[s]) continue;  // canonical entries only
      McCase c = build_case(s, d, edge_faces);
      if (c.num_cell_vertices > 0) ++entries_with_cell_vertices_;
      auto [it, fresh] = ids.try_emplace(case_key(c), static_cast<std::uint16_t>(cases_.size()));
      if (fresh) cases_.push_back(c);
      index_[s * 64 + d] = it->second;
    }
    plain_id_[s] = index_[s * 64];
  }
  for (const McCase& c : cases_)
    counts_.push_back(static_cast<std::uint16_t>(c.num_triangles | (c.num_cell_vertices << 8)));
}

const McTable& McTable::get() {
  static const McTable table;
  return table;
}

}  // namespace isoparam::detail
