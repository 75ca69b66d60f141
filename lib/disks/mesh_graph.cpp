// Internal mesh graph helpers of the disks stage (detail/mesh_graph.hpp).
#include "detail/mesh_graph.hpp"

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <string>
#include <utility>

#include "isoparam/error.hpp"

namespace isoparam::detail {

std::uint32_t EdgeTable::find(std::uint32_t a, std::uint32_t b) const {
  const std::uint64_t k = edge_key(a, b);
  const auto it = std::lower_bound(keys.begin(), keys.end(), k);
  if (it == keys.end() || *it != k) return kNil;
  return static_cast<std::uint32_t>(it - keys.begin());
}

EdgeTable build_edge_table(const TriMesh& mesh, const char* what) {
  const std::size_t nt = mesh.num_triangles();
  const std::size_t nv = mesh.num_vertices();
  if (nv >= kNil) throw InvalidInput(std::string(what) + ": too many vertices (at most 2^32 - 2)");
  if (nt > (std::size_t{kNil} - 1) / 3)
    throw InvalidInput(std::string(what) + ": too many triangles (at most (2^32 - 2) / 3)");
  std::vector<std::pair<std::uint64_t, std::uint32_t>> occ(nt * 3);
  for (std::size_t t = 0; t < nt; ++t) {
    const Triangle& tri = mesh.triangles[t];
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t a = tri[static_cast<std::size_t>(c)];
      const std::uint32_t b = tri[static_cast<std::size_t>((c + 1) % 3)];
      if (a >= nv || b >= nv)
        throw InvalidInput(std::string(what) + ": triangle " + std::to_string(t) +
                           " refers to vertex " + std::to_string(std::max(a, b)) + " of " +
                           std::to_string(nv));
      if (a == b)
        throw InvalidInput(std::string(what) + ": triangle " + std::to_string(t) +
                           " has a repeated vertex (" + std::to_string(a) +
                           "); remove degenerate triangles first");
      occ[t * 3 + static_cast<std::size_t>(c)] = {
          edge_key(a, b), static_cast<std::uint32_t>(t * 3 + static_cast<std::size_t>(c))};
    }
  }
  tbb::parallel_sort(occ.begin(), occ.end());
  EdgeTable e;
  e.halfedges.resize(occ.size());
  e.offset.push_back(0);
  for (std::size_t i = 0; i < occ.size(); ++i) {
    if (i == 0 || occ[i].first != occ[i - 1].first) {
      if (i) e.offset.push_back(static_cast<std::uint32_t>(i));
      e.keys.push_back(occ[i].first);
    }
    e.halfedges[i] = occ[i].second;
  }
  e.offset.push_back(static_cast<std::uint32_t>(occ.size()));
  if (occ.empty()) e.offset.assign(1, 0);
  return e;
}

std::vector<std::uint32_t> edge_of_halfedge(const EdgeTable& edges, std::size_t triangles) {
  std::vector<std::uint32_t> out(triangles * 3, kNil);
  for (std::size_t e = 0; e < edges.size(); ++e)
    for (std::uint32_t i = 0; i < edges.count(e); ++i)
      out[edges.halfedge(e, i)] = static_cast<std::uint32_t>(e);
  return out;
}

Patches build_patches(const IsoSurface& surface, const EdgeTable& edges) {
  const std::size_t nt = surface.mesh.num_triangles();
  UnionFind uf(nt);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (edges.count(e) != 2) continue;
    const std::uint32_t a = key_lo(edges.keys[e]), b = key_hi(edges.keys[e]);
    if (on_common_plane(surface.tags[a], surface.tags[b])) continue;
    uf.unite(edges.halfedge(e, 0) / 3, edges.halfedge(e, 1) / 3);
  }
  Patches p;
  p.patch.assign(nt, kNil);
  for (std::size_t t = 0; t < nt; ++t) {
    const std::uint32_t r = uf.find(static_cast<std::uint32_t>(t));
    if (p.patch[r] == kNil) p.patch[r] = p.count++;
    p.patch[t] = p.patch[r];
  }
  return p;
}

Adjacency build_adjacency(const EdgeTable& edges, std::size_t vertices) {
  Adjacency a;
  a.offset.assign(vertices + 1, 0);
  for (const std::uint64_t k : edges.keys) {
    ++a.offset[key_lo(k) + 1];
    ++a.offset[key_hi(k) + 1];
  }
  for (std::size_t v = 0; v < vertices; ++v) a.offset[v + 1] += a.offset[v];
  a.nbr.resize(a.offset[vertices]);
  std::vector<std::uint32_t> fill(a.offset.begin(), a.offset.end() - 1);
  // Keys are sorted by (lo, hi): each vertex receives its neighbours in increasing order
  // within each of the two passes; sort each row once to merge them.
  for (const std::uint64_t k : edges.keys) {
    a.nbr[fill[key_lo(k)]++] = key_hi(k);
    a.nbr[fill[key_hi(k)]++] = key_lo(k);
  }
  for (std::size_t v = 0; v < vertices; ++v)
    std::sort(a.nbr.begin() + a.offset[v], a.nbr.begin() + a.offset[v + 1]);
  return a;
}

}  // namespace isoparam::detail
