// The distributed extraction (distributed.hpp, docs/distributed.md): slabs of brick layers
// balanced by the bricks that may hold the surface, each rank's marching cubes over its
// cells and one ghost layer of cells below (so every triangle at an owned vertex is local),
// ownership by the lattice edge's lower end point, numbering by MPI_Exscan in the
// one-process order, ghost ids asked of their owners by key.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>

#include "collective.hpp"
#include "isoparam/brick_summary.hpp"
#include "isoparam/distributed.hpp"
#include "isoparam/error.hpp"

namespace isoparam {

using detail::collectively;
using detail::comm_rank;
using detail::comm_size;

int SlabPartition::owner(std::int64_t k) const {
  const auto it = std::upper_bound(z.begin(), z.end(), k);
  const auto r = static_cast<int>(it - z.begin()) - 1;
  return std::clamp(r, 0, ranks() - 1);
}

Box SlabPartition::extract_box(int r) const {
  const std::int64_t top_cell = region.hi[2] - 1;  // cells [lo, top_cell)
  const std::int64_t c0 = z[static_cast<std::size_t>(r)];
  const std::int64_t c1 = std::min(z[static_cast<std::size_t>(r) + 1], top_cell);
  if (c0 >= c1) return Box{};
  Box b = region;
  b.lo[2] = std::max(region.lo[2], c0 - 1);
  b.hi[2] = c1 + 1;
  return b;
}

namespace {

Box checked_region(const ScalarField& field, const Box& requested) {
  const Lattice& lat = field.lattice();
  const Box region = requested.empty() ? lat.box() : requested.intersect(lat.box());
  for (int a = 0; a < 3; ++a)
    if (region.size(a) < 2)
      throw InvalidInput("distributed extraction: the region " + region.to_string() + " of " +
                         field.describe() +
                         " is thinner than two lattice points along an axis (no cells)");
  return region;
}

}  // namespace

SlabPartition partition_slabs(MPI_Comm comm, const ScalarField& field, double tau,
                              const Box& requested, std::int64_t brick) {
  const int n = comm_size(comm), rank = comm_rank(comm);
  SlabPartition p;
  p.brick = brick;
  collectively(comm, [&] {
    if (brick < 2 || brick > 1024)
      throw InvalidInput("distributed extraction: brick must be in [2, 1024], got " +
                         std::to_string(brick));
    p.region = checked_region(field, requested);
  });
  const Box& region = p.region;
  const std::int64_t lo = region.lo[2], hi = region.hi[2];
  const std::int64_t layers = (hi - 1 - lo + brick - 1) / brick;
  // Each rank summarizes an equal share of the layers; the counts are gathered by all.
  const std::int64_t la = layers * rank / n, lb = layers * (rank + 1) / n;
  std::vector<std::uint64_t> mine(static_cast<std::size_t>(lb - la), 0);
  collectively(comm, [&] {
    if (la == lb) return;
    McOptions m;
    m.brick = brick;
    m.region = region;
    m.region.lo[2] = lo + la * brick;
    m.region.hi[2] = std::min(lo + lb * brick, hi - 1) + 1;
    const BrickSummary s = BrickSummary::of(field, m);
    const std::size_t per_layer = s.bricks() / mine.size();
    for (std::size_t id = 0; id < s.bricks(); ++id)
      if (s.may_cross(id, tau)) ++mine[id / per_layer];
  });
  std::vector<int> counts(static_cast<std::size_t>(n)), offsets(static_cast<std::size_t>(n));
  for (int r = 0; r < n; ++r) {
    offsets[static_cast<std::size_t>(r)] = static_cast<int>(layers * r / n);
    counts[static_cast<std::size_t>(r)] = static_cast<int>(layers * (r + 1) / n - layers * r / n);
  }
  p.layer_bricks.resize(static_cast<std::size_t>(layers));
  MPI_Allgatherv(mine.data(), static_cast<int>(mine.size()), MPI_UINT64_T, p.layer_bricks.data(),
                 counts.data(), offsets.data(), MPI_UINT64_T, comm);
  // Cut the layers where the prefix sum of crossing bricks passes r / n of the total (an
  // even cut of the layers when nothing crosses).
  std::vector<std::uint64_t> w = p.layer_bricks;
  std::uint64_t total = std::accumulate(w.begin(), w.end(), std::uint64_t{0});
  if (total == 0) {
    std::fill(w.begin(), w.end(), 1);
    total = static_cast<std::uint64_t>(layers);
  }
  p.z.assign(static_cast<std::size_t>(n) + 1, hi);
  p.z[0] = lo;
  std::uint64_t prefix = 0;
  std::int64_t L = 0;
  for (int r = 1; r < n; ++r) {
    while (L < layers && prefix * static_cast<std::uint64_t>(n) < total * static_cast<std::uint64_t>(r))
      prefix += w[static_cast<std::size_t>(L++)];
    p.z[static_cast<std::size_t>(r)] = L >= layers ? hi : lo + L * brick;
  }
  return p;
}

namespace {

using Key = std::tuple<std::int32_t, std::int32_t, std::int32_t, int>;  // k, j, i, kind
Key key_of(const VertexTag& t) { return {t.k(), t.j(), t.i(), static_cast<int>(t.kind())}; }

// The one-process order: brick (of the point owning the edge, or of the cell), then edge
// vertices by (z, y, x, axis), then cell vertices by cell (marching_cubes.cpp).
struct GlobalOrder {
  Box region;
  std::int64_t b;
  Index3 nb;
  GlobalOrder(const Box& r, std::int64_t brick) : region(r), b(brick) {
    for (int a = 0; a < 3; ++a) nb[a] = (r.size(a) - 1 + b - 1) / b;
  }
  std::int64_t brick_of(std::int64_t i, std::int64_t j, std::int64_t k) const {
    const std::int64_t p[3] = {i, j, k};
    std::int64_t id[3];
    for (int a = 0; a < 3; ++a) id[a] = std::min((p[a] - region.lo[a]) / b, nb[a] - 1);
    return id[0] + nb[0] * (id[1] + nb[1] * id[2]);
  }
  auto vertex_key(const VertexTag& t) const {
    return std::make_tuple(brick_of(t.i(), t.j(), t.k()), t.kind() == VertexKind::Cell, t.k(), t.j(), t.i(),
                           static_cast<int>(t.kind()));
  }
};

}  // namespace

void DistributedSurface::exchange_bytes(MPI_Comm comm, void* per_vertex, std::size_t size) {
  const int n = comm_size(comm);
  auto* base = static_cast<unsigned char*>(per_vertex);
  std::vector<int> scount(static_cast<std::size_t>(n)), soff(static_cast<std::size_t>(n)),
      rcount(static_cast<std::size_t>(n)), roff(static_cast<std::size_t>(n));
  std::vector<unsigned char> sbuf, rbuf;
  std::size_t st = 0, rt = 0;
  for (int p = 0; p < n; ++p) {
    const auto& s = served[static_cast<std::size_t>(p)];
    const auto& a = asked[static_cast<std::size_t>(p)];
    soff[static_cast<std::size_t>(p)] = static_cast<int>(st);
    scount[static_cast<std::size_t>(p)] = static_cast<int>(s.size() * size);
    roff[static_cast<std::size_t>(p)] = static_cast<int>(rt);
    rcount[static_cast<std::size_t>(p)] = static_cast<int>(a.size() * size);
    st += s.size() * size;
    rt += a.size() * size;
  }
  sbuf.resize(st);
  rbuf.resize(rt);
  for (int p = 0; p < n; ++p) {
    unsigned char* o = sbuf.data() + soff[static_cast<std::size_t>(p)];
    for (std::uint32_t v : served[static_cast<std::size_t>(p)]) {
      std::memcpy(o, base + std::size_t{v} * size, size);
      o += size;
    }
  }
  MPI_Alltoallv(sbuf.data(), scount.data(), soff.data(), MPI_BYTE, rbuf.data(), rcount.data(),
                roff.data(), MPI_BYTE, comm);
  for (int p = 0; p < n; ++p) {
    const unsigned char* i = rbuf.data() + roff[static_cast<std::size_t>(p)];
    for (std::uint32_t v : asked[static_cast<std::size_t>(p)]) {
      std::memcpy(base + std::size_t{v} * size, i, size);
      i += size;
    }
  }
  bytes_sent += st;
}

DistributedSurface extract_distributed(MPI_Comm comm, const ScalarField& field, double tau,
                                       const McOptions& opt) {
  const int n = comm_size(comm), rank = comm_rank(comm);
  DistributedSurface d;
  d.rank = rank;
  collectively(comm, [&] {
    opt.validate();
    if (!std::isfinite(tau)) throw InvalidInput("marching cubes: isovalue is not finite");
  });
  d.partition = partition_slabs(comm, field, tau, opt.region, opt.brick);
  const SlabPartition& part = d.partition;
  const std::int64_t z0 = part.z[static_cast<std::size_t>(rank)];
  const std::int64_t z1 = part.z[static_cast<std::size_t>(rank) + 1];
  const GlobalOrder order(part.region, part.brick);

  IsoSurface loc;
  collectively(comm, [&] {
    const Box box = part.extract_box(rank);
    if (box.empty()) {
      loc.lattice = field.lattice();
      loc.iso = tau;
      return;
    }
    McOptions m = opt;
    m.region = box;
    loc = extract_isosurface(field, tau, m);
  });

  // Owned vertices (lower end point, or cell, in [z0, z1)) in the global order, then ghosts
  // by key; owned triangles (cell layer in [z0, z1)) in the global order, then the rest.
  const std::size_t nl = loc.tags.size();
  std::vector<std::uint32_t> owned, ghosts;
  for (std::uint32_t v = 0; v < nl; ++v) {
    const std::int64_t k = loc.tags[v].k();
    (k >= z0 && k < z1 ? owned : ghosts).push_back(v);
  }
  std::sort(owned.begin(), owned.end(), [&](std::uint32_t a, std::uint32_t b) {
    return order.vertex_key(loc.tags[a]) < order.vertex_key(loc.tags[b]);
  });
  std::sort(ghosts.begin(), ghosts.end(), [&](std::uint32_t a, std::uint32_t b) {
    return key_of(loc.tags[a]) < key_of(loc.tags[b]);
  });
  std::vector<std::uint32_t> new_id(nl);
  d.local.lattice = loc.lattice;
  d.local.iso = tau;
  d.local.mesh.positions.reserve(nl);
  d.local.tags.reserve(nl);
  for (const auto* list : {&owned, &ghosts})
    for (std::uint32_t v : *list) {
      new_id[v] = static_cast<std::uint32_t>(d.local.tags.size());
      d.local.tags.push_back(loc.tags[v]);
      d.local.mesh.positions.push_back(loc.mesh.positions[v]);
    }
  d.owned_vertices = static_cast<std::uint32_t>(owned.size());
  // A triangle's cell is the smallest (i, j, k) over its vertices' tags (an edge vertex on
  // an axis-a edge names the cell's own index along a and either index across it).
  struct TriKey {
    std::int64_t brick, k, j, i;
    std::uint32_t index;
  };
  std::vector<TriKey> own_tris, ghost_tris;
  for (std::uint32_t t = 0; t < loc.mesh.triangles.size(); ++t) {
    const Triangle& tr = loc.mesh.triangles[t];
    std::int64_t c[3] = {INT64_MAX, INT64_MAX, INT64_MAX};
    for (std::uint32_t v : tr) {
      const VertexTag& g = loc.tags[v];
      c[0] = std::min<std::int64_t>(c[0], g.i());
      c[1] = std::min<std::int64_t>(c[1], g.j());
      c[2] = std::min<std::int64_t>(c[2], g.k());
    }
    const TriKey key{order.brick_of(c[0], c[1], c[2]), c[2], c[1], c[0], t};
    (c[2] >= z0 ? own_tris : ghost_tris).push_back(key);
  }
  std::stable_sort(own_tris.begin(), own_tris.end(), [](const TriKey& a, const TriKey& b) {
    return std::tie(a.brick, a.k, a.j, a.i) < std::tie(b.brick, b.k, b.j, b.i);
  });
  d.local.mesh.triangles.reserve(loc.mesh.triangles.size());
  for (const auto* list : {&own_tris, &ghost_tris})
    for (const TriKey& k : *list) {
      const Triangle& tr = loc.mesh.triangles[k.index];
      d.local.mesh.triangles.push_back({new_id[tr[0]], new_id[tr[1]], new_id[tr[2]]});
    }
  d.owned_triangles = static_cast<std::uint32_t>(own_tris.size());
  loc = IsoSurface{};

  // Numbering by exclusive scans.
  std::uint64_t counts[2] = {d.owned_vertices, d.owned_triangles}, offs[2] = {0, 0}, tot[2];
  MPI_Exscan(counts, offs, 2, MPI_UINT64_T, MPI_SUM, comm);
  if (rank == 0) offs[0] = offs[1] = 0;  // MPI_Exscan leaves rank 0's undefined
  MPI_Allreduce(counts, tot, 2, MPI_UINT64_T, MPI_SUM, comm);
  d.vertex_offset = offs[0];
  d.triangle_offset = offs[1];
  d.global_vertices = tot[0];
  d.global_triangles = tot[1];
  if (tot[0] > std::numeric_limits<std::uint32_t>::max())
    throw InvalidInput(field.describe() + ": surface has " + std::to_string(tot[0]) +
                       " vertices, more than 32-bit vertex ids allow; extract a sub-box "
                       "(McOptions::region)");
  d.global_id.assign(d.local.tags.size(), 0);
  for (std::uint32_t v = 0; v < d.owned_vertices; ++v) d.global_id[v] = d.vertex_offset + v;

  // Ghost ids by key from their owners: keys out, ids back (one message each way per peer).
  d.asked.assign(static_cast<std::size_t>(n), {});
  d.served.assign(static_cast<std::size_t>(n), {});
  d.ghost_owner.resize(ghosts.size());
  for (std::uint32_t g = 0; g < ghosts.size(); ++g) {
    const std::uint32_t v = d.owned_vertices + g;
    const int o = part.owner(d.local.tags[v].k());
    d.ghost_owner[g] = o;
    d.asked[static_cast<std::size_t>(o)].push_back(v);
  }
  std::vector<int> ask_n(static_cast<std::size_t>(n)), serve_n(static_cast<std::size_t>(n));
  for (int p = 0; p < n; ++p)
    ask_n[static_cast<std::size_t>(p)] = static_cast<int>(d.asked[static_cast<std::size_t>(p)].size());
  MPI_Alltoall(ask_n.data(), 1, MPI_INT, serve_n.data(), 1, MPI_INT, comm);
  std::vector<int> so(static_cast<std::size_t>(n)), sc(static_cast<std::size_t>(n)),
      ro(static_cast<std::size_t>(n)), rc(static_cast<std::size_t>(n));
  std::vector<VertexTag> out_keys, in_keys;
  for (int p = 0, s = 0, r = 0; p < n; ++p) {
    const auto P = static_cast<std::size_t>(p);
    so[P] = s * static_cast<int>(sizeof(VertexTag));
    sc[P] = ask_n[P] * static_cast<int>(sizeof(VertexTag));
    ro[P] = r * static_cast<int>(sizeof(VertexTag));
    rc[P] = serve_n[P] * static_cast<int>(sizeof(VertexTag));
    s += ask_n[P];
    r += serve_n[P];
    for (std::uint32_t v : d.asked[P]) out_keys.push_back(d.local.tags[v]);
  }
  in_keys.resize(static_cast<std::size_t>(std::accumulate(serve_n.begin(), serve_n.end(), 0)));
  MPI_Alltoallv(out_keys.data(), sc.data(), so.data(), MPI_BYTE, in_keys.data(), rc.data(),
                ro.data(), MPI_BYTE, comm);
  d.bytes_sent += out_keys.size() * sizeof(VertexTag);
  // The owner looks the keys up among its owned vertices.
  std::vector<std::uint32_t> by_key(d.owned_vertices);
  std::iota(by_key.begin(), by_key.end(), 0u);
  std::sort(by_key.begin(), by_key.end(), [&](std::uint32_t a, std::uint32_t b) {
    return key_of(d.local.tags[a]) < key_of(d.local.tags[b]);
  });
  std::uint64_t missing = 0;
  VertexTag first_missing{};
  for (int p = 0, r = 0; p < n; ++p) {
    const auto P = static_cast<std::size_t>(p);
    for (int q = 0; q < serve_n[P]; ++q, ++r) {
      const VertexTag& t = in_keys[static_cast<std::size_t>(r)];
      const auto it = std::lower_bound(by_key.begin(), by_key.end(), t,
                                       [&](std::uint32_t a, const VertexTag& key) {
                                         return key_of(d.local.tags[a]) < key_of(key);
                                       });
      if (it == by_key.end() || !(d.local.tags[*it] == t)) {
        if (missing++ == 0) first_missing = t;
        d.served[P].push_back(0);
      } else {
        d.served[P].push_back(*it);
      }
    }
  }
  collectively(comm, [&] {
    if (missing)
      throw std::logic_error(
          "distributed extraction: rank " + std::to_string(rank) + " was asked for " +
          std::to_string(missing) + " vertices it does not have (the first at " +
          std::to_string(first_missing.i()) + "," + std::to_string(first_missing.j()) + "," +
          std::to_string(first_missing.k()) + " kind " +
          std::to_string(static_cast<int>(first_missing.kind())) +
          "): the field gave different values to different ranks");
  });
  d.exchange(comm, d.global_id);

  // Statistics of the whole surface: owned vertices, and the cells of owned triangles.
  std::uint64_t st[3] = {0, 0, 0}, gs[3];
  for (std::uint32_t v = 0; v < d.owned_vertices; ++v)
    ++st[d.local.tags[v].on_edge() ? 0 : 1];
  for (std::size_t t = 0; t < own_tris.size(); ++t)
    if (t == 0 || std::tie(own_tris[t].k, own_tris[t].j, own_tris[t].i) !=
                      std::tie(own_tris[t - 1].k, own_tris[t - 1].j, own_tris[t - 1].i))
      ++st[2];
  MPI_Allreduce(st, gs, 3, MPI_UINT64_T, MPI_SUM, comm);
  d.stats.edge_vertices = gs[0];
  d.stats.cell_vertices = gs[1];
  d.stats.active_cells = gs[2];
  const Box& R = part.region;
  d.stats.cells = static_cast<std::uint64_t>((R.size(0) - 1) * (R.size(1) - 1) * (R.size(2) - 1));
  d.stats.bricks = static_cast<std::uint64_t>(order.nb[0] * order.nb[1] * order.nb[2]);
  d.local.stats = d.stats;
  return d;
}

IsoSurface gather_surface(MPI_Comm comm, DistributedSurface& d, int root) {
  MeshArray<Vec3> pos(d.local.mesh.positions.begin(),
                      d.local.mesh.positions.begin() + d.owned_vertices);
  MeshArray<VertexTag> tags(d.local.tags.begin(), d.local.tags.begin() + d.owned_vertices);
  MeshArray<Triangle> tris(d.owned_triangles);  // every element written below
  for (std::uint32_t t = 0; t < d.owned_triangles; ++t)
    for (int c = 0; c < 3; ++c)
      tris[t][c] = static_cast<std::uint32_t>(d.global_id[d.local.mesh.triangles[t][c]]);
  IsoSurface s;
  s.mesh.positions = detail::gather_all(comm, pos, root, &d.bytes_sent);
  s.tags = detail::gather_all(comm, tags, root, &d.bytes_sent);
  s.mesh.triangles = detail::gather_all(comm, tris, root, &d.bytes_sent);
  if (detail::comm_rank(comm) == root) {
    s.lattice = d.local.lattice;
    s.iso = d.local.iso;
    s.stats = d.stats;
  }
  return s;
}

}  // namespace isoparam
