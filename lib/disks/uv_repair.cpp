// Local repair of a chart's uv map (disks.hpp: relax_uv): the vertices near some triangles
// placed at the mean of their mesh neighbours, the rest held fixed.
//
// The repaired vertices solve a small Dirichlet problem for the uniform graph Laplacian of
// the triangulation (every row a convex combination with positive weights), by
// Gauss-Seidel sweeps in increasing vertex order from the current positions: serial, so
// the result does not depend on threads. Sweeps stop when no coordinate moves by more than
// 1e-15 of the chart's uv extent, or after a sweep budget that grows with the ring count.
#include <algorithm>
#include <cmath>
#include <string>

#include "detail/mesh_graph.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"

namespace isoparam {

std::uint64_t relax_uv(const TriMesh& mesh, std::span<Vec2> uv,
                       std::span<const std::uint32_t> triangles, std::uint32_t rings) {
  const std::size_t nv = mesh.num_vertices();
  if (uv.size() != nv)
    throw InvalidInput("relax_uv: " + std::to_string(uv.size()) + " uv points for " +
                       std::to_string(nv) + " vertices");
  const detail::EdgeTable table = detail::build_edge_table(mesh, "relax_uv");
  const detail::Adjacency adj = detail::build_adjacency(table, nv);
  std::vector<std::uint8_t> fixed(nv, 0);
  for (std::size_t e = 0; e < table.size(); ++e)
    if (table.count(e) == 1) fixed[detail::key_lo(table.keys[e])] = fixed[detail::key_hi(table.keys[e])] = 1;
  // The vertices within `rings` rings of the triangles (breadth-first over mesh edges).
  std::vector<std::uint32_t> ring(nv, detail::kNil), frontier, free;
  for (const std::uint32_t t : triangles) {
    if (t >= mesh.num_triangles())
      throw InvalidInput("relax_uv: triangle " + std::to_string(t) + " is out of range");
    for (const std::uint32_t v : mesh.triangles[t])
      if (ring[v] == detail::kNil) {
        ring[v] = 0;
        frontier.push_back(v);
      }
  }
  for (std::uint32_t r = 1; r <= rings; ++r) {
    std::vector<std::uint32_t> next;
    for (const std::uint32_t v : frontier)
      for (std::uint32_t i = adj.offset[v]; i < adj.offset[v + 1]; ++i) {
        const std::uint32_t w = adj.nbr[i];
        if (ring[w] == detail::kNil) {
          ring[w] = r;
          next.push_back(w);
        }
      }
    frontier = std::move(next);
  }
  for (std::uint32_t v = 0; v < nv; ++v)
    if (ring[v] != detail::kNil && !fixed[v] && adj.degree(v) > 0) free.push_back(v);
  if (free.empty()) return 0;
  double lo[2] = {uv[0][0], uv[0][1]}, hi[2] = {uv[0][0], uv[0][1]};
  for (const Vec2& p : uv)
    for (int f = 0; f < 2; ++f) {
      lo[f] = std::min(lo[f], p[f]);
      hi[f] = std::max(hi[f], p[f]);
    }
  const double tol = 1e-15 * std::max({hi[0] - lo[0], hi[1] - lo[1], 1e-300});
  const std::uint64_t budget = 2000 + 400ull * (rings + 1) * (rings + 1);
  for (std::uint64_t sweep = 0; sweep < budget; ++sweep) {
    double moved = 0.0;
    for (const std::uint32_t v : free) {
      double s0 = 0.0, s1 = 0.0;
      for (std::uint32_t i = adj.offset[v]; i < adj.offset[v + 1]; ++i) {
        s0 += uv[adj.nbr[i]][0];
        s1 += uv[adj.nbr[i]][1];
      }
      const double d = static_cast<double>(adj.degree(v));
      const Vec2 q{s0 / d, s1 / d};
      moved = std::max({moved, std::abs(q[0] - uv[v][0]), std::abs(q[1] - uv[v][1])});
      uv[v] = q;
    }
    if (moved <= tol) break;
  }
  return free.size();
}

}  // namespace isoparam
