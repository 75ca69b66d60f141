// Parallel, face-consistent marching cubes over bricks (see marching_cubes.hpp and
// DESIGN.md), in the Flying Edges manner: count, scan, fill, with no searches.
//   pass 1 (per brick, parallel): classify the brick's points into rows of inside bits
//     (read in the voxels' native type, in place), count the owned sign-changing edges of
//     each row of points (kept: the row's first vertex rank) and each active cell's
//     triangles and cell vertices;
//   scan (serial, brick order): vertex and triangle offsets per brick;
//   pass 2 (per brick, parallel): classify again, number the edge vertices of every point
//     the brick's cells touch from the owners' row starts, write the owned vertices and the
//     cells' triangles at their offsets.
// Vertex ids are (brick order, then edge key order (z, y, x, axis) inside the brick, then
// cell vertices in cell order), triangles (brick order, cell order, case order): the same
// numbering as the extraction this replaced, whatever the number of threads. Nothing is
// kept per vertex between the passes, so memory is the output plus 4 bytes per row of
// points of each brick with a vertex, plus one brick of scratch per thread.
//
// Measured (docs/mc.md): the classification of the points is most of pass 1 on empty and
// sparse volumes; pass 2 of the triangle-heavy gyroid is bound by the writes of the output.
#include "isoparam/marching_cubes.hpp"

#include "isoparam/brick_summary.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "isoparam/detail/budget.hpp"
#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/error.hpp"
#include "bricks.hpp"
#include "table.hpp"

namespace isoparam {

void McOptions::validate() const {
  if (!(edge_clamp >= 1e-3 && edge_clamp <= 0.25))
    throw InvalidInput("marching cubes: edge_clamp must be in [1e-3, 0.25], got " +
                       std::to_string(edge_clamp));
  if (brick < 2 || brick > 1024)
    throw InvalidInput("marching cubes: brick must be in [2, 1024], got " + std::to_string(brick));
}

namespace {

using detail::BitRows;
using detail::BrickLayout;
using detail::BrickValues;
using detail::kCornerOffset;
using detail::kEdgeCorners;
using detail::kFaceCorners;
using detail::kMaxRowWords;
using detail::McCase;
using detail::McTable;

struct BrickPlan {
  std::vector<std::uint32_t> row_start;  // per owned row of points (y fastest): first rank
  std::uint64_t edges = 0, cell_vertices = 0, triangles = 0, active = 0, ambiguous = 0;
  std::uint64_t vertex_offset = 0, triangle_offset = 0;
  bool skipped = false;
};

struct Scratch {
  detail::BrickScratch brick;
  std::vector<std::uint64_t> cut;  // a dense volume's brick: its rows cut out of the wide ones
  // pass 2: at each point with an edge of two planes of the brick's points (z and z + 1, by
  // z's parity), the id of the vertex on each of its sign-changing edges (3 per point, axis
  // fastest; the entries of edges without a vertex are never read)
  std::vector<std::uint32_t> vid;
  // An upper bound of what one thread's scratch grows to for bricks of `brick` cells over a
  // region `width` points wide: per point of the brick's box (with its halo) a float sample,
  // an inside bit (rows padded by one word), per point of two planes three vertex ids, and
  // the inside bits of a row of bricks (the region's width, rows padded by one word).
  static std::uint64_t bytes_bound(std::int64_t brick, std::int64_t width) {
    const auto n = static_cast<std::uint64_t>(brick + 3);
    const auto wide = static_cast<std::uint64_t>(width / 64 + 2) * 8 * n * n;
    return n * n * n * sizeof(float) + n * n * 2 * 3 * sizeof(std::uint32_t) + n * n * 2 * 8 +
           n * n * n / 8 + wide;
  }
};

struct Context {
  const Lattice& lat;
  const BrickLayout& layout;
  const McTable& table;
  double tau, delta;
};

// Bit counts without a call: the portable x86-64 baseline has no popcnt instruction, so
// std::popcount is a libgcc call (4.5% of a ch2better extraction in perf).
inline unsigned count64(std::uint64_t x) {
  x -= (x >> 1) & 0x5555555555555555u;
  x = (x & 0x3333333333333333u) + ((x >> 2) & 0x3333333333333333u);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0fu;
  return static_cast<unsigned>((x * 0x0101010101010101u) >> 56);
}
inline unsigned count3(unsigned x) { return (0x32212110u >> (4 * x)) & 15u; }  // x < 8

inline std::uint64_t below(std::int64_t n, std::int64_t w) {
  const std::int64_t r = n - 64 * w;
  if (r <= 0) return 0;
  if (r >= 64) return ~std::uint64_t{0};
  return (std::uint64_t{1} << r) - 1;
}
inline std::uint64_t shr1(const std::uint64_t* a, std::int64_t w) {
  return (a[w] >> 1) | (a[w + 1] << 63);
}
inline unsigned bit(const std::uint64_t* a, std::int64_t x) {
  return static_cast<unsigned>((a[x >> 6] >> (x & 63)) & 1u);
}
inline unsigned two_bits(const std::uint64_t* a, std::int64_t x) {
  const std::int64_t w = x >> 6, s = x & 63;
  std::uint64_t v = a[w] >> s;
  if (s == 63) v |= a[w + 1] << 1;
  return static_cast<unsigned>(v & 3u);
}

// The sign-changing x-, y- and z-edges of the points x < lim of row (y, z) of the brick's
// classified points, as bit rows. An edge is known when both its ends are classified; the
// classified box ends at the region's boundary or one layer past the points used.
struct RowEdges {
  std::uint64_t e[3][kMaxRowWords];
  std::int64_t words;
  bool any;
};

inline void row_edges(const BitRows& r, std::int64_t y, std::int64_t z, std::int64_t lim,
                      RowEdges& out) {
  const std::uint64_t* a = r.row(y, z);
  const std::uint64_t* ay = y + 1 < r.ny ? r.row(y + 1, z) : nullptr;
  const std::uint64_t* az = z + 1 < r.nz ? r.row(y, z + 1) : nullptr;
  const std::int64_t xlim = std::min(lim, r.nx - 1);
  out.words = (lim + 63) / 64;
  std::uint64_t any = 0;
  for (std::int64_t w = 0; w < out.words; ++w) {
    const std::uint64_t lm = below(lim, w);
    const std::uint64_t ex = (a[w] ^ shr1(a, w)) & below(xlim, w);
    const std::uint64_t ey = ay ? (a[w] ^ ay[w]) & lm : 0;
    const std::uint64_t ez = az ? (a[w] ^ az[w]) & lm : 0;
    out.e[0][w] = ex;
    out.e[1][w] = ey;
    out.e[2][w] = ez;
    any |= ex | ey | ez;
  }
  out.any = any != 0;
}

// Calls f(x, y, z, signs) for each cell of the brick (local coordinates) in the planes
// z0 <= z < z1 whose eight corners are not all on one side, in cell order (z, y, x).
template <class F>
void for_each_active_cell(const BitRows& r, std::int64_t cx, std::int64_t cy, std::int64_t z0,
                          std::int64_t z1, F&& f) {
  const std::int64_t words = (cx + 63) / 64;
  std::uint64_t d[kMaxRowWords + 1];
  for (std::int64_t z = z0; z < z1; ++z)
    for (std::int64_t y = 0; y < cy; ++y) {
      const std::uint64_t* r00 = r.row(y, z);
      const std::uint64_t* r10 = r.row(y + 1, z);
      const std::uint64_t* r01 = r.row(y, z + 1);
      const std::uint64_t* r11 = r.row(y + 1, z + 1);
      // d: points where the four rows disagree; a cell is active where d holds at either
      // of its x ends or the first row changes along x.
      for (std::int64_t w = 0; w <= words; ++w)
        d[w] = (r00[w] ^ r10[w]) | (r00[w] ^ r01[w]) | (r00[w] ^ r11[w]);
      for (std::int64_t w = 0; w < words; ++w) {
        std::uint64_t m = (d[w] | (d[w] >> 1) | (d[w + 1] << 63) | (r00[w] ^ shr1(r00, w))) &
                          below(cx, w);
        while (m) {
          const std::int64_t x = 64 * w + std::countr_zero(m);
          m &= m - 1;
          const unsigned signs = two_bits(r00, x) | two_bits(r10, x) << 2 |
                                 two_bits(r01, x) << 4 | two_bits(r11, x) << 6;
          f(x, y, z, signs);
        }
      }
    }
}

// Asymptotic decider on the cell at local (x, y, z) (see marching_cubes.hpp); counts each
// ambiguous face once (at its lower cell, or at the region's upper boundary) when `count`.
template <class T>
[[gnu::noinline]] std::uint16_t decide_case(const Context& c, const BrickValues<T>& v, const Index3& cell_lo,
                                            std::int64_t x, std::int64_t y, std::int64_t z, unsigned signs,
                                            unsigned amb, std::uint64_t* count) {
  unsigned decisions = 0;
  {
    double d[8];
    for (int q = 0; q < 8; ++q)
      d[q] = static_cast<double>(
                 v.at(x + kCornerOffset[q][0], y + kCornerOffset[q][1], z + kCornerOffset[q][2])) -
             c.tau;
    const Index3 g{cell_lo[0] + x, cell_lo[1] + y, cell_lo[2] + z};
    for (int f = 0; f < 6; ++f) {
      if (!((amb >> f) & 1)) continue;
      const auto& fq = kFaceCorners[f];
      const double p02 = d[fq[0]] * d[fq[2]], p13 = d[fq[1]] * d[fq[3]];
      const bool joined = d[fq[0]] > 0.0 ? (p02 > p13) : (p13 > p02);
      if (joined) decisions |= 1u << f;
      const int axis = f / 2;
      if (count && (f % 2 == 0 || g[axis] + 2 == c.layout.region.hi[axis])) ++*count;
    }
  }
  return c.table.case_id(signs, decisions);
}

// The case of an active cell: from the 512-byte table without a call unless a face is
// ambiguous (gyroid512, one thread: the call per cell was 2.7% of the profile and kept the
// fill's loop from being compiled around it).
template <class T>
inline std::uint16_t resolve_case(const Context& c, const BrickValues<T>& v, const Index3& cell_lo,
                                  std::int64_t x, std::int64_t y, std::int64_t z, unsigned signs,
                                  std::uint64_t* count) {
  const unsigned amb = c.table.ambiguous_faces(signs);
  if (!amb) [[likely]]
    return c.table.plain_id(signs);
  return decide_case(c, v, cell_lo, x, y, z, signs, amb, count);
}

template <class T>
double edge_t(const Context& c, const BrickValues<T>& v, std::int64_t x, std::int64_t y,
              std::int64_t z, int axis) {
  const double f0 = static_cast<double>(v.at(x, y, z));
  const double f1 = static_cast<double>(
      v.at(x + (axis == 0), y + (axis == 1), z + (axis == 2)));
  return std::clamp((c.tau - f0) / (f1 - f0), c.delta, 1.0 - c.delta);
}

template <class T>
void count_brick(const Context& c, const BrickValues<T>& v, const BitRows& r, const Index3& bi,
                 BrickPlan& plan) {
  const Box cells = c.layout.cells(bi), pts = c.layout.points(bi);
  const std::int64_t px = pts.size(0), py = pts.size(1), pz = pts.size(2);
  plan.row_start.resize(static_cast<std::size_t>(py * pz));
  std::uint64_t n = 0;
  RowEdges e;
  for (std::int64_t z = 0; z < pz; ++z)
    for (std::int64_t y = 0; y < py; ++y) {
      plan.row_start[static_cast<std::size_t>(y + py * z)] = static_cast<std::uint32_t>(n);
      row_edges(r, y, z, px, e);
      if (!e.any) continue;
      for (int a = 0; a < 3; ++a)
        for (std::int64_t w = 0; w < e.words; ++w)
          n += count64(e.e[a][w]);
    }
  plan.edges = n;
  if (n > std::numeric_limits<std::uint32_t>::max())
    throw InvalidInput("marching cubes: a brick has more than 2^32 - 1 vertices; use smaller bricks");
  if (n == 0) std::vector<std::uint32_t>().swap(plan.row_start);
  for_each_active_cell(r, cells.size(0), cells.size(1), 0, cells.size(2),
                       [&](std::int64_t x, std::int64_t y, std::int64_t z, unsigned signs) {
                         // The compact counts (2 bytes per case), not the 98-byte case:
                         // brain mask, one thread, perf: count_brick 19.5% of the profile,
                         // 6.6 of it the add after the case's load.
                         const unsigned tc =
                             c.table.counts(resolve_case(c, v, cells.lo, x, y, z, signs, &plan.ambiguous));
                         plan.triangles += tc & 0xffu;
                         plan.cell_vertices += tc >> 8;
                         ++plan.active;
                       });
}

[[noreturn]] void inconsistent_field() {
  throw std::logic_error(
      "marching cubes: a brick the field ruled out (may_cross) holds a sign change");
}

template <class T>
void fill_brick(const Context& c, const BrickValues<T>& v, const BitRows& r, const Index3& bi,
                const std::vector<BrickPlan>& plans, Scratch& s, IsoSurface& out) {
  const BrickLayout& L = c.layout;
  const BrickPlan& plan = plans[L.id(bi)];
  const Box cells = L.cells(bi), pts = L.points(bi);
  const std::int64_t cx = cells.size(0), cy = cells.size(1), cz = cells.size(2);
  const std::int64_t px = pts.size(0), py = pts.size(1), pz = pts.size(2);
  // The points the cells touch: [0, cx] x [0, cy] x [0, cz] (local), planes z = 0..cz.
  const std::int64_t ex = cx + 1, ey = cy + 1;
  // The ids of two planes of points: plane z at (z & 1). The points of plane z + 1 are
  // numbered just before the cells of plane z read them, so the ids a cell reads are in
  // the first-level cache (the whole brick's, 430 KB, were read back from further out: the
  // loads were 9.7% of fill_brick on the gyroid).
  const std::int64_t plane = 3 * ex * ey;
  s.vid.resize(static_cast<std::size_t>(2 * plane));
  Vec3* pos = out.mesh.positions.data();
  VertexTag* tags = out.tags.data();
  const Index3& o = cells.lo;
  RowEdges e;
  const auto number_plane = [&](std::int64_t z) {
    for (std::int64_t y = 0; y < ey; ++y) {
      row_edges(r, y, z, ex, e);
      if (!e.any) continue;
      // The values of row (y, z + 1) are this row's z-edges' far ends, read here for the
      // first time since the classification (row (y + 1, z) was read as the last plane's
      // z-ends): fetched two rows ahead, from rows with edges (a sparse surface's rows
      // without any fetch nothing). gyroid512, one thread, process CPU, alternated twice:
      // 2.06-2.11 -> 1.93-1.94 s; perf had 11.6% of fill_brick on that load.
      if (z + 1 < r.nz && y + 2 < r.ny) {
        const char* pf = reinterpret_cast<const char*>(&v.v[v.sy * (y + 2) + v.sz * (z + 1)]);
        for (std::int64_t b = 0; b < ex * static_cast<std::int64_t>(sizeof(T)); b += 64) __builtin_prefetch(pf + b);
      }
      // The row's owner: this brick, or the next one along y and/or z (its first row).
      const Index3 ob{bi[0], bi[1] + (y >= py), bi[2] + (z >= pz)};
      const std::int64_t oy = y >= py ? 0 : y, oz = z >= pz ? 0 : z;
      const std::int64_t opy = L.points(ob).size(1);
      const std::size_t orow = static_cast<std::size_t>(oy + opy * oz);
      const BrickPlan& owner = plans[L.id(ob)];
      // (An owner without vertices is fine as long as the row's edges are all past it.)
      std::uint64_t next = owner.row_start.empty() ? 0 : owner.vertex_offset + owner.row_start[orow];
      const bool own_row = y < py && z < pz;
      for (std::int64_t w = 0; w < e.words; ++w) {
        std::uint64_t m = e.e[0][w] | e.e[1][w] | e.e[2][w];
        while (m) {
          const std::int64_t x = 64 * w + std::countr_zero(m);
          m &= m - 1;
          const unsigned em = bit(e.e[0], x) | bit(e.e[1], x) << 1 | bit(e.e[2], x) << 2;
          // The point's vertices are numbered in axis order from its first: the id on
          // axis a is the first plus the point's edges below a.
          std::uint32_t* pv = s.vid.data() + 3 * static_cast<std::size_t>(x + ex * y) +
                              static_cast<std::size_t>(plane * (z & 1));
          const auto number = [&](std::uint64_t first) {
            const auto f = static_cast<std::uint32_t>(first);
            pv[0] = f;
            pv[1] = f + (em & 1u);
            pv[2] = f + (em & 1u) + ((em >> 1) & 1u);
          };
          if (x >= px) {
            // The first point of the next brick's row along x.
            const BrickPlan& xo = plans[L.id({bi[0] + 1, ob[1], ob[2]})];
            if (xo.row_start.empty()) inconsistent_field();
            number(xo.vertex_offset + xo.row_start[orow]);
            continue;
          }
          if (owner.row_start.empty()) inconsistent_field();
          number(next);
          if (own_row) {
            std::uint64_t id = next;
            for (int a = 0; a < 3; ++a) {
              if (!((em >> a) & 1)) continue;
              double p[3] = {double(o[0] + x), double(o[1] + y), double(o[2] + z)};
              p[a] += edge_t(c, v, x, y, z, a);
              pos[id] = c.lat.world(p[0], p[1], p[2]);
              tags[id] = VertexTag{o[0] + x, o[1] + y, o[2] + z, static_cast<VertexKind>(a)};
              ++id;
            }
          }
          next += count3(em);
        }
      }
    }
  };
  std::uint64_t next_cell_vertex = plan.vertex_offset + plan.edges;
  Triangle* tri = out.mesh.triangles.data() + plan.triangle_offset;
  // Per cell edge: where its vertex id is, from the cell's first corner in the brick's
  // point grid (its first corner's entry for its axis). The cells' edges are walked by their
  // set bits (a cell has 3 to 12 of them, usually 3 to 6): testing all twelve was the most
  // mispredicted loop of the fill in perf (ch2better). One id per point and an edge mask,
  // the id's rank rebuilt per cell edge, was 27% of fill_brick on the gyroid.
  // qoff[z & 1][ed]: from the cell's first corner's entry, the entry of edge ed's first
  // corner for its axis (a corner at z + 1 is in the other plane: + plane for even z,
  // - plane for odd z).
  std::int64_t qoff[2][12];
  for (int ed = 0; ed < 12; ++ed) {
    const auto& co = kCornerOffset[kEdgeCorners[ed][0]];
    const std::int64_t in_plane = 3 * (co[0] + ex * co[1]) + detail::edge_axis(ed);
    qoff[0][ed] = in_plane + co[2] * plane;
    qoff[1][ed] = in_plane - co[2] * plane;
  }
  const std::uint32_t* vid = s.vid.data();
  const auto cell = [&](std::int64_t x, std::int64_t y, std::int64_t z, unsigned signs) {
    const McCase& cs = c.table.by_id(resolve_case(c, v, o, x, y, z, signs, nullptr));
    const std::int64_t q0 = 3 * (x + ex * y) + plane * (z & 1);
    const std::int64_t* qo = qoff[z & 1];
    if (cs.num_cell_vertices == 0) [[likely]] {
      // Every corner is an edge vertex: its id read where the points' ids are (in the
      // first-level cache), not gathered into ids[] first.
      const std::uint32_t* w = vid + q0;
      for (int t = 0; t < cs.num_triangles; ++t) {
        const auto& k = cs.triangles[t];
        *tri++ = {w[qo[k[0]]], w[qo[k[1]]], w[qo[k[2]]]};
      }
      return;
    }
    std::uint32_t ids[14];
    for (unsigned m = cs.edge_mask; m; m &= m - 1) {
      const int ed = std::countr_zero(m);
      ids[ed] = vid[static_cast<std::size_t>(q0 + qo[ed])];
    }
    Vec3 vpos[12];
    if (cs.num_cell_vertices)
      for (unsigned m = cs.edge_mask; m; m &= m - 1) {
        const int ed = std::countr_zero(m);
        const auto& co = kCornerOffset[kEdgeCorners[ed][0]];
        const int a = detail::edge_axis(ed);
        const std::int64_t qx = x + co[0], qy = y + co[1], qz = z + co[2];
        double p[3] = {double(o[0] + qx), double(o[1] + qy), double(o[2] + qz)};
        p[a] += edge_t(c, v, qx, qy, qz, a);
        vpos[ed] = c.lat.world(p[0], p[1], p[2]);
      }
    for (int m = 0; m < cs.num_cell_vertices; ++m) {
      // The cell vertex is the mean of its loop's vertices (documented in DESIGN.md).
      Vec3 sum{0, 0, 0};
      int cnt = 0;
      for (int ed = 0; ed < 12; ++ed)
        if ((cs.cell_vertex_loops[m] >> ed) & 1) {
          for (int a = 0; a < 3; ++a) sum[a] += vpos[ed][a];
          ++cnt;
        }
      const std::uint64_t id = next_cell_vertex++;
      pos[id] = {sum[0] / cnt, sum[1] / cnt, sum[2] / cnt};
      tags[id] = VertexTag{o[0] + x, o[1] + y, o[2] + z, VertexKind::Cell};
      ids[12 + m] = static_cast<std::uint32_t>(id);
    }
    for (int t = 0; t < cs.num_triangles; ++t)
      *tri++ = {ids[cs.triangles[t][0]], ids[cs.triangles[t][1]], ids[cs.triangles[t][2]]};
  };
  // Planes of points 0 and 1, then the cells of plane z after the points of plane z + 1:
  // the vertices in any order (each at its id), the triangles and cell vertices in cell
  // order as before.
  number_plane(0);
  for (std::int64_t z = 0; z < cz; ++z) {
    number_plane(z + 1);
    for_each_active_cell(r, cx, cy, z, z + 1, cell);
  }
}

// A dense Volume is read a row of bricks at a time (the bricks (*, by, bz)): the points of
// the bricks the pass needs, [first, last] along x, are classified in whole rows, and each
// brick's bit rows are cut out of them (detail::cut_rows: the same words as classifying the
// brick alone). Reading rows of the whole span rather than each brick's 34-point pieces of
// them lets the classification stream: the classification alone of a 512^3 float volume
// took 70 ms in whole rows against 167 ms brick by brick (the same points, a standalone
// loop); in mc_bench (loaded 2-core VM, process CPU ms, before -> after) mask512 218-230
// -> 184-188 on 1 thread and 160-163 -> 124-133 on 2, ch2better 93-95 -> 86.
// use(id) says whether the pass needs brick id; f(id, values, bits) runs on each such
// brick, in brick order within the row; report() is called once for every brick.
template <class Use, class F, class Report>
void for_brick_rows(const Volume& vol, const BrickLayout& L, double tau,
                    tbb::enumerable_thread_specific<Scratch>& scratch, std::atomic<bool>& cancelled,
                    Report& report, Use&& use, F&& f) {
  const auto rows = static_cast<std::size_t>(L.nb[1] * L.nb[2]);
  const Index3 d = vol.lattice().dims;
  vol.visit([&](auto data) {
    using T = std::remove_cv_t<typename decltype(data)::element_type>;
    const auto at = [&](const Box& b) {
      return BrickValues<T>{data.data() + vol.lattice().linear(b.lo[0], b.lo[1], b.lo[2]), d[0], d[0] * d[1]};
    };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, rows, 1),
                      [&](const tbb::blocked_range<std::size_t>& br) {
                        Scratch& s = scratch.local();
                        std::vector<std::uint8_t> used;
                        for (std::size_t row = br.begin(); row < br.end(); ++row) {
                          if (cancelled.load(std::memory_order_relaxed)) return;
                          const auto by = static_cast<std::int64_t>(row) % L.nb[1];
                          const auto bz = static_cast<std::int64_t>(row) / L.nb[1];
                          used.assign(static_cast<std::size_t>(L.nb[0]), 0);
                          std::int64_t first = -1, last = -1;
                          for (std::int64_t bx = 0; bx < L.nb[0]; ++bx) {
                            if (!use(L.id({bx, by, bz}))) continue;
                            used[static_cast<std::size_t>(bx)] = 1;
                            if (first < 0) first = bx;
                            last = bx;
                          }
                          if (first >= 0) {
                            Box span = L.class_box({first, by, bz});
                            span.hi[0] = L.class_box({last, by, bz}).hi[0];
                            BitRows wide;
                            detail::classify(at(span), span, tau, s.brick, wide);
                            for (std::int64_t bx = first; bx <= last; ++bx) {
                              if (!used[static_cast<std::size_t>(bx)]) continue;
                              const Box box = L.class_box({bx, by, bz});
                              BitRows r;
                              detail::cut_rows(wide, box.lo[0] - span.lo[0], box.size(0), s.cut, r);
                              f(L.id({bx, by, bz}), at(box), r);
                            }
                          }
                          for (std::int64_t bx = 0; bx < L.nb[0]; ++bx) report();
                        }
                      });
  });
}

void extract(const ScalarField& field, double tau, const BrickSummary* summary, const McOptions& opt,
             IsoSurface& out) {
  opt.validate();
  const Lattice& lat = field.lattice();
  if (!std::isfinite(tau)) throw InvalidInput("marching cubes: isovalue is not finite");
  const Box region = detail::resolve_region(field, opt);
  // A VertexTag holds lattice indices 0..kMaxTagIndex (20 bits per axis, mesh.hpp); the
  // tags of this region reach index region.hi - 1.
  for (int a = 0; a < 3; ++a)
    if (region.hi[a] - 1 > kMaxTagIndex)
      throw InvalidInput(field.describe() + ": the extraction's region " + region.to_string() +
                         " reaches lattice index " + std::to_string(region.hi[a] - 1) +
                         " along axis " + std::to_string(a) + ", but vertex tags hold indices 0.." +
                         std::to_string(kMaxTagIndex) + " (20 bits per axis): extract a region " +
                         "(McOptions::region, --crop) below " + std::to_string(kMaxTagIndex + 1) +
                         " along each axis");
  const BrickLayout layout(region, opt.brick);
  if (summary && !(summary->lattice() == lat && summary->region() == region &&
                   summary->brick() == opt.brick))
    throw InvalidInput("marching cubes: the brick summary was made for brick " +
                       std::to_string(summary->brick()) + " over " + summary->region().to_string() +
                       ", not brick " + std::to_string(opt.brick) + " over " + region.to_string() +
                       " of this field; make it with the same options");
  // The arrays keep their capacity (extract_isosurface_into): cleared first, so that a
  // resize past it allocates without copying the previous surface.
  out.mesh.positions.clear();
  out.mesh.triangles.clear();
  out.tags.clear();
  out.stats = McStats{};
  out.lattice = lat;
  out.iso = tau;
  const Context ctx{lat, layout, McTable::get(), tau, opt.edge_clamp};
  const auto nb = static_cast<std::int64_t>(layout.count());
  std::vector<BrickPlan> plans(layout.count());

  std::atomic<bool> cancelled{false};
  std::atomic<std::int64_t> done{0};
  Progress mon(opt.progress_hook);
  auto report = [&] {
    const std::int64_t n = done.fetch_add(1) + 1;
    if (opt.progress && !opt.progress(n, 2 * nb)) cancelled = true;
    mon.report("extract", static_cast<double>(n) / static_cast<double>(2 * nb));
  };
  // Held between the passes: the plans and each thread's scratch (a brick's values, bits
  // and vertex ids); the mesh arrays are checked against the budget before the fill.
  const std::uint64_t held = plans.size() * sizeof(BrickPlan) + Scratch::bytes_bound(opt.brick, region.size(0)) *
                             static_cast<std::uint64_t>(tbb::this_task_arena::max_concurrency());
  detail::check_budget(opt.max_bytes, 0, held, "extract", "McOptions::max_bytes");
  tbb::enumerable_thread_specific<Scratch> scratch;
  const auto* dense = dynamic_cast<const Volume*>(&field);
  const auto may_cross = [&](std::size_t id) {
    return summary ? summary->may_cross(id, tau) : field.may_cross(layout.sample_box(layout.index(id)), tau);
  };
  const auto count_one = [&](std::size_t id, const auto& v, const BitRows& r) {
    count_brick(ctx, v, r, layout.index(id), plans[id]);
  };
  // Both passes visit the bricks use(id) accepts: a dense volume a row of bricks at a time
  // (for_brick_rows), any other field brick by brick; report() once for every brick.
  const auto for_bricks = [&](auto&& use, auto&& f) {
    if (dense) {
      for_brick_rows(*dense, layout, tau, scratch, cancelled, report, use, f);
      return;
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, plans.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& br) {
                        Scratch& s = scratch.local();
                        for (std::size_t id = br.begin(); id < br.end(); ++id) {
                          if (cancelled.load(std::memory_order_relaxed)) return;
                          if (use(id))
                            detail::with_brick(field, layout, layout.index(id), tau, s.brick,
                                               [&](const auto& v, const BitRows& r) { f(id, v, r); });
                          report();
                        }
                      });
  };
  for_bricks(
      [&](std::size_t id) {
        if (may_cross(id)) return true;
        plans[id].skipped = true;
        return false;
      },
      count_one);
  if (cancelled) throw Cancelled("marching cubes: cancelled by the progress callback");

  // Scan (serial, brick order: deterministic).
  std::uint64_t nv = 0, nt = 0;
  for (BrickPlan& p : plans) {
    p.vertex_offset = nv;
    p.triangle_offset = nt;
    nv += p.edges + p.cell_vertices;
    nt += p.triangles;
    out.stats.edge_vertices += p.edges;
    out.stats.cell_vertices += p.cell_vertices;
    out.stats.active_cells += p.active;
    out.stats.ambiguous_faces += p.ambiguous;
    out.stats.bricks_skipped += p.skipped ? 1 : 0;
  }
  out.stats.bricks = static_cast<std::uint64_t>(nb);
  out.stats.cells = static_cast<std::uint64_t>((region.size(0) - 1) * (region.size(1) - 1) *
                                               (region.size(2) - 1));
  if (nv > std::numeric_limits<std::uint32_t>::max())
    throw InvalidInput(field.describe() + ": surface has " + std::to_string(nv) +
                       " vertices, more than 32-bit vertex ids allow; extract a sub-box "
                       "(McOptions::region)");
  detail::check_budget(opt.max_bytes, held,
                       nv * (sizeof(Vec3) + sizeof(VertexTag)) + nt * sizeof(Triangle), "extract",
                       "McOptions::max_bytes");
  // The output arrays are sized without being written (MeshArray: no zero-fill; blocks of
  // 2 MiB and more on their own huge-page mappings) and backed by all threads
  // (populate_parallel); pass 2 writes every element once. Before, std::vector's resize
  // zero-filled them, one thread per array. gyroid512 (5.3 GB of output), process CPU, best
  // of 3, loaded 2-core VM: 2.87 -> 2.67 s on 1 thread, 2.93 -> 2.72 on 2. Leaving the page
  // faults to the fill's threads instead was slower there (4.5-5.2 s on 2 threads against
  // 3.1-3.3 in the same session): backing first in 2 MiB pieces is kept (docs/mc.md).
  const auto size = [](auto& v, std::size_t n) {
    v.resize(n);
    detail::populate_parallel(v.data(), n * sizeof(v[0]));
  };
  size(out.mesh.positions, nv);
  size(out.tags, nv);
  size(out.mesh.triangles, nt);

  const auto has_output = [&](std::size_t id) {
    const BrickPlan& p = plans[id];
    return !p.skipped && (p.edges > 0 || p.triangles > 0);
  };
  const auto fill_one = [&](std::size_t id, const auto& v, const BitRows& r) {
    fill_brick(ctx, v, r, layout.index(id), plans, scratch.local(), out);
  };
  for_bricks(has_output, fill_one);
  if (cancelled) throw Cancelled("marching cubes: cancelled by the progress callback");
  mon.done("extract");
}

// A failed extraction into a caller's surface leaves it empty (its capacity kept), not
// sized over a partial fill.
void extract_or_clear(const ScalarField& field, double tau, const BrickSummary* summary,
                      const McOptions& opt, IsoSurface& out) {
  try {
    extract(field, tau, summary, opt, out);
  } catch (...) {
    out.mesh.positions.clear();
    out.mesh.triangles.clear();
    out.tags.clear();
    out.stats = McStats{};
    throw;
  }
}

}  // namespace

IsoSurface extract_isosurface(const ScalarField& field, double tau, const McOptions& opt) {
  IsoSurface out;
  extract(field, tau, nullptr, opt, out);
  return out;
}

IsoSurface extract_isosurface(const ScalarField& field, double tau, const BrickSummary& summary,
                              const McOptions& opt) {
  IsoSurface out;
  extract(field, tau, &summary, opt, out);
  return out;
}

void extract_isosurface_into(const ScalarField& field, double tau, IsoSurface& out, const McOptions& opt) {
  extract_or_clear(field, tau, nullptr, opt, out);
}

void extract_isosurface_into(const ScalarField& field, double tau, const BrickSummary& summary,
                             IsoSurface& out, const McOptions& opt) {
  extract_or_clear(field, tau, &summary, opt, out);
}

}  // namespace isoparam
