// Topology from vertex stars. One counting sort groups the corners of the non-degenerate
// triangles by vertex (stable: each star in increasing corner id). Each vertex's star then
// gives, locally and in parallel, its edges (to every neighbour, with the triangles and
// directions on each), its fans (corners joined across the edges at the vertex) and
// which of its edges to larger neighbours are boundary, non-manifold or misoriented.
// Components come from a union-find over the triangles' vertices; boundary loops from a
// walk over the boundary halfedges. Memory is about 4 bytes per corner and 20 per vertex;
// every figure is independent of the number of threads.
#include "isoparam/topology.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>

#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/error.hpp"

namespace isoparam {

namespace detail {
namespace {

constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
constexpr std::size_t kBlock = 1 << 12;  // vertices per parallel block

// Corner (and halfedge) h = 3 t + c: the corner of triangle t at triangles[t][c]; the
// halfedge with the same number runs from that corner's vertex to the next one's.
inline std::uint32_t next_in_triangle(std::uint32_t h) { return h % 3 == 2 ? h - 2 : h + 1; }
inline std::uint32_t prev_in_triangle(std::uint32_t h) { return h % 3 == 0 ? h + 2 : h - 1; }

inline bool degenerate(const Triangle& t) { return t[0] == t[1] || t[1] == t[2] || t[0] == t[2]; }

struct Stars {
  std::vector<std::uint32_t> begin;          // V + 1
  std::unique_ptr<std::uint32_t[]> corners;  // grouped by vertex, increasing corner id
  std::uint32_t degenerate = 0;
};

void check_mesh(const TriMesh& mesh) {
  if (mesh.num_vertices() >= kNone)
    throw InvalidInput("mesh: " + std::to_string(mesh.num_vertices()) +
                       " vertices; at most 2^32 - 2 are supported");
  if (mesh.num_triangles() > (std::size_t{kNone} - 1) / 3)
    throw InvalidInput("mesh: " + std::to_string(mesh.num_triangles()) +
                       " triangles; at most (2^32 - 2) / 3 are supported (split the mesh)");
  const std::size_t nt = mesh.num_triangles();
  const auto nv = static_cast<std::uint32_t>(mesh.num_vertices());
  const std::size_t bad = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, nt, 1 << 15), nt,
      [&](const tbb::blocked_range<std::size_t>& r, std::size_t first) {
        for (std::size_t t = r.begin(); t < r.end() && t < first; ++t) {
          const Triangle& tri = mesh.triangles[t];
          if (tri[0] >= nv || tri[1] >= nv || tri[2] >= nv) return t;
        }
        return first;
      },
      [](std::size_t a, std::size_t b) { return std::min(a, b); });
  if (bad < nt) {
    const Triangle& tri = mesh.triangles[bad];
    throw InvalidInput("mesh: triangle " + std::to_string(bad) + " (" + std::to_string(tri[0]) +
                       ", " + std::to_string(tri[1]) + ", " + std::to_string(tri[2]) +
                       ") refers to a vertex >= the vertex count " + std::to_string(nv));
  }
}

Stars build_stars(const TriMesh& mesh) {
  check_mesh(mesh);
  Stars s;
  const std::size_t nv = mesh.num_vertices(), nt = mesh.num_triangles();
  const Triangle* tris = mesh.triangles.data();
  // The per-vertex and per-corner arrays are backed by all threads before the serial
  // passes below write them (detail::reserve_backed; as in the assembly of (6)).
  detail::reserve_backed(s.begin, nv + 1);
  s.begin.assign(nv + 1, 0);
  std::uint32_t* cnt = s.begin.data() + 1;
  for (std::size_t t = 0; t < nt; ++t) {
    const Triangle& tri = tris[t];
    if (degenerate(tri)) {
      ++s.degenerate;
      continue;
    }
    ++cnt[tri[0]];
    ++cnt[tri[1]];
    ++cnt[tri[2]];
  }
  // Exclusive scan into begin[v + 1] shifted by one: begin[v + 1] is the fill cursor of v
  // during the fill and ends as the end of v's star.
  std::uint32_t sum = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    const std::uint32_t c = cnt[v];
    cnt[v] = sum;
    sum += c;
  }
  s.corners.reset(new std::uint32_t[sum]);  // every entry is written below: not zeroed
  detail::advise_huge_pages(s.corners.get(), std::size_t{sum} * sizeof(std::uint32_t));
  detail::populate_parallel(s.corners.get(), std::size_t{sum} * sizeof(std::uint32_t));
  std::uint32_t* out = s.corners.get();
  for (std::size_t t = 0; t < nt; ++t) {
    const Triangle& tri = tris[t];
    if (degenerate(tri)) continue;
    const auto h = static_cast<std::uint32_t>(3 * t);
    out[cnt[tri[0]]++] = h;
    out[cnt[tri[1]]++] = h + 1;
    out[cnt[tri[2]]++] = h + 2;
  }
  return s;
}

// Scratch space for one vertex's star, reused across the vertices of a block.
struct StarScratch {
  std::vector<std::uint64_t> keys;    // (neighbour << 32) | (local corner << 1) | outgoing
  std::vector<std::uint32_t> parent;  // union-find over the star's corners (local ids)

  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a < b)
      parent[b] = a;
    else if (b < a)
      parent[a] = b;
  }
};

// One edge of v's star: neighbour w and the entries [first, last) of the triangles on it,
// each (local corner << 1 | outgoing) in the low 32 bits.
struct EdgeRun {
  std::uint32_t w;
  const std::uint64_t* first;
  const std::uint64_t* last;
  std::size_t count() const { return static_cast<std::size_t>(last - first); }
  static std::uint32_t local(std::uint64_t key) { return static_cast<std::uint32_t>(key) >> 1; }
  static bool outgoing(std::uint64_t key) { return (key & 1) != 0; }
};

// Sorts v's star by neighbour, calls f(run) for each edge in increasing neighbour order,
// and joins the star's corners across every edge. Returns the number of fans.
template <class F>
std::uint32_t scan_star(const Triangle* tris, const Stars& s, std::uint32_t v, StarScratch& sc,
                        F&& f) {
  const std::uint32_t b = s.begin[v], e = s.begin[v + 1];
  const std::uint32_t n = e - b;
  sc.keys.resize(2 * std::size_t{n});
  sc.parent.resize(n);
  for (std::uint32_t q = 0; q < n; ++q) {
    const std::uint32_t h = s.corners[b + q];
    const std::uint32_t next = tris[next_in_triangle(h) / 3][next_in_triangle(h) % 3];
    const std::uint32_t prev = tris[prev_in_triangle(h) / 3][prev_in_triangle(h) % 3];
    sc.keys[2 * q] = (std::uint64_t{next} << 32) | (std::uint64_t{q} << 1) | 1u;  // v -> next
    sc.keys[2 * q + 1] = (std::uint64_t{prev} << 32) | (std::uint64_t{q} << 1);   // prev -> v
    sc.parent[q] = q;
  }
  std::uint64_t* k = sc.keys.data();
  const std::uint64_t* end = k + sc.keys.size();
  if (sc.keys.size() <= 24) {
    for (std::uint64_t* p = k + 1; p < end; ++p) {
      const std::uint64_t x = *p;
      std::uint64_t* q = p;
      while (q > k && q[-1] > x) {
        *q = q[-1];
        --q;
      }
      *q = x;
    }
  } else {
    std::sort(k, k + sc.keys.size());
  }
  std::uint32_t joins = 0;
  for (const std::uint64_t* p = k; p < end;) {
    const auto w = static_cast<std::uint32_t>(*p >> 32);
    const std::uint64_t* q = p + 1;
    while (q < end && static_cast<std::uint32_t>(*q >> 32) == w) ++q;
    const std::uint32_t l0 = EdgeRun::local(*p);
    for (const std::uint64_t* r = p + 1; r < q; ++r) {
      const std::uint32_t a = sc.find(l0), c = sc.find(EdgeRun::local(*r));
      if (a != c) {
        sc.parent[std::max(a, c)] = std::min(a, c);
        ++joins;
      }
    }
    f(EdgeRun{w, p, q});
    p = q;
  }
  return n - joins;
}

// The fan (smallest local corner of its class) of each corner of v's star, by position in
// s.corners[begin[v] ..]. Used only at non-manifold vertices, during the boundary walk.
std::vector<std::uint32_t> fan_labels(const Triangle* tris, const Stars& s, std::uint32_t v) {
  StarScratch sc;
  scan_star(tris, s, v, sc, [](const EdgeRun&) {});
  std::vector<std::uint32_t> label(sc.parent.size());
  for (std::uint32_t q = 0; q < label.size(); ++q) label[q] = sc.find(q);
  return label;
}

class UnionFind {
 public:
  explicit UnionFind(std::size_t n) {
    reserve_backed(parent_, n);  // backed by all threads before the serial fill
    parent_.resize(n);
    for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<std::uint32_t>(i);
  }
  /// Hands the storage on (the object is then empty).
  std::vector<std::uint32_t> release() { return std::move(parent_); }
  std::uint32_t find(std::uint32_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];  // path halving
      x = parent_[x];
    }
    return x;
  }
  /// The smaller root becomes the parent, so every root is its set's smallest element.
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a);
    b = find(b);
    if (a < b)
      parent_[b] = a;
    else if (b < a)
      parent_[a] = b;
  }

 private:
  std::vector<std::uint32_t> parent_;
};

std::int64_t floor_div2(std::int64_t x) { return x >= 0 ? x / 2 : -((-x + 1) / 2); }

double triangle_area(const Vec3& a, const Vec3& b, const Vec3& c) {
  const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
  const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
  const double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
  return 0.5 * std::sqrt(nx * nx + ny * ny + nz * nz);
}

std::string plural(std::uint64_t n, const char* one, const char* many) {
  return std::to_string(n) + " " + (n == 1 ? one : many);
}

struct BoundaryHalfedge {
  std::uint32_t h, from, to;
};

// Per block of vertices: what the star pass found, concatenated in block order.
struct BlockResult {
  std::vector<BoundaryHalfedge> boundary;
  std::vector<std::uint32_t> misoriented_at;  // smaller end of each misoriented edge
  std::uint32_t edges = 0, nonmanifold_edges = 0;
};

}  // namespace
}  // namespace detail

EdgeList build_edges(const TriMesh& mesh) {
  const detail::Stars s = detail::build_stars(mesh);
  const std::size_t nv = mesh.num_vertices();
  const std::size_t nblocks = (nv + detail::kBlock - 1) / detail::kBlock;
  std::vector<EdgeList> parts(nblocks);
  tbb::parallel_for(std::size_t{0}, nblocks, [&](std::size_t blk) {
    detail::StarScratch sc;
    EdgeList& out = parts[blk];
    const std::size_t v1 = std::min(nv, (blk + 1) * detail::kBlock);
    for (std::size_t v = blk * detail::kBlock; v < v1; ++v) {
      const auto vv = static_cast<std::uint32_t>(v);
      detail::scan_star(mesh.triangles.data(), s, vv, sc, [&](const detail::EdgeRun& run) {
        if (run.w <= vv) return;
        out.edges.push_back({vv, run.w});
        out.face_count.push_back(static_cast<std::uint32_t>(run.count()));
      });
    }
  });
  EdgeList all;
  std::size_t total = 0;
  for (const EdgeList& p : parts) total += p.edges.size();
  all.edges.reserve(total);
  all.face_count.reserve(total);
  for (const EdgeList& p : parts) {
    all.edges.insert(all.edges.end(), p.edges.begin(), p.edges.end());
    all.face_count.insert(all.face_count.end(), p.face_count.begin(), p.face_count.end());
  }
  return all;
}

Topology analyze_topology(const TriMesh& mesh) { return analyze_topology(mesh, ProgressHook{}); }

Topology analyze_topology(const TriMesh& mesh, const ProgressHook& hook) {
  using detail::kNone;
  Progress mon(hook);
  mon.report("topology", 0.0);
  const detail::Stars s = detail::build_stars(mesh);
  mon.report("topology", 0.2);
  const auto nv = static_cast<std::uint32_t>(mesh.num_vertices());
  const std::size_t nt = mesh.num_triangles();
  const Triangle* tris = mesh.triangles.data();

  Topology topo;
  topo.vertices = nv;
  topo.triangles = static_cast<std::uint32_t>(nt);
  topo.degenerate_triangles = s.degenerate;

  // Components first (their raw numbers, in order of smallest vertex, go in
  // component_of_vertex), so the star pass can be attributed to them.
  std::vector<std::uint32_t>& comp = topo.component_of_vertex;
  detail::reserve_backed(comp, nv);
  comp.assign(nv, kNoComponent);
  std::vector<std::uint32_t> raw_first;    // smallest vertex per raw component
  std::vector<std::uint32_t> lower_edges;  // per vertex: edges to larger neighbours
  {
    detail::UnionFind uf(nv);
    for (std::size_t t = 0; t < nt; ++t) {
      const Triangle& tri = tris[t];
      if ((t & 0xffff) == 0)
        mon.report("topology", 0.2 + 0.2 * static_cast<double>(t) / static_cast<double>(nt));
      if (detail::degenerate(tri)) continue;
      uf.unite(tri[0], tri[1]);
      uf.unite(tri[0], tri[2]);
    }
    for (std::uint32_t v = 0; v < nv; ++v) {
      if (s.begin[v] == s.begin[v + 1]) continue;  // isolated
      const std::uint32_t r = uf.find(v);          // roots are minima: met first
      if (r == v) {
        comp[v] = static_cast<std::uint32_t>(raw_first.size());
        raw_first.push_back(v);
      } else {
        comp[v] = comp[r];
      }
    }
    lower_edges = uf.release();  // reuse its pages; every entry is set in the star pass
  }

  // The star pass, in parallel over fixed blocks of vertices.
  std::vector<std::uint8_t> nonmanifold(nv, 0);
  const std::size_t nblocks = (std::size_t{nv} + detail::kBlock - 1) / detail::kBlock;
  std::vector<detail::BlockResult> blocks(nblocks);
  std::atomic<std::size_t> blocks_done{0};
  tbb::parallel_for(std::size_t{0}, nblocks, [&](std::size_t blk) {
    mon.report("topology", 0.4 + 0.5 * static_cast<double>(blocks_done++) /
                                       static_cast<double>(nblocks));
    detail::StarScratch sc;
    detail::BlockResult& res = blocks[blk];
    const std::size_t v1 = std::min<std::size_t>(nv, (blk + 1) * detail::kBlock);
    for (std::size_t vi = blk * detail::kBlock; vi < v1; ++vi) {
      const auto v = static_cast<std::uint32_t>(vi);
      const std::uint32_t b = s.begin[v];
      bool bad_edge = false;
      std::uint32_t lower = 0;
      const std::uint32_t fans = detail::scan_star(tris, s, v, sc, [&](const detail::EdgeRun& run) {
        if (run.count() > 2) bad_edge = true;
        if (run.w < v) return;
        ++lower;
        if (run.count() == 1) {
          const std::uint32_t h = s.corners[b + detail::EdgeRun::local(*run.first)];
          if (detail::EdgeRun::outgoing(*run.first))
            res.boundary.push_back({h, v, run.w});
          else
            res.boundary.push_back({detail::prev_in_triangle(h), run.w, v});
        } else if (run.count() > 2) {
          ++res.nonmanifold_edges;
        } else if (detail::EdgeRun::outgoing(run.first[0]) ==
                   detail::EdgeRun::outgoing(run.first[1])) {
          res.misoriented_at.push_back(v);
        }
      });
      res.edges += lower;
      lower_edges[v] = lower;
      nonmanifold[v] = (bad_edge || fans > 1) ? 1 : 0;
    }
  });
  std::vector<detail::BoundaryHalfedge> boundary;
  std::vector<std::uint32_t> misoriented_at;
  for (const detail::BlockResult& r : blocks) {
    topo.edges += r.edges;
    topo.nonmanifold_edges += r.nonmanifold_edges;
    boundary.insert(boundary.end(), r.boundary.begin(), r.boundary.end());
    misoriented_at.insert(misoriented_at.end(), r.misoriented_at.begin(), r.misoriented_at.end());
  }
  blocks.clear();
  mon.report("topology", 0.9);
  topo.boundary_edges = static_cast<std::uint32_t>(boundary.size());
  topo.misoriented_edges = static_cast<std::uint32_t>(misoriented_at.size());

  // Raw component sizes, then the final numbering: by triangles (descending), ties by
  // smallest vertex (the raw order).
  const std::size_t nc = raw_first.size();
  std::vector<std::uint32_t> raw_tris(nc, 0);
  for (std::size_t t = 0; t < nt; ++t)
    if (!detail::degenerate(tris[t])) ++raw_tris[comp[tris[t][0]]];
  std::vector<std::uint32_t> order(nc);
  for (std::size_t c = 0; c < nc; ++c) order[c] = static_cast<std::uint32_t>(c);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::uint32_t x, std::uint32_t y) { return raw_tris[x] > raw_tris[y]; });
  std::vector<std::uint32_t> final_of_raw(nc);
  for (std::size_t c = 0; c < nc; ++c) final_of_raw[order[c]] = static_cast<std::uint32_t>(c);

  topo.components.resize(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    ComponentInfo& ci = topo.components[c];
    ci.first_vertex = raw_first[order[c]];
    ci.triangles = raw_tris[order[c]];
    ci.bbox_min = mesh.positions[ci.first_vertex];
    ci.bbox_max = ci.bbox_min;
  }
  for (std::uint32_t v = 0; v < nv; ++v) {
    if (comp[v] == kNoComponent) {
      ++topo.isolated_vertices;
      continue;
    }
    comp[v] = final_of_raw[comp[v]];
    ComponentInfo& ci = topo.components[comp[v]];
    ++ci.vertices;
    ci.edges += lower_edges[v];
    const Vec3& p = mesh.positions[v];
    for (int a = 0; a < 3; ++a) {
      ci.bbox_min[a] = std::min(ci.bbox_min[a], p[a]);
      ci.bbox_max[a] = std::max(ci.bbox_max[a], p[a]);
    }
    if (nonmanifold[v]) {
      ++topo.nonmanifold_vertices;
      ci.manifold = false;
    }
  }
  for (const std::uint32_t v : misoriented_at) topo.components[comp[v]].oriented = false;
  // Areas summed in triangle order (deterministic).
  for (std::size_t t = 0; t < nt; ++t) {
    const Triangle& tri = tris[t];
    if (detail::degenerate(tri)) continue;
    topo.components[comp[tri[0]]].area += detail::triangle_area(
        mesh.positions[tri[0]], mesh.positions[tri[1]], mesh.positions[tri[2]]);
  }

  // Boundary loops. Entries (vertex << 32 | 2 * boundary index + incoming), sorted: each
  // vertex's boundary halfedges in edge order.
  {
    const std::size_t nb = boundary.size();
    std::vector<std::uint64_t> at;
    at.reserve(2 * nb);
    for (std::size_t i = 0; i < nb; ++i) {
      const auto e = static_cast<std::uint64_t>(2 * i);
      at.push_back((std::uint64_t{boundary[i].from} << 32) | e);
      at.push_back((std::uint64_t{boundary[i].to} << 32) | (e + 1));
    }
    std::sort(at.begin(), at.end());
    std::vector<std::uint8_t> used(nb, 0);
    std::map<std::uint32_t, std::vector<std::uint32_t>> fans_at;  // non-manifold vertices only
    // Fan of the corner h at vertex v (kNone at manifold vertices: one fan there).
    auto fan_of = [&](std::uint32_t v, std::uint32_t h) -> std::uint32_t {
      if (!nonmanifold[v]) return kNone;
      auto it = fans_at.find(v);
      if (it == fans_at.end()) it = fans_at.emplace(v, detail::fan_labels(tris, s, v)).first;
      const auto* first = s.corners.get() + s.begin[v];
      const auto* last = s.corners.get() + s.begin[v + 1];
      const auto pos = std::lower_bound(first, last, h) - first;
      return it->second[static_cast<std::size_t>(pos)];
    };
    // The next unused boundary halfedge at v: outgoing in fan `fan` (kNone: any), then
    // any outgoing, then any incoming (walked against its direction). kNone if none.
    auto pick = [&](std::uint32_t v, std::uint32_t fan) -> std::uint32_t {
      auto it = std::lower_bound(at.begin(), at.end(), std::uint64_t{v} << 32);
      std::uint32_t any_out = kNone, any_in = kNone;
      for (; it != at.end() && (*it >> 32) == v; ++it) {
        const auto entry = static_cast<std::uint32_t>(*it);
        if (used[entry / 2]) continue;
        if (entry & 1) {
          if (any_in == kNone) any_in = entry;
          continue;
        }
        if (fan != kNone && fan_of(v, boundary[entry / 2].h) == fan) return entry;
        if (any_out == kNone) any_out = entry;
      }
      return any_out != kNone ? any_out : any_in;
    };
    for (std::size_t q = 0; q < at.size(); ++q) {
      const auto s0 = static_cast<std::uint32_t>(at[q] >> 32);
      if (q > 0 && (at[q - 1] >> 32) == s0) continue;  // each start vertex once
      for (;;) {
        std::uint32_t entry = pick(s0, kNone);
        if (entry == kNone) break;
        std::vector<std::uint32_t> loop{s0};
        for (;;) {
          const detail::BoundaryHalfedge& e = boundary[entry / 2];
          used[entry / 2] = 1;
          const bool forward = (entry & 1) == 0;
          const std::uint32_t v = forward ? e.to : e.from;
          if (v == s0) break;
          loop.push_back(v);
          // The corner at v in this halfedge's triangle names the fan we arrive in.
          const std::uint32_t fan = fan_of(v, forward ? detail::next_in_triangle(e.h) : e.h);
          entry = pick(v, fan);
          if (entry == kNone) break;  // an open chain (non-manifold or misoriented)
        }
        topo.boundary_loops.push_back(std::move(loop));
      }
    }
    // Walks start at increasing vertices, each at its loop's smallest vertex (every smaller
    // vertex's boundary halfedges are used by then); order by component, then start.
    std::stable_sort(topo.boundary_loops.begin(), topo.boundary_loops.end(),
                     [&](const auto& x, const auto& y) { return comp[x[0]] < comp[y[0]]; });
    for (const auto& loop : topo.boundary_loops) ++topo.components[comp[loop[0]]].boundary_loops;
  }

  for (ComponentInfo& ci : topo.components) {
    ci.euler = std::int64_t{ci.vertices} - std::int64_t{ci.edges} + std::int64_t{ci.triangles};
    ci.genus = detail::floor_div2(2 - ci.euler - std::int64_t{ci.boundary_loops});
  }
  topo.euler = std::int64_t{topo.vertices} - std::int64_t{topo.edges} +
               (std::int64_t{topo.triangles} - std::int64_t{topo.degenerate_triangles});
  mon.done("topology");
  return topo;
}

bool Topology::is_disk() const {
  return components.size() == 1 && boundary_loops.size() == 1 && components[0].euler == 1 &&
         is_manifold() && is_oriented() && isolated_vertices == 0;
}

std::string Topology::summary() const {
  using detail::plural;
  std::ostringstream s;
  s << plural(vertices, "vertex", "vertices") << ", " << plural(triangles, "triangle", "triangles")
    << ": " << plural(components.size(), "component", "components") << ", "
    << plural(boundary_loops.size(), "boundary loop", "boundary loops") << ", euler " << euler;
  if (!components.empty()) {
    const ComponentInfo& c = components[0];
    s << " (largest: " << plural(c.triangles, "triangle", "triangles") << ", genus " << c.genus
      << ", " << plural(c.boundary_loops, "loop", "loops") << ")";
  }
  std::vector<std::string> defects;
  if (nonmanifold_edges)
    defects.push_back(plural(nonmanifold_edges, "non-manifold edge", "non-manifold edges"));
  if (nonmanifold_vertices)
    defects.push_back(plural(nonmanifold_vertices, "non-manifold vertex", "non-manifold vertices"));
  if (misoriented_edges)
    defects.push_back(plural(misoriented_edges, "misoriented edge", "misoriented edges"));
  if (degenerate_triangles)
    defects.push_back(plural(degenerate_triangles, "degenerate triangle", "degenerate triangles"));
  if (isolated_vertices)
    defects.push_back(plural(isolated_vertices, "isolated vertex", "isolated vertices"));
  for (std::size_t i = 0; i < defects.size(); ++i) s << (i == 0 ? "; " : ", ") << defects[i];
  return s.str();
}

TriMesh extract_component(const TriMesh& mesh, const Topology& topo, std::uint32_t c,
                          std::vector<std::uint32_t>* old_index) {
  if (topo.component_of_vertex.size() != mesh.num_vertices() ||
      topo.triangles != mesh.num_triangles())
    throw InvalidInput("extract_component: the topology (" + std::to_string(topo.vertices) +
                       " vertices, " + std::to_string(topo.triangles) +
                       " triangles) does not belong to this mesh (" +
                       std::to_string(mesh.num_vertices()) + " vertices, " +
                       std::to_string(mesh.num_triangles()) + " triangles); analyze it first");
  if (c >= topo.components.size())
    throw InvalidInput("extract_component: component " + std::to_string(c) +
                       " does not exist; the mesh has " + std::to_string(topo.components.size()) +
                       " components");
  const std::size_t nv = mesh.num_vertices();
  std::vector<std::uint32_t> new_index(nv, detail::kNone);
  TriMesh out;
  out.positions.reserve(topo.components[c].vertices);
  if (old_index) {
    old_index->clear();
    old_index->reserve(topo.components[c].vertices);
  }
  for (std::size_t v = 0; v < nv; ++v) {
    if (topo.component_of_vertex[v] != c) continue;
    new_index[v] = static_cast<std::uint32_t>(out.positions.size());
    out.positions.push_back(mesh.positions[v]);
    if (old_index) old_index->push_back(static_cast<std::uint32_t>(v));
  }
  out.triangles.reserve(topo.components[c].triangles);
  for (const Triangle& t : mesh.triangles) {
    if (t[0] >= nv || t[1] >= nv || t[2] >= nv || detail::degenerate(t)) continue;
    if (new_index[t[0]] == detail::kNone || new_index[t[1]] == detail::kNone ||
        new_index[t[2]] == detail::kNone)
      continue;
    out.triangles.push_back({new_index[t[0]], new_index[t[1]], new_index[t[2]]});
  }
  return out;
}

}  // namespace isoparam
