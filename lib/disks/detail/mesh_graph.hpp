#pragma once
// Internal mesh graph helpers of the disks stage: the distinct edges with their halfedges,
// vertex adjacency, union-find, 4*-network edge tests and cell patches.
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

#include "isoparam/marching_cubes.hpp"

namespace isoparam::detail {

inline constexpr std::uint32_t kNil = std::numeric_limits<std::uint32_t>::max();

inline std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (std::uint64_t{a} << 32) | b;
}
inline std::uint32_t key_lo(std::uint64_t k) { return static_cast<std::uint32_t>(k >> 32); }
inline std::uint32_t key_hi(std::uint64_t k) { return static_cast<std::uint32_t>(k & 0xffffffffu); }

/// Distinct undirected edges of a mesh (sorted by key) and, per edge, its halfedges
/// h = 3 t + c (from triangles[t][c] to triangles[t][(c + 1) % 3]) in increasing order.
/// Triangles with a repeated vertex are rejected (InvalidInput).
struct EdgeTable {
  std::vector<std::uint64_t> keys;
  std::vector<std::uint32_t> offset;  ///< keys.size() + 1
  std::vector<std::uint32_t> halfedges;

  std::size_t size() const { return keys.size(); }
  std::uint32_t count(std::size_t e) const { return offset[e + 1] - offset[e]; }
  std::uint32_t halfedge(std::size_t e, std::uint32_t i) const { return halfedges[offset[e] + i]; }
  /// Index of edge (a, b), or kNil.
  std::uint32_t find(std::uint32_t a, std::uint32_t b) const;
};
EdgeTable build_edge_table(const TriMesh& mesh, const char* what);

/// For each halfedge, the edge it belongs to.
std::vector<std::uint32_t> edge_of_halfedge(const EdgeTable& edges, std::size_t triangles);

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  /// Joins the sets; the smaller root becomes the root. False if already joined.
  bool unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a == b) return false;
    if (a < b)
      parent[b] = a;
    else
      parent[a] = b;
    return true;
  }
};

inline std::int32_t tag_coord(const VertexTag& t, int f) {
  return f == 0 ? t.i() : f == 1 ? t.j() : t.k();
}

/// True if the two vertices are edge vertices on a common lattice plane (a network edge).
inline bool on_common_plane(const VertexTag& a, const VertexTag& b) {
  if (!a.on_edge() || !b.on_edge()) return false;
  for (int f = 0; f < 3; ++f)
    if (f != a.axis() && f != b.axis() && tag_coord(a, f) == tag_coord(b, f)) return true;
  return false;
}

/// Cell patches: the triangles joined across their interior non-network edges (for a
/// marching cubes surface, the triangles of one cell's loop). patch[t] in [0, count),
/// numbered by first triangle.
struct Patches {
  std::vector<std::uint32_t> patch;
  std::uint32_t count = 0;
};
Patches build_patches(const IsoSurface& surface, const EdgeTable& edges);

/// Vertex adjacency (CSR, neighbours increasing) from the edge table.
struct Adjacency {
  std::vector<std::uint32_t> offset;
  std::vector<std::uint32_t> nbr;
  std::uint32_t degree(std::uint32_t v) const { return offset[v + 1] - offset[v]; }
};
Adjacency build_adjacency(const EdgeTable& edges, std::size_t vertices);

inline double distance(const Vec3& a, const Vec3& b) {
  const double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

}  // namespace isoparam::detail
