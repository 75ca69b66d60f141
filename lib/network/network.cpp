// The 4*-network builder and its Theorem 2 check (network.hpp).
//
// Build: a pass over the triangles (parallel over fixed blocks) puts every mesh edge whose
// two end points are edge vertices on a common lattice plane into a two-slot adjacency per
// vertex and plane, counting each entry (one occurrence: a boundary edge); walking it gives
// the lines, which are then ordered by (family, plane, first vertex). Nothing depends on
// the number of threads: a slot ends with the same neighbours and counts in any order, and
// the walk does not depend on the order of a slot's two entries.
#include "isoparam/network.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <numeric>
#include <span>
#include <sstream>
#include <stdexcept>

#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/error.hpp"

namespace isoparam {

namespace {

constexpr std::uint32_t kNone = kNoVertex;

const char* kind_name(VertexKind k) {
  switch (k) {
    case VertexKind::XEdge: return "x-edge";
    case VertexKind::YEdge: return "y-edge";
    case VertexKind::ZEdge: return "z-edge";
    case VertexKind::Cell: return "cell";
  }
  return "?";
}

std::string describe_vertex(std::uint32_t v, const VertexTag& t) {
  std::ostringstream s;
  s << "vertex " << v << " (" << kind_name(t.kind()) << " at " << t.i() << "," << t.j() << ","
    << t.k() << ")";
  return s.str();
}

const char* family_name(int f) { return f == 0 ? "x" : f == 1 ? "y" : "z"; }

/// Slot of plane family `family` in the vertex planes of an edge vertex with edge `axis`.
inline int slot_of(int axis, int family) { return family > axis ? family - 1 : family; }

inline std::int32_t tag_index(const VertexTag& t, int family) {
  return family == 0 ? t.i() : family == 1 ? t.j() : t.k();
}

/// Number of common planes of two edge vertices; the first one's family in `family`.
inline int common_planes(const VertexTag& a, const VertexTag& b, int& family) {
  int n = 0;
  for (int f = 0; f < 3; ++f) {
    if (f == a.axis() || f == b.axis()) continue;
    if (tag_index(a, f) == tag_index(b, f)) {
      if (n == 0) family = f;
      ++n;
    }
  }
  return n;
}

inline std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (std::uint64_t{a} << 32) | b;
}

}  // namespace

std::array<LatticePlane, 2> vertex_planes(const VertexTag& t) {
  switch (t.kind()) {
    case VertexKind::XEdge: return {LatticePlane{1, t.j()}, LatticePlane{2, t.k()}};
    case VertexKind::YEdge: return {LatticePlane{0, t.i()}, LatticePlane{2, t.k()}};
    case VertexKind::ZEdge: return {LatticePlane{0, t.i()}, LatticePlane{1, t.j()}};
    case VertexKind::Cell: break;
  }
  throw InvalidInput("vertex_planes: a cell vertex (cell " + std::to_string(t.i()) + "," +
                     std::to_string(t.j()) + "," + std::to_string(t.k()) +
                     ") lies on no lattice plane");
}

FourStarNetwork build_network(const IsoSurface& surface) {
  return build_network(surface, ProgressHook{});
}

FourStarNetwork build_network(const IsoSurface& surface, const ProgressHook& hook) {
  Progress mon(hook);
  const TriMesh& mesh = surface.mesh;
  const auto& tags = surface.tags;
  if (tags.size() != mesh.num_vertices())
    throw InvalidInput("build_network: the surface has " + std::to_string(mesh.num_vertices()) +
                       " vertices but " + std::to_string(tags.size()) +
                       " vertex tags; the tags must come from the same extraction");
  if (mesh.num_vertices() >= kNone)
    throw InvalidInput("build_network: more than 2^32 - 2 vertices");
  const auto nv = static_cast<std::uint32_t>(mesh.num_vertices());

  // 1. The network's edges straight from the triangles into a two-slot adjacency per
  //    (vertex, plane slot), counting each entry's occurrences (an edge seen once is a
  //    boundary edge): parallel over fixed blocks of triangles, each entry claimed by a
  //    compare-and-swap. What ends in the slots does not depend on the order of the
  //    triangles (the set of a slot's neighbours and their counts; a slot's first entry is
  //    filled first, so a one-neighbour slot holds it first), nor do the lines walked below
  //    on the order of a slot's two entries (an open line leaves its end by its one
  //    neighbour, a closed one heads to the smaller, then each step takes the entry that is
  //    not the previous vertex). Bad input is reported as a serial loop in triangle order
  //    would: the first bad triangle, else, where a slot would take a third neighbour, the
  //    serial loop below is run to name the first. Profile (1e6-vertex relief, one thread):
  //    the keys this replaced (one per edge occurrence, 32 MB, emitted by a count pass and a
  //    fill pass over the triangles, then read by one serial loop) were half of the build.
  constexpr std::size_t kTriBlock = 1 << 14;
  const std::size_t nt = mesh.num_triangles();
  const std::size_t nblocks = (nt + kTriBlock - 1) / kTriBlock;
  // Per triangle edge: 0 not a network edge, 1 a network edge (its family in `family`),
  // 2 an index out of range, 3 an edge along one lattice line.
  auto classify = [&](const Triangle& tri, int e, int& family) -> int {
    const std::uint32_t a = tri[e], b = tri[(e + 1) % 3];
    if (a >= nv || b >= nv) return 2;
    if (a == b || !tags[a].on_edge() || !tags[b].on_edge()) return 0;
    const int n = common_planes(tags[a], tags[b], family);
    return n == 0 ? 0 : n == 2 ? 3 : 1;
  };
  FourStarNetwork net;
  net.num_vertices = nv;
  // The per-vertex arrays are backed by all threads before their serial fills (the first
  // touch of fresh small pages was most of those fills, as in the assembly of (6)).
  std::vector<std::array<std::uint32_t, 4>> adj;
  std::vector<std::array<std::uint8_t, 4>> seen;  // 2: the entry was seen twice or more
  detail::reserve_backed(adj, nv);
  detail::reserve_backed(seen, nv);
  adj.assign(nv, {kNone, kNone, kNone, kNone});
  seen.assign(nv, {0, 0, 0, 0});
  // Adds w to (v, slot) from any thread; false where the slot holds two others. An entry
  // is claimed by one compare-and-swap (its first occurrence); a later occurrence marks it
  // seen twice by a plain store of 2 (whoever stores it, the same value), so an entry's
  // count 0 means seen once. One locked instruction per entry, not per occurrence.
  auto add_shared = [&](std::uint32_t v, int slot, std::uint32_t w) {
    for (const int k : {2 * slot, 2 * slot + 1}) {
      std::atomic_ref<std::uint32_t> entry(adj[v][static_cast<std::size_t>(k)]);
      std::uint32_t cur = entry.load(std::memory_order_relaxed);
      if (cur == kNone && entry.compare_exchange_strong(cur, w, std::memory_order_relaxed))
        return true;
      if (cur != w) continue;
      std::atomic_ref<std::uint8_t>(seen[v][static_cast<std::size_t>(k)])
          .store(2, std::memory_order_relaxed);
      return true;
    }
    return false;
  };
  std::vector<std::size_t> block_error(nblocks, nt);  // first bad triangle of the block
  std::atomic<bool> overfull{false};
  tbb::parallel_for(std::size_t{0}, nblocks, [&](std::size_t blk) {
    mon.report("network", 0.5 * static_cast<double>(blk) / static_cast<double>(nblocks));
    const std::size_t t1 = std::min(nt, (blk + 1) * kTriBlock);
    bool full = false;
    for (std::size_t t = blk * kTriBlock; t < t1; ++t) {
      const Triangle& tri = mesh.triangles[t];
      for (int e = 0; e < 3; ++e) {
        int family = 0;
        const int c = classify(tri, e, family);
        if (c >= 2) {
          block_error[blk] = t;
          return;
        }
        if (c == 0 || full) continue;
        std::uint32_t a = tri[e], b = tri[(e + 1) % 3];
        if (a > b) std::swap(a, b);
        if (!add_shared(a, slot_of(tags[a].axis(), family), b) ||
            !add_shared(b, slot_of(tags[b].axis(), family), a))
          full = true;  // keep classifying: a bad triangle is reported first
      }
    }
    if (full) overfull.store(true, std::memory_order_relaxed);
  });
  for (std::size_t blk = 0; blk < nblocks; ++blk) {
    const std::size_t t = block_error[blk];
    if (t == nt) continue;
    const Triangle& tri = mesh.triangles[t];
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = tri[e], b = tri[(e + 1) % 3];
      int family = 0;
      const int c = classify(tri, e, family);
      if (c == 2)
        throw InvalidInput("build_network: triangle " + std::to_string(t) +
                           " refers to vertex " + std::to_string(std::max(a, b)) + " of " +
                           std::to_string(nv));
      if (c == 3)
        throw InvalidInput("build_network: the mesh edge from " + describe_vertex(a, tags[a]) +
                           " to " + describe_vertex(b, tags[b]) +
                           " joins two vertices of one lattice line; marching cubes never "
                           "produces such an edge (the tags do not match the mesh?)");
    }
  }
  if (overfull.load()) {
    // Some slot has three neighbours: the serial loop in triangle order names the first.
    std::fill(adj.begin(), adj.end(), std::array<std::uint32_t, 4>{kNone, kNone, kNone, kNone});
    auto add = [&](std::uint32_t v, int slot, std::uint32_t w, int family) {
      auto& en = adj[v];
      for (const int k : {2 * slot, 2 * slot + 1})
        if (en[k] == w) return;
      if (en[2 * slot] == kNone) {
        en[2 * slot] = w;
      } else if (en[2 * slot + 1] == kNone) {
        en[2 * slot + 1] = w;
      } else {
        throw InvalidInput(
            "build_network: " + describe_vertex(v, tags[v]) +
            " has more than two network neighbours in the plane " + family_name(family) +
            " = " + std::to_string(tag_index(tags[v], family)) + " (" +
            std::to_string(en[2 * slot]) + ", " + std::to_string(en[2 * slot + 1]) + ", " +
            std::to_string(w) +
            "); the surface is not a marching cubes surface with the 4*-network "
            "property (non-manifold, or an edge lying in a voxel face)");
      }
    };
    for (std::size_t t = 0; t < nt; ++t)
      for (int e = 0; e < 3; ++e) {
        int family = 0;
        if (classify(mesh.triangles[t], e, family) != 1) continue;
        std::uint32_t a = mesh.triangles[t][e], b = mesh.triangles[t][(e + 1) % 3];
        if (a > b) std::swap(a, b);
        add(a, slot_of(tags[a].axis(), family), b, family);
        add(b, slot_of(tags[b].axis(), family), a, family);
      }
    throw std::logic_error("build_network: a slot overflowed in parallel but not in order");
  }
  // Each distinct edge once, from its smaller end (counts summed over fixed blocks of
  // vertices); a vertex is on the boundary where one of its edges was seen once (both
  // ends of an edge count the same occurrences).
  net.on_boundary.resize(nv);
  std::array<std::uint64_t, 3> on_axis{0, 0, 0};
  {
    constexpr std::size_t kVertBlock = 1 << 14;
    const std::size_t vblocks = (std::size_t{nv} + kVertBlock - 1) / kVertBlock;
    // Per block: edges, boundary edges, and edge vertices by axis (a family's lines hold
    // at most the edge vertices off its axis: their lists are reserved to that).
    std::vector<std::array<std::uint64_t, 5>> edges(vblocks, {0, 0, 0, 0, 0});
    tbb::parallel_for(std::size_t{0}, vblocks, [&](std::size_t blk) {
      const std::uint32_t v1 = static_cast<std::uint32_t>(
          std::min<std::size_t>(nv, (blk + 1) * kVertBlock));
      std::uint64_t all = 0, boundary = 0;
      std::array<std::uint64_t, 3> axes{0, 0, 0};
      for (auto v = static_cast<std::uint32_t>(blk * kVertBlock); v < v1; ++v) {
        if (tags[v].on_edge()) ++axes[static_cast<std::size_t>(tags[v].axis())];
        std::uint8_t on = 0;
        for (std::size_t k = 0; k < 4; ++k) {
          const std::uint32_t w = adj[v][k];
          if (w == kNone) continue;
          const bool once = seen[v][k] == 0;
          on |= once ? 1 : 0;
          if (w < v) continue;
          ++all;
          if (once) ++boundary;
        }
        net.on_boundary[v] = on;
      }
      edges[blk] = {all, boundary, axes[0], axes[1], axes[2]};
    });
    for (const auto& e : edges) {
      net.network_edges += e[0];
      net.boundary_edges += e[1];
      for (std::size_t f = 0; f < 3; ++f) on_axis[f] += e[2 + f];
    }
  }
  seen = {};
  mon.report("network", 0.7);

  // 3. Walk the lines: open ones from their ends first, then the closed ones. The three
  //    plane families are walked concurrently, each into its own lists: a (vertex, slot)
  //    belongs to one family, and within a family the walk order is the serial one. The
  //    lines are sorted below, so the result is the serial walk's. Profile (1e6-vertex
  //    relief): the serial walk's scattered reads were the largest part of the build.
  struct LineRec {
    std::uint8_t family;
    std::int32_t plane;
    std::uint8_t closed;
    std::uint32_t begin, size;
  };
  std::vector<std::uint8_t> visited(std::size_t{nv} * 2, 0);
  auto degree = [&](std::uint32_t v, int s) {
    return (adj[v][2 * s] != kNone ? 1 : 0) + (adj[v][2 * s + 1] != kNone ? 1 : 0);
  };
  std::array<std::vector<LineRec>, 3> family_recs;
  // Mapped blocks of their own (2.4 and 3.0 MB on the 1e6 Example 1), unmapped when freed:
  // from malloc, a worker thread's two went to its arena, whose top glibc keeps resident
  // (below its trim threshold, which grows with the big blocks freed before), 5 B per
  // vertex of flatten's peak at the solve long after the network is gone.
  using Verts = std::vector<std::uint32_t, detail::LargeAllocator<std::uint32_t>>;
  std::array<Verts, 3> family_verts;
  tbb::parallel_for(0, 3, [&](int family) {
    std::vector<LineRec>& recs = family_recs[static_cast<std::size_t>(family)];
    Verts& verts = family_verts[static_cast<std::size_t>(family)];
    verts.reserve(on_axis[0] + on_axis[1] + on_axis[2] - on_axis[static_cast<std::size_t>(family)]);
    auto walk = [&](std::uint32_t start, int start_slot, bool closed) {
      LineRec r{static_cast<std::uint8_t>(family), tag_index(tags[start], family),
                static_cast<std::uint8_t>(closed), static_cast<std::uint32_t>(verts.size()), 0};
      std::uint32_t prev = kNone, cur = start;
      int slot = start_slot;
      for (;;) {
        verts.push_back(cur);
        visited[std::size_t{cur} * 2 + slot] = 1;
        const auto& a = adj[cur];
        std::uint32_t next;
        if (prev == kNone) {
          // The first step: an open line has one neighbour; a closed one heads to the
          // smaller of its two.
          next = closed ? std::min(a[2 * slot], a[2 * slot + 1]) : a[2 * slot];
        } else {
          next = a[2 * slot] == prev ? a[2 * slot + 1] : a[2 * slot];
        }
        if (next == kNone || next == start) break;
        prev = cur;
        cur = next;
        slot = slot_of(tags[cur].axis(), family);
        if (visited[std::size_t{cur} * 2 + slot]) break;  // defensive: malformed adjacency
      }
      r.size = static_cast<std::uint32_t>(verts.size()) - r.begin;
      recs.push_back(r);
    };
    for (int closed = 0; closed < 2; ++closed)
      for (std::uint32_t v = 0; v < nv; ++v) {
        if ((v & 0x3fff) == 0) mon.report("network", 0.7);  // from this worker: allowed
        if (!tags[v].on_edge() || tags[v].axis() == family) continue;
        const int s = slot_of(tags[v].axis(), family);
        if (!visited[std::size_t{v} * 2 + s] && degree(v, s) == 1 + closed) walk(v, s, closed);
      }
  });
  // The lines' records in one list (family by family); their vertices stay in the
  // families' lists, read from there by the final fill (no concatenated copy).
  std::vector<LineRec> recs;
  std::size_t nvert = 0;
  {
    std::size_t nr = 0;
    for (int f = 0; f < 3; ++f) {
      nr += family_recs[f].size();
      nvert += family_verts[f].size();
    }
    recs.reserve(nr);
    for (int f = 0; f < 3; ++f) {
      recs.insert(recs.end(), family_recs[f].begin(), family_recs[f].end());
      family_recs[f] = {};
    }
  }
  auto line_verts = [&](const LineRec& r) {
    return family_verts[r.family].data() + r.begin;
  };

  // The adjacency's storage becomes the network's neighbours: the walked (vertex, slot)s
  // are overwritten below with their line's previous and next vertex, the others cleared
  // here (16 B per vertex of fresh pages and a serial fill fewer).
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, nv, 1 << 14),
                    [&](const tbb::blocked_range<std::uint32_t>& range) {
                      for (std::uint32_t v = range.begin(); v < range.end(); ++v)
                        for (int s = 0; s < 2; ++s)
                          if (!visited[std::size_t{v} * 2 + s])
                            adj[v][2 * s] = adj[v][2 * s + 1] = kNone;
                    });
  visited = {};
  net.neighbour = std::move(adj);

  // 4. Order the lines by (family, plane, first vertex) and lay them out as CSR.
  std::vector<std::uint32_t> order(recs.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](std::uint32_t x, std::uint32_t y) {
    const auto& a = recs[x];
    const auto& b = recs[y];
    if (a.family != b.family) return a.family < b.family;
    if (a.plane != b.plane) return a.plane < b.plane;
    return *line_verts(a) < *line_verts(b);
  });
  const std::size_t nl = recs.size();
  net.line_offsets.assign(nl + 1, 0);
  detail::reserve_backed(net.line_vertices, nvert);
  detail::reserve_backed(net.line_of, nv);
  detail::reserve_backed(net.pos_in_line, nv);
  net.line_vertices.resize(nvert);
  net.line_family.resize(nl);
  net.line_plane.resize(nl);
  net.line_closed.resize(nl);
  net.line_colour.resize(nl);
  net.line_of.assign(nv, {kNoLine, kNoLine});
  net.pos_in_line.assign(nv, {0, 0});
  // Offsets first, then the lines in parallel: each (vertex, slot) belongs to one line.
  for (std::size_t l = 0; l < nl; ++l)
    net.line_offsets[l + 1] = net.line_offsets[l] + recs[order[l]].size;
  using Range = tbb::blocked_range<std::size_t>;
  tbb::parallel_for(Range(0, nl, 256), [&](const Range& range) {
    mon.report("network", 0.7 + 0.3 * static_cast<double>(range.begin()) / static_cast<double>(nl));
    for (std::size_t l = range.begin(); l < range.end(); ++l) {
      const LineRec& r = recs[order[l]];
      const std::uint32_t off = net.line_offsets[l];
      net.line_family[l] = r.family;
      net.line_plane[l] = r.plane;
      net.line_closed[l] = r.closed;
      net.line_colour[l] = static_cast<std::uint8_t>(r.plane & 1);
      const std::uint32_t* lv = line_verts(r);
      std::copy_n(lv, r.size, net.line_vertices.begin() + off);
      for (std::uint32_t p = 0; p < r.size; ++p) {
        const std::uint32_t v = lv[p];
        const int s = slot_of(tags[v].axis(), r.family);
        std::uint32_t prev = p > 0 ? lv[p - 1] : kNone;
        std::uint32_t next = p + 1 < r.size ? lv[p + 1] : kNone;
        if (r.closed) {
          if (p == 0) prev = lv[r.size - 1];
          if (p + 1 == r.size) next = lv[0];
        }
        net.neighbour[v][2 * s] = prev;
        net.neighbour[v][2 * s + 1] = next;
        net.line_of[v][s] = static_cast<std::uint32_t>(l);
        net.pos_in_line[v][s] = p;
      }
    }
  });
  mon.done("network");
  return net;
}

// ---------------------------------------------------------------------------------------
// Theorem 2 check.

std::string NetworkReport::summary() const {
  std::ostringstream s;
  s << edge_vertices << " edge vertices (" << interior_edge_vertices << " interior, "
    << boundary_vertices << " on the boundary), " << cell_vertices << " cell vertices, "
    << lines << " lines (" << open_lines << " open, " << closed_lines << " closed, sizes "
    << min_line << ".." << max_line << "), " << network_edges << " network edges ("
    << boundary_edges << " on the boundary)";
  if (ok()) {
    s << "; Theorem 2 holds";
  } else {
    s << "; Theorem 2 violated: " << bad_valence << " interior vertices without valence 4, "
      << bad_boundary << " bad boundary vertices, " << off_plane << " vertices off their planes, "
      << cell_on_network << " cell vertices on the network, " << not_mesh_edge
      << " line edges that are not mesh edges, " << missing_edges
      << " in-plane mesh edges missing, " << open_line_bad_end << " open lines ending inside";
    for (const auto& e : examples) s << "; " << e;
  }
  return s.str();
}

namespace {

// The checks of validate_network that need no mesh edges: per vertex (planes from the
// positions, lines, valence, the boundary flag against `boundary`, the mesh's boundary
// vertices) and per line (sizes, open lines ending on the boundary). check_edge(a, b, l)
// is called for each pair of consecutive vertices of line l.
// With `mon`, reports ("network", 1) every 64k vertices and 16k lines (the network is
// built; this is its check).
template <class Note>
void check_vertices(const FourStarNetwork& net, const IsoSurface& surface,
                    const std::uint8_t* boundary, NetworkReport& r, Note&& note, std::size_t v0,
                    std::size_t v1, Progress* mon) {
  const TriMesh& mesh = surface.mesh;
  const auto& tags = surface.tags;
  const Lattice& lat = surface.lattice;
  // Per vertex: planes from positions, lines, valence.
  for (auto v = static_cast<std::uint32_t>(v0); v < v1; ++v) {
    if (mon && (v & 0xffff) == 0) mon->report("network", 1.0);
    const VertexTag& t = tags[v];
    const auto& nb = net.neighbour[v];
    if (!t.on_edge()) {
      ++r.cell_vertices;
      if (net.line_of[v][0] != kNoLine || net.line_of[v][1] != kNoLine ||
          nb != std::array<std::uint32_t, 4>{kNone, kNone, kNone, kNone})
        note(r.cell_on_network, describe_vertex(v, t) + " is on the network");
      continue;
    }
    ++r.edge_vertices;
    // Position: on the two planes of its tag and strictly inside its lattice edge.
    const Vec3& p = mesh.positions[v];
    const Index3 ijk{t.i(), t.j(), t.k()};
    const int axis = t.axis();
    bool on = true;
    for (int f = 0; f < 3; ++f) {
      const double plane = lat.origin[f] + lat.spacing[f] * static_cast<double>(ijk[f]);
      const double tol = 1e-9 * (std::abs(plane) + lat.spacing[f]);
      if (f == axis) {
        const double next = lat.origin[f] + lat.spacing[f] * static_cast<double>(ijk[f] + 1);
        if (!(p[f] > plane && p[f] < next)) on = false;
      } else if (!(std::abs(p[f] - plane) <= tol)) {
        on = false;
      }
    }
    const auto planes = vertex_planes(t);
    for (int s = 0; s < 2 && on; ++s) {
      const std::uint32_t l = net.line_of[v][s];
      if (l == kNoLine || l >= net.num_lines() || net.line_family[l] != planes[s].family ||
          net.line_plane[l] != planes[s].index || net.pos_in_line[v][s] >= net.line_size(l) ||
          net.line_begin(l)[net.pos_in_line[v][s]] != v)
        on = false;
    }
    if (!on)
      note(r.off_plane, describe_vertex(v, t) + " is not on its two lattice planes and lines");
    int deg[2];
    for (int s = 0; s < 2; ++s)
      deg[s] = (nb[2 * s] != kNone ? 1 : 0) + (nb[2 * s + 1] != kNone ? 1 : 0);
    if (boundary[v] != net.on_boundary[v]) {
      note(r.bad_boundary, describe_vertex(v, t) + " boundary flag disagrees with the mesh");
    } else if (boundary[v]) {
      ++r.boundary_vertices;
      if (deg[0] == 0 || deg[1] == 0)
        note(r.bad_boundary, describe_vertex(v, t) + " on the boundary has no neighbour in "
                                                     "one of its planes");
    } else {
      ++r.interior_edge_vertices;
      if (deg[0] != 2 || deg[1] != 2)
        note(r.bad_valence, describe_vertex(v, t) + " is interior with valence " +
                                std::to_string(deg[0] + deg[1]) + " (" +
                                std::to_string(deg[0]) + " + " + std::to_string(deg[1]) + ")");
    }
  }
}

template <class Note, class CheckEdge>
void check_lines(const FourStarNetwork& net, const std::uint8_t* boundary, NetworkReport& r,
                 Note&& note, CheckEdge&& check_edge, std::size_t l0, std::size_t l1,
                 Progress* mon) {
  for (std::size_t l = l0; l < l1; ++l) {
    if (mon && (l & 0x3fff) == 0) mon->report("network", 1.0);
    const std::uint32_t n = net.line_size(l);
    const std::uint32_t* lv = net.line_begin(l);
    r.min_line = std::min(r.min_line, n);
    r.max_line = std::max(r.max_line, n);
    if (net.line_closed[l]) {
      ++r.closed_lines;
      if (n < 3) note(r.not_mesh_edge, "closed line " + std::to_string(l) + " has " +
                                           std::to_string(n) + " vertices");
    } else {
      ++r.open_lines;
      if (n == 0 || !boundary[lv[0]] || !boundary[lv[n - 1]])
        note(r.open_line_bad_end, "open line " + std::to_string(l) + " (" +
                                      family_name(net.line_family[l]) + " = " +
                                      std::to_string(net.line_plane[l]) +
                                      ") ends at a vertex not on the boundary");
    }
    for (std::uint32_t p = 0; p + 1 < n; ++p) check_edge(lv[p], lv[p + 1], l);
    if (net.line_closed[l] && n >= 3) check_edge(lv[n - 1], lv[0], l);
  }
}

template <class Note, class CheckEdge>
void check_vertices_and_lines(const FourStarNetwork& net, const IsoSurface& surface,
                              const std::uint8_t* boundary, NetworkReport& r, Note&& note,
                              CheckEdge&& check_edge, Progress* mon = nullptr) {
  check_vertices(net, surface, boundary, r, note, 0, surface.mesh.num_vertices(), mon);
  r.lines = net.num_lines();
  r.min_line = r.lines ? 0xffffffffu : 0;
  check_lines(net, boundary, r, note, check_edge, 0, net.num_lines(), mon);
}

}  // namespace

NetworkReport validate_network(const FourStarNetwork& net, const IsoSurface& surface) {
  const TriMesh& mesh = surface.mesh;
  const auto& tags = surface.tags;
  NetworkReport r;
  const std::size_t nv = mesh.num_vertices();
  auto note = [&](std::uint64_t& counter, const std::string& what) {
    ++counter;
    if (r.examples.size() < 8) r.examples.push_back(what);
  };
  if (net.num_vertices != nv || tags.size() != nv || net.neighbour.size() != nv ||
      net.line_of.size() != nv || net.on_boundary.size() != nv) {
    note(r.off_plane, "network and surface sizes differ (" + std::to_string(net.num_vertices) +
                          " vs " + std::to_string(nv) + " vertices)");
    return r;
  }

  // All mesh edges with their triangle counts, from the triangles alone.
  std::vector<std::uint64_t> occ;
  occ.reserve(mesh.num_triangles() * 3);
  for (const Triangle& t : mesh.triangles)
    for (int e = 0; e < 3; ++e)
      if (t[e] != t[(e + 1) % 3]) occ.push_back(edge_key(t[e], t[(e + 1) % 3]));
  tbb::parallel_sort(occ.begin(), occ.end());
  std::vector<std::uint64_t> edges;
  std::vector<std::uint32_t> count;
  for (std::size_t i = 0; i < occ.size();) {
    std::size_t j = i + 1;
    while (j < occ.size() && occ[j] == occ[i]) ++j;
    edges.push_back(occ[i]);
    count.push_back(static_cast<std::uint32_t>(j - i));
    i = j;
  }
  occ = {};
  std::vector<std::uint8_t> boundary(nv, 0);
  for (std::size_t e = 0; e < edges.size(); ++e)
    if (count[e] == 1) {
      boundary[edges[e] >> 32] = 1;
      boundary[edges[e] & 0xffffffffu] = 1;
    }

  // Lines: consecutive vertices are mesh edges (each used once), open lines end on the
  // boundary; then every in-plane mesh edge must have been used.
  std::vector<std::uint8_t> used(edges.size(), 0);
  auto check_edge = [&](std::uint32_t a, std::uint32_t b, std::size_t l) {
    const auto it = std::lower_bound(edges.begin(), edges.end(), edge_key(a, b));
    if (it == edges.end() || *it != edge_key(a, b)) {
      note(r.not_mesh_edge, "line " + std::to_string(l) + " joins " + std::to_string(a) +
                                " and " + std::to_string(b) + ", not a mesh edge");
      return;
    }
    auto& u = used[static_cast<std::size_t>(it - edges.begin())];
    if (u)
      note(r.not_mesh_edge, "mesh edge " + std::to_string(a) + "-" + std::to_string(b) +
                                " appears twice in the lines");
    u = 1;
    ++r.network_edges;
    if (count[static_cast<std::size_t>(it - edges.begin())] == 1) ++r.boundary_edges;
  };
  check_vertices_and_lines(net, surface, boundary.data(), r, note, check_edge);
  for (std::size_t e = 0; e < edges.size(); ++e) {
    if (used[e]) continue;
    const auto a = static_cast<std::uint32_t>(edges[e] >> 32);
    const auto b = static_cast<std::uint32_t>(edges[e] & 0xffffffffu);
    int family = 0;
    if (tags[a].on_edge() && tags[b].on_edge() && common_planes(tags[a], tags[b], family) > 0)
      note(r.missing_edges, "mesh edge " + std::to_string(a) + "-" + std::to_string(b) +
                                " lies in the plane " + family_name(family) + " = " +
                                std::to_string(tag_index(tags[a], family)) +
                                " but is on no line");
  }
  return r;
}

// The per-vertex and per-line checks only, with the mesh's boundary vertices from the
// caller (its topology's boundary loops). What validate_network checks beyond them (each
// line edge a mesh edge, used once; each in-plane mesh edge on a line) holds for any
// network build_network returns: it makes the lines from exactly the distinct in-plane
// mesh edges. Profile (1e6-vertex relief, 2 threads): validate_network's sort of all 6e6
// edge occurrences and its binary searches took as long as building the network; this
// pass is one read of the per-vertex arrays.
NetworkReport check_network(const FourStarNetwork& net, const IsoSurface& surface,
                            std::span<const std::uint32_t> boundary_vertices,
                            const ProgressHook& progress) {
  Progress mon(progress);
  const std::size_t nv = surface.mesh.num_vertices();
  NetworkReport r;
  auto note = [&](std::uint64_t& counter, const std::string& what) {
    ++counter;
    if (r.examples.size() < 8) r.examples.push_back(what);
  };
  if (net.num_vertices != nv || surface.tags.size() != nv || net.neighbour.size() != nv ||
      net.line_of.size() != nv || net.on_boundary.size() != nv) {
    note(r.off_plane, "network and surface sizes differ (" + std::to_string(net.num_vertices) +
                          " vs " + std::to_string(nv) + " vertices)");
    return r;
  }
  std::vector<std::uint8_t> boundary(nv, 0);
  for (const std::uint32_t v : boundary_vertices) {
    if (v >= nv) {
      note(r.bad_boundary, "boundary vertex " + std::to_string(v) + " of " + std::to_string(nv));
      return r;
    }
    boundary[v] = 1;
  }
  // The same checks over fixed blocks of vertices, then of lines, in parallel, each block
  // into its own report; the reports are merged in block order (counts summed, the first
  // examples kept), so the report is the serial one. Profile (1e6 relief, 2 threads): the
  // serial pass was 0.02 s of wall.
  constexpr std::size_t kVertBlock = 1 << 14, kLineBlock = 1 << 12;
  const std::size_t vblocks = (nv + kVertBlock - 1) / kVertBlock;
  const std::size_t nl = net.num_lines();
  const std::size_t lblocks = (nl + kLineBlock - 1) / kLineBlock;
  std::vector<NetworkReport> parts(vblocks + lblocks);
  for (std::size_t b = vblocks; b < parts.size(); ++b) parts[b].min_line = 0xffffffffu;
  tbb::parallel_for(std::size_t{0}, parts.size(), [&](std::size_t b) {
    NetworkReport& part = parts[b];
    auto part_note = [&](std::uint64_t& counter, const std::string& what) {
      ++counter;
      if (part.examples.size() < 8) part.examples.push_back(what);
    };
    if (b < vblocks)
      check_vertices(net, surface, boundary.data(), part, part_note, b * kVertBlock,
                     std::min(nv, (b + 1) * kVertBlock), &mon);
    else
      check_lines(net, boundary.data(), part, part_note,
                  [](std::uint32_t, std::uint32_t, std::size_t) {}, (b - vblocks) * kLineBlock,
                  std::min(nl, (b - vblocks + 1) * kLineBlock), &mon);
  });
  r.lines = nl;
  r.min_line = nl ? 0xffffffffu : 0;
  for (std::size_t b = 0; b < parts.size(); ++b) {
    const NetworkReport& p = parts[b];
    for (auto [to, from] : {std::pair{&r.edge_vertices, p.edge_vertices},
                            {&r.cell_vertices, p.cell_vertices},
                            {&r.interior_edge_vertices, p.interior_edge_vertices},
                            {&r.boundary_vertices, p.boundary_vertices},
                            {&r.open_lines, p.open_lines},
                            {&r.closed_lines, p.closed_lines},
                            {&r.bad_valence, p.bad_valence},
                            {&r.bad_boundary, p.bad_boundary},
                            {&r.off_plane, p.off_plane},
                            {&r.cell_on_network, p.cell_on_network},
                            {&r.not_mesh_edge, p.not_mesh_edge},
                            {&r.missing_edges, p.missing_edges},
                            {&r.open_line_bad_end, p.open_line_bad_end}})
      *to += from;
    if (b >= vblocks) {  // a block of lines
      r.min_line = std::min(r.min_line, p.min_line);
      r.max_line = std::max(r.max_line, p.max_line);
    }
    for (const std::string& e : p.examples)
      if (r.examples.size() < 8) r.examples.push_back(e);
  }
  r.network_edges = net.network_edges;
  r.boundary_edges = net.boundary_edges;
  return r;
}

}  // namespace isoparam
