// Splitting a surface into compact regions along its 4*-network (disks.hpp:
// partition_regions, cut_into_regions).
//
// The graph: nodes are the cell patches (the triangles of one cell's loop), joined across
// the network edges they share, each link as long as the distance between the two patches'
// area-weighted centroids. Seeds by farthest-point sampling (each new seed the patch
// farthest from all seeds so far, ties to the lower index), regions the geodesic Voronoi
// cells of the seeds: one Dijkstra per seed that only visits the patches it brings closer,
// so the whole run costs about (patches) log(patches) log(regions). A cell is connected
// (every patch is reached from its own seed through patches of the same cell), its border
// runs along network edges, and cutting along it keeps the network valid (disks.hpp).
#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <span>
#include <string>
#include <utility>

#include "detail/mesh_graph.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"

namespace isoparam {

using detail::kNil;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct PatchGraph {
  detail::Patches patches;
  std::vector<std::uint32_t> offset, nbr;  ///< CSR, neighbours increasing
  std::vector<double> len;
};

PatchGraph build_patch_graph(const IsoSurface& surface, const detail::EdgeTable& table) {
  const TriMesh& mesh = surface.mesh;
  PatchGraph g;
  g.patches = detail::build_patches(surface, table);
  const std::uint32_t np = g.patches.count;
  // Area-weighted centroids (a patch of zero area gets the mean of its triangle centroids).
  std::vector<Vec3> sum(np, Vec3{0, 0, 0}), plain(np, Vec3{0, 0, 0});
  std::vector<double> area(np, 0.0);
  std::vector<std::uint32_t> count(np, 0);
  for (std::size_t t = 0; t < mesh.num_triangles(); ++t) {
    const Triangle& tri = mesh.triangles[t];
    const Vec3& p = mesh.positions[tri[0]];
    const Vec3& q = mesh.positions[tri[1]];
    const Vec3& r = mesh.positions[tri[2]];
    const Vec3 u{q[0] - p[0], q[1] - p[1], q[2] - p[2]}, v{r[0] - p[0], r[1] - p[1], r[2] - p[2]};
    const double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2],
                 cz = u[0] * v[1] - u[1] * v[0];
    const double a = 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);
    const std::uint32_t pi = g.patches.patch[t];
    for (int f = 0; f < 3; ++f) {
      const double c = (p[f] + q[f] + r[f]) / 3.0;
      sum[pi][f] += a * c;
      plain[pi][f] += c;
    }
    area[pi] += a;
    ++count[pi];
  }
  std::vector<Vec3> centre(np);
  for (std::uint32_t p = 0; p < np; ++p)
    for (int f = 0; f < 3; ++f)
      centre[p][f] = area[p] > 0 ? sum[p][f] / area[p] : plain[p][f] / count[p];
  // Links across shared network edges (an edge between two triangles of different patches).
  std::vector<std::uint64_t> links;
  for (std::size_t e = 0; e < table.size(); ++e) {
    if (table.count(e) != 2) continue;
    const std::uint32_t a = g.patches.patch[table.halfedge(e, 0) / 3];
    const std::uint32_t b = g.patches.patch[table.halfedge(e, 1) / 3];
    if (a == b) continue;
    links.push_back((std::uint64_t{a} << 32) | b);
    links.push_back((std::uint64_t{b} << 32) | a);
  }
  std::sort(links.begin(), links.end());
  links.erase(std::unique(links.begin(), links.end()), links.end());
  g.offset.assign(np + 1, 0);
  for (const std::uint64_t k : links) ++g.offset[(k >> 32) + 1];
  for (std::uint32_t p = 0; p < np; ++p) g.offset[p + 1] += g.offset[p];
  g.nbr.resize(links.size());
  g.len.resize(links.size());
  for (std::size_t i = 0; i < links.size(); ++i) {
    const auto a = static_cast<std::uint32_t>(links[i] >> 32);
    const auto b = static_cast<std::uint32_t>(links[i] & 0xffffffffu);
    g.nbr[i] = b;
    g.len[i] = detail::distance(centre[a], centre[b]);
  }
  return g;
}

}  // namespace

RegionPartition partition_regions(const IsoSurface& surface, std::uint32_t regions,
                                  std::span<const std::uint32_t> seed_triangles) {
  if (regions < 1) throw InvalidInput("regions: ask for at least one region");
  if (surface.tags.size() != surface.mesh.num_vertices())
    throw InvalidInput("regions: the surface has " + std::to_string(surface.tags.size()) +
                       " tags for " + std::to_string(surface.mesh.num_vertices()) + " vertices");
  const detail::EdgeTable table = detail::build_edge_table(surface.mesh, "regions");
  const PatchGraph g = build_patch_graph(surface, table);
  const std::uint32_t np = g.patches.count;
  RegionPartition out;
  out.region.assign(surface.mesh.num_triangles(), 0);
  if (np == 0) return out;
  const std::uint32_t k = std::min(regions, np);
  // The given seeds first (their patches, each once), then farthest points.
  std::vector<std::uint32_t> given;
  for (const std::uint32_t t : seed_triangles) {
    if (t >= surface.mesh.num_triangles())
      throw InvalidInput("regions: seed triangle " + std::to_string(t) + " is out of range");
    const std::uint32_t pt = g.patches.patch[t];
    if (std::find(given.begin(), given.end(), pt) == given.end()) given.push_back(pt);
  }
  std::vector<double> dist(np, kInf);
  std::vector<std::uint32_t> owner(np, kNil);
  using Item = std::pair<double, std::uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> heap;
  std::uint32_t seed = given.empty() ? 0 : given[0];
  for (std::uint32_t r = 0; r < k; ++r) {
    out.seeds.push_back(seed);
    dist[seed] = 0.0;
    owner[seed] = r;
    heap.push({0.0, seed});
    while (!heap.empty()) {
      const auto [d, p] = heap.top();
      heap.pop();
      if (d > dist[p]) continue;
      for (std::uint32_t i = g.offset[p]; i < g.offset[p + 1]; ++i) {
        const std::uint32_t q = g.nbr[i];
        const double nd = d + g.len[i];
        if (nd < dist[q]) {
          dist[q] = nd;
          owner[q] = r;
          heap.push({nd, q});
        }
      }
    }
    if (r + 1 < given.size()) {
      seed = given[r + 1];
      if (dist[seed] == 0.0) break;
      continue;
    }
    // The next seed: the farthest patch (an unreached one first), ties to the lower index.
    std::uint32_t best = 0;
    for (std::uint32_t p = 1; p < np; ++p)
      if (dist[p] > dist[best]) best = p;
    if (dist[best] == 0.0) break;  // every patch is a seed
    seed = best;
  }
  out.count = static_cast<std::uint32_t>(out.seeds.size());
  for (std::size_t t = 0; t < out.region.size(); ++t)
    out.region[t] = owner[g.patches.patch[t]];
  // Border: edges between triangles of different regions (network edges by construction).
  for (std::size_t e = 0; e < table.size(); ++e) {
    if (table.count(e) != 2) continue;
    if (out.region[table.halfedge(e, 0) / 3] == out.region[table.halfedge(e, 1) / 3]) continue;
    const std::uint32_t a = detail::key_lo(table.keys[e]), b = detail::key_hi(table.keys[e]);
    out.border.push_back({a, b});
    out.border_length += detail::distance(surface.mesh.positions[a], surface.mesh.positions[b]);
  }
  return out;
}

CutSurface cut_into_regions(const IsoSurface& surface, std::uint32_t regions,
                            RegionPartition* partition,
                            std::span<const std::uint32_t> seed_triangles) {
  RegionPartition p = partition_regions(surface, regions, seed_triangles);
  CutSurface cs = cut_along_edges(surface, p.border);
  if (partition) *partition = std::move(p);
  return cs;
}

}  // namespace isoparam
