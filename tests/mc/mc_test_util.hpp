#pragma once
// Independent checks of marching cubes output, used by the mc tests.
#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <set>
#include <vector>

#include "isoparam/marching_cubes.hpp"

namespace isoparam::testing {

struct MeshChecks {
  std::int64_t V = 0, E = 0, F = 0;
  std::int64_t boundary_edges = 0, nonmanifold_edges = 0, misoriented_edges = 0;
  std::int64_t face_triangles = 0;  // triangles whose three vertices lie on one lattice plane
  std::int64_t euler() const { return V - E + F; }
};

/// Planes a vertex lies on: (axis, index) pairs; edge vertices lie on two, cell vertices none.
inline std::vector<std::array<std::int64_t, 2>> planes_of(const VertexTag& t) {
  std::vector<std::array<std::int64_t, 2>> p;
  if (!t.on_edge()) return p;
  const std::int64_t idx[3] = {t.i(), t.j(), t.k()};
  for (int a = 0; a < 3; ++a)
    if (a != t.axis()) p.push_back({a, idx[a]});
  return p;
}

inline bool share_plane(const VertexTag& a, const VertexTag& b, std::array<std::int64_t, 2>* pl = nullptr) {
  for (auto& p : planes_of(a))
    for (auto& q : planes_of(b))
      if (p == q) {
        if (pl) *pl = p;
        return true;
      }
  return false;
}

inline MeshChecks check_mesh(const IsoSurface& s) {
  MeshChecks c;
  c.V = static_cast<std::int64_t>(s.mesh.num_vertices());
  c.F = static_cast<std::int64_t>(s.mesh.num_triangles());
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : s.mesh.triangles) {
    for (int e = 0; e < 3; ++e) ++directed[{t[e], t[(e + 1) % 3]}];
    std::array<std::int64_t, 2> p;
    if (share_plane(s.tags[t[0]], s.tags[t[1]], &p)) {
      auto pl = planes_of(s.tags[t[2]]);
      if (std::find(pl.begin(), pl.end(), p) != pl.end()) {
        auto p01 = planes_of(s.tags[t[0]]);
        (void)p01;
        // all three on plane p?
        auto q0 = planes_of(s.tags[t[0]]), q1 = planes_of(s.tags[t[1]]);
        if (std::find(q0.begin(), q0.end(), p) != q0.end() &&
            std::find(q1.begin(), q1.end(), p) != q1.end())
          ++c.face_triangles;
      }
    }
  }
  std::set<std::pair<std::uint32_t, std::uint32_t>> undirected;
  for (auto& [e, n] : directed) {
    auto key = std::minmax(e.first, e.second);
    if (!undirected.insert({key.first, key.second}).second) continue;
    const int fwd = n;
    auto it = directed.find({e.second, e.first});
    const int bwd = it == directed.end() ? 0 : it->second;
    if (fwd + bwd == 1) ++c.boundary_edges;
    if (fwd + bwd > 2) ++c.nonmanifold_edges;
    if (fwd > 1 || bwd > 1) ++c.misoriented_edges;
  }
  c.E = static_cast<std::int64_t>(undirected.size());
  return c;
}

/// Theorem 2: for each edge vertex, its network neighbours per plane (mesh edges to edge
/// vertices on that plane). Returns the number of interior edge vertices whose count in
/// some plane is not 2; boundary vertices (on a boundary edge) are skipped.
inline std::int64_t network_valence_violations(const IsoSurface& s, std::int64_t* checked = nullptr) {
  const auto n = s.mesh.num_vertices();
  std::vector<std::set<std::uint32_t>> nb(n);
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> count;
  for (const auto& t : s.mesh.triangles)
    for (int e = 0; e < 3; ++e) {
      const auto a = t[e], b = t[(e + 1) % 3];
      nb[a].insert(b);
      nb[b].insert(a);
      ++count[std::minmax(a, b)];
    }
  std::vector<bool> boundary(n, false);
  for (auto& [e, c] : count)
    if (c == 1) boundary[e.first] = boundary[e.second] = true;
  std::int64_t bad = 0, ok = 0;
  for (std::uint32_t v = 0; v < n; ++v) {
    if (!s.tags[v].on_edge() || boundary[v]) continue;
    for (auto& p : planes_of(s.tags[v])) {
      int k = 0;
      for (auto w : nb[v]) {
        auto pw = planes_of(s.tags[w]);
        if (std::find(pw.begin(), pw.end(), p) != pw.end()) ++k;
      }
      if (k != 2) ++bad;
    }
    ++ok;
  }
  if (checked) *checked = ok;
  return bad;
}

}  // namespace isoparam::testing
