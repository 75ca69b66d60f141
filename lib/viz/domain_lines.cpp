// The 4*-network lines of a tagged mesh, for the domain pictures (render.hpp).
//
// Network edges are found from the tags alone: every triangle edge whose end points share a
// lattice plane, keyed (plane, a, b) and sorted, so each appears once and the planes come in
// order. Each plane's edges are then chained independently (in parallel over planes, each
// plane's result kept in its slot and concatenated in plane order: deterministic).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <limits>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/render.hpp"

namespace isoparam {

namespace {

// A plane as one sortable key: family in the high bits, index (offset to be unsigned) low.
inline std::uint64_t plane_key(int family, std::int32_t index) {
  return (static_cast<std::uint64_t>(family) << 32) |
         static_cast<std::uint64_t>(static_cast<std::int64_t>(index) + (std::int64_t{1} << 31));
}
inline int key_family(std::uint64_t key) { return static_cast<int>(key >> 32); }
inline std::int32_t key_index(std::uint64_t key) {
  return static_cast<std::int32_t>(static_cast<std::int64_t>(key & 0xffffffffu) -
                                   (std::int64_t{1} << 31));
}

// The two planes of an edge vertex (none for a cell vertex).
inline int planes_of(const VertexTag& t, std::uint64_t out[2]) {
  switch (t.kind()) {
    case VertexKind::XEdge:
      out[0] = plane_key(1, t.j());
      out[1] = plane_key(2, t.k());
      return 2;
    case VertexKind::YEdge:
      out[0] = plane_key(0, t.i());
      out[1] = plane_key(2, t.k());
      return 2;
    case VertexKind::ZEdge:
      out[0] = plane_key(0, t.i());
      out[1] = plane_key(1, t.j());
      return 2;
    case VertexKind::Cell:
      return 0;
  }
  return 0;
}

struct NetEdge {
  std::uint64_t plane;
  std::uint32_t a, b;  // a < b
  bool operator<(const NetEdge& o) const {
    if (plane != o.plane) return plane < o.plane;
    if (a != o.a) return a < o.a;
    return b < o.b;
  }
  bool operator==(const NetEdge& o) const = default;
};

struct Half {
  std::uint32_t from, to, edge;
  bool operator<(const Half& o) const { return from != o.from ? from < o.from : to < o.to; }
};

struct PlaneLines {
  std::vector<std::vector<std::uint32_t>> polylines;
  std::vector<bool> closed;
};

// Chains the edges of one plane.
PlaneLines chain_plane(std::span<const NetEdge> edges) {
  std::vector<Half> half;
  half.reserve(2 * edges.size());
  for (std::size_t e = 0; e < edges.size(); ++e) {
    const auto id = static_cast<std::uint32_t>(e);
    half.push_back({edges[e].a, edges[e].b, id});
    half.push_back({edges[e].b, edges[e].a, id});
  }
  std::sort(half.begin(), half.end());
  // Vertex ranges in `half`.
  std::vector<std::uint32_t> verts;
  std::vector<std::uint32_t> first;
  for (std::size_t h = 0; h < half.size(); ++h) {
    if (h == 0 || half[h].from != half[h - 1].from) {
      verts.push_back(half[h].from);
      first.push_back(static_cast<std::uint32_t>(h));
    }
  }
  first.push_back(static_cast<std::uint32_t>(half.size()));
  auto slot = [&](std::uint32_t v) {
    return static_cast<std::size_t>(std::lower_bound(verts.begin(), verts.end(), v) -
                                    verts.begin());
  };
  auto degree = [&](std::size_t s) { return first[s + 1] - first[s]; };
  std::vector<char> used(edges.size(), 0);
  PlaneLines out;

  // Walks from `start` along half-edge h until an end (degree != 2) or back to start.
  auto walk = [&](std::uint32_t start, std::size_t h) {
    std::vector<std::uint32_t> line{start};
    bool closed = false;
    for (;;) {
      used[half[h].edge] = 1;
      const std::uint32_t v = half[h].to;
      if (v == start) {
        closed = true;
        break;
      }
      line.push_back(v);
      const std::size_t s = slot(v);
      if (degree(s) != 2) break;
      std::size_t next = first[s + 1];
      for (std::size_t k = first[s]; k < first[s + 1]; ++k)
        if (!used[half[k].edge]) next = k;
      if (next == first[s + 1]) break;  // both edges used: a cycle closed at a non-start
      h = next;
    }
    out.polylines.push_back(std::move(line));
    out.closed.push_back(closed);
  };

  // Open lines from every end, then the remaining cycles.
  for (std::size_t s = 0; s < verts.size(); ++s) {
    if (degree(s) == 2) continue;
    for (std::size_t h = first[s]; h < first[s + 1]; ++h)
      if (!used[half[h].edge]) walk(verts[s], h);
  }
  for (std::size_t s = 0; s < verts.size(); ++s) {
    for (std::size_t h = first[s]; h < first[s + 1]; ++h)
      if (!used[half[h].edge]) walk(verts[s], h);
  }
  return out;
}

}  // namespace

DomainLines domain_lines(const TriMesh& mesh, std::span<const VertexTag> tags) {
  const std::size_t nv = mesh.positions.size();
  if (tags.size() != nv)
    throw InvalidInput("domain lines: " + std::to_string(tags.size()) + " vertex tags for " +
                       std::to_string(nv) + " mesh vertices; pass the isosurface's tags");
  std::vector<NetEdge> edges;
  edges.reserve(mesh.triangles.size() * 2);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Triangle& tri = mesh.triangles[t];
    for (int c = 0; c < 3; ++c) {
      if (tri[c] >= nv)
        throw InvalidInput("domain lines: triangle " + std::to_string(t) + " has vertex index " +
                           std::to_string(tri[c]) + ", out of range [0, " + std::to_string(nv) +
                           ")");
    }
    for (int c = 0; c < 3; ++c) {
      std::uint32_t a = tri[c], b = tri[(c + 1) % 3];
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      std::uint64_t pa[2], pb[2];
      const int na = planes_of(tags[a], pa);
      const int nb = planes_of(tags[b], pb);
      for (int x = 0; x < na; ++x)
        for (int y = 0; y < nb; ++y)
          if (pa[x] == pb[y]) edges.push_back({pa[x], a, b});
    }
  }
  tbb::parallel_sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());

  // Plane groups.
  std::vector<std::size_t> group{0};
  for (std::size_t e = 1; e < edges.size(); ++e)
    if (edges[e].plane != edges[e - 1].plane) group.push_back(e);
  if (edges.empty()) group.clear();
  group.push_back(edges.size());
  const std::size_t ngroups = group.size() - 1;
  std::vector<PlaneLines> per(ngroups);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, ngroups, 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t g = r.begin(); g != r.end(); ++g)
                        per[g] = chain_plane(std::span<const NetEdge>(edges).subspan(
                            group[g], group[g + 1] - group[g]));
                    });
  DomainLines out;
  for (std::size_t g = 0; g < ngroups; ++g) {
    const std::uint64_t key = edges[group[g]].plane;
    for (std::size_t p = 0; p < per[g].polylines.size(); ++p) {
      out.polylines.push_back(std::move(per[g].polylines[p]));
      out.family.push_back(static_cast<std::uint8_t>(key_family(key)));
      out.closed.push_back(per[g].closed[p]);
      out.plane.push_back(key_index(key));
    }
  }
  return out;
}

}  // namespace isoparam
