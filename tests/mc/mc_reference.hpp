#pragma once
// The marching cubes extraction as it was before the count-scan-fill rewrite (samples
// widened to float, edges kept as keys, neighbours' vertices found by binary search), kept
// as the oracle of identical_test.cpp: the rewrite must give the same vertices in the same
// order and the same triangles. Serial-equivalent and slow; tests only.
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/marching_cubes.hpp"
#include "mc/table.hpp"

namespace isoparam::testing::reference {
namespace detail_ref {

using detail::kEdgeCorners;
using detail::kFaceCorners;
using detail::McCase;
using detail::McTable;

struct ActiveCell {
  std::uint32_t local;  // cell index within the brick's cell box, x fastest
  std::uint16_t case_id;
};

struct BrickData {
  Box cells;   // cells [lo, hi) (a cell is named by its lowest corner)
  Box points;  // points whose edges this brick owns
  std::vector<std::uint64_t> keys;  // sorted global edge keys: linear point index * 3 + axis
  std::vector<double> t;
  std::vector<ActiveCell> active;
  std::uint64_t triangles = 0, cell_vertices = 0, ambiguous_faces = 0;
  std::uint64_t vertex_offset = 0, triangle_offset = 0;
  bool skipped = false;
};

struct Geometry {
  Box region;       // lattice points taking part
  Index3 nbricks;   // bricks per axis
  std::int64_t b;   // brick edge in cells
  Index3 dims;      // lattice dims (for global keys)

  std::int64_t brick_of(const Index3& p) const {
    std::int64_t id[3];
    for (int a = 0; a < 3; ++a) id[a] = std::min((p[a] - region.lo[a]) / b, nbricks[a] - 1);
    return id[0] + nbricks[0] * (id[1] + nbricks[1] * id[2]);
  }
  std::uint64_t key(const Index3& p, int axis) const {
    return static_cast<std::uint64_t>(p[0] + dims[0] * (p[1] + dims[1] * p[2])) * 3u +
           static_cast<unsigned>(axis);
  }
};

inline constexpr std::array<Index3, 8> kCornerOffset{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0},
                                               {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}}};

// Asymptotic decider for face f of a cell with corner values v (minus tau): the inside pair
// is joined iff the product of its (v - tau) exceeds the outside pair's. Depends only on
// the face's four values (products commute), so both cells of a face agree.
inline bool inside_pair_joined(const double* d, int f) {
  const auto& q = kFaceCorners[f];
  const double p02 = d[q[0]] * d[q[2]], p13 = d[q[1]] * d[q[3]];
  const bool inside02 = d[q[0]] > 0.0;
  return inside02 ? (p02 > p13) : (p13 > p02);
}

inline void check_finite(const std::vector<float>& s, const Box& box, const ScalarField& field) {
  for (std::size_t q = 0; q < s.size(); ++q) {
    if (!std::isfinite(s[q])) {
      const auto w = static_cast<std::size_t>(box.size(0)), h = static_cast<std::size_t>(box.size(1));
      const std::int64_t i = box.lo[0] + static_cast<std::int64_t>(q % w);
      const std::int64_t j = box.lo[1] + static_cast<std::int64_t>((q / w) % h);
      const std::int64_t k = box.lo[2] + static_cast<std::int64_t>(q / (w * h));
      throw InvalidInput(field.describe() + ": value at lattice point (" + std::to_string(i) +
                         ", " + std::to_string(j) + ", " + std::to_string(k) + ") is " +
                         (std::isnan(s[q]) ? "NaN" : "infinite") +
                         "; replace non-finite values before extracting");
    }
  }
}

struct Scratch {
  std::vector<float> samples;
  std::vector<std::uint8_t> bits;
  std::vector<std::uint32_t> local_ids;  // pass 2: own edge -> vertex id, by local point
};

inline void pass1(const ScalarField& field, double tau, double delta, const Geometry& g, BrickData& bd,
           Scratch& scratch) {
  std::vector<float>& samples = scratch.samples;
  std::vector<std::uint8_t>& bits = scratch.bits;
  const McTable& table = McTable::get();
  // Sample points [cells.lo, cells.hi] (one more layer than the cells), clipped.
  Box sbox{bd.cells.lo, {}};
  for (int a = 0; a < 3; ++a) sbox.hi[a] = std::min(bd.cells.hi[a] + 1, g.region.hi[a]);
  if (!field.may_cross(sbox, tau)) {
    bd.skipped = true;
    return;
  }
  samples.resize(static_cast<std::size_t>(sbox.count()));
  field.sample(sbox, samples);
  check_finite(samples, sbox, field);
  const std::int64_t sx = sbox.size(0), sy = sbox.size(1);
  // Inside bits of every sampled point, so that the (mostly empty) cells and edges are
  // classified with byte loads and the field values are read only where a surface is.
  std::vector<std::uint8_t>& in = bits;
  in.resize(samples.size());
  for (std::size_t q = 0; q < samples.size(); ++q) in[q] = static_cast<double>(samples[q]) > tau;
  const std::int64_t sxy = sx * sy;
  auto lin = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return (i - sbox.lo[0]) + sx * ((j - sbox.lo[1]) + sy * (k - sbox.lo[2]));
  };
  const std::int64_t step[3] = {1, sx, sxy};
  // Owned edges, in key order (z, y, x, axis).
  const Box& pb = bd.points;
  for (std::int64_t k = pb.lo[2]; k < pb.hi[2]; ++k)
    for (std::int64_t j = pb.lo[1]; j < pb.hi[1]; ++j) {
      const bool has[3] = {true, j + 1 < g.region.hi[1], k + 1 < g.region.hi[2]};
      for (std::int64_t i = pb.lo[0]; i < pb.hi[0]; ++i) {
        const std::int64_t q0 = lin(i, j, k);
        const bool in0 = in[static_cast<std::size_t>(q0)];
        const bool hx = i + 1 < g.region.hi[0];
        for (int a = 0; a < 3; ++a) {
          if (!(a == 0 ? hx : has[a])) continue;
          const std::int64_t q1 = q0 + step[a];
          if (static_cast<bool>(in[static_cast<std::size_t>(q1)]) == in0) continue;
          const double f0 = static_cast<double>(samples[static_cast<std::size_t>(q0)]);
          const double f1 = static_cast<double>(samples[static_cast<std::size_t>(q1)]);
          double t = (tau - f0) / (f1 - f0);
          t = std::clamp(t, delta, 1.0 - delta);
          bd.keys.push_back(g.key({i, j, k}, a));
          bd.t.push_back(t);
        }
      }
    }
  // Active cells.
  const Box& cb = bd.cells;
  const std::int64_t cx = cb.size(0), cy = cb.size(1);
  std::int64_t corner_step[8];
  for (int c = 0; c < 8; ++c)
    corner_step[c] = kCornerOffset[c][0] + sx * kCornerOffset[c][1] + sxy * kCornerOffset[c][2];
  for (std::int64_t k = cb.lo[2]; k < cb.hi[2]; ++k)
    for (std::int64_t j = cb.lo[1]; j < cb.hi[1]; ++j) {
      const std::uint8_t* row = in.data() + lin(cb.lo[0], j, k);
      for (std::int64_t i = cb.lo[0]; i < cb.hi[0]; ++i, ++row) {
        unsigned signs = 0;
        for (int c = 0; c < 8; ++c) signs |= unsigned(row[corner_step[c]]) << c;
        if (signs == 0 || signs == 255) continue;
        const unsigned amb = table.ambiguous_faces(signs);
        unsigned decisions = 0;
        if (amb) {
          double d[8];
          const std::int64_t q0 = lin(i, j, k);
          for (int c = 0; c < 8; ++c)
            d[c] = static_cast<double>(samples[static_cast<std::size_t>(q0 + corner_step[c])]) - tau;
          for (int f = 0; f < 6; ++f) {
            if (!((amb >> f) & 1)) continue;
            if (inside_pair_joined(d, f)) decisions |= 1u << f;
            // Count each face once: at its lower cell, or at the region's upper boundary.
            const int axis = f / 2;
            const Index3 c{i, j, k};
            if (f % 2 == 0 || c[axis] + 2 == g.region.hi[axis]) ++bd.ambiguous_faces;
          }
        }
        const std::uint16_t id = table.case_id(signs, decisions);
        const McCase& cs = table.by_id(id);
        bd.triangles += cs.num_triangles;
        bd.cell_vertices += cs.num_cell_vertices;
        bd.active.push_back({static_cast<std::uint32_t>((i - cb.lo[0]) + cx * ((j - cb.lo[1]) + cy * (k - cb.lo[2]))), id});
      }
    }
}

inline void pass2(const Geometry& g, const Lattice& lat, std::vector<BrickData>& bricks, std::size_t self,
           IsoSurface& out, Scratch& scratch) {
  const McTable& table = McTable::get();
  BrickData& bd = bricks[self];
  if (bd.skipped) return;
  auto& pos = out.mesh.positions;
  auto& tags = out.tags;
  // Edge vertices.
  for (std::size_t n = 0; n < bd.keys.size(); ++n) {
    const std::uint64_t key = bd.keys[n];
    const int axis = static_cast<int>(key % 3);
    const auto lin = static_cast<std::int64_t>(key / 3);
    const std::int64_t i = lin % g.dims[0], j = (lin / g.dims[0]) % g.dims[1],
                       k = lin / (g.dims[0] * g.dims[1]);
    double c[3] = {double(i), double(j), double(k)};
    c[axis] += bd.t[n];
    const std::size_t v = bd.vertex_offset + n;
    pos[v] = lat.world(c[0], c[1], c[2]);
    tags[v] = VertexTag{static_cast<std::int32_t>(i), static_cast<std::int32_t>(j),
                        static_cast<std::int32_t>(k), static_cast<VertexKind>(axis)};
  }
  // Own edges: a dense map from (local point, axis) to the key's index. Only entries of
  // existing edges are written and read, so the map needs no clearing between bricks.
  const Box& pbx = bd.points;
  const std::int64_t px = pbx.size(0), py = pbx.size(1);
  auto& local = scratch.local_ids;
  local.resize(static_cast<std::size_t>(pbx.count() * 3));
  for (std::size_t n = 0; n < bd.keys.size(); ++n) {
    const std::uint64_t key = bd.keys[n];
    const auto l = static_cast<std::int64_t>(key / 3);
    const std::int64_t i = l % g.dims[0], j = (l / g.dims[0]) % g.dims[1], k = l / (g.dims[0] * g.dims[1]);
    local[static_cast<std::size_t>(((i - pbx.lo[0]) + px * ((j - pbx.lo[1]) + py * (k - pbx.lo[2]))) * 3 +
                                   static_cast<std::int64_t>(key % 3))] = static_cast<std::uint32_t>(n);
  }
  // Lookup of the vertex on (point, axis): in this brick directly, in a neighbour by
  // binary search in its sorted keys.
  auto find = [&](const Index3& p, int axis, double* t_out) -> std::uint32_t {
    if (pbx.contains(p)) {
      const std::size_t n = local[static_cast<std::size_t>(
          ((p[0] - pbx.lo[0]) + px * ((p[1] - pbx.lo[1]) + py * (p[2] - pbx.lo[2]))) * 3 + axis)];
      if (t_out) *t_out = bd.t[n];
      return static_cast<std::uint32_t>(bd.vertex_offset + n);
    }
    const std::uint64_t key = g.key(p, axis);
    const BrickData& owner = bricks[static_cast<std::size_t>(g.brick_of(p))];
    const auto it = std::lower_bound(owner.keys.begin(), owner.keys.end(), key);
    const auto n = static_cast<std::size_t>(it - owner.keys.begin());
    if (t_out) *t_out = owner.t[n];
    return static_cast<std::uint32_t>(owner.vertex_offset + n);
  };
  std::size_t next_cell_vertex = bd.vertex_offset + bd.keys.size();
  std::size_t tri = bd.triangle_offset;
  const Box& cb = bd.cells;
  const std::int64_t cx = cb.size(0), cy = cb.size(1);
  for (const ActiveCell& ac : bd.active) {
    const std::int64_t i = cb.lo[0] + ac.local % cx, j = cb.lo[1] + (ac.local / cx) % cy,
                       k = cb.lo[2] + ac.local / (cx * cy);
    const McCase& cs = table.by_id(ac.case_id);
    std::uint32_t ids[14];
    Vec3 vpos[12];
    for (int e = 0; e < 12; ++e) {
      if (!((cs.edge_mask >> e) & 1)) continue;
      const auto& o = kCornerOffset[kEdgeCorners[e][0]];
      const int axis = detail::edge_axis(e);
      double t = 0.0;
      ids[e] = find({i + o[0], j + o[1], k + o[2]}, axis, cs.num_cell_vertices ? &t : nullptr);
      if (cs.num_cell_vertices) {
        double c[3] = {double(i + o[0]), double(j + o[1]), double(k + o[2])};
        c[axis] += t;
        vpos[e] = lat.world(c[0], c[1], c[2]);
      }
    }
    for (int m = 0; m < cs.num_cell_vertices; ++m) {
      // The cell vertex is the mean of its loop's vertices (documented in DESIGN.md).
      Vec3 s{0, 0, 0};
      int cnt = 0;
      for (int e = 0; e < 12; ++e)
        if ((cs.cell_vertex_loops[m] >> e) & 1) {
          for (int a = 0; a < 3; ++a) s[a] += vpos[e][a];
          ++cnt;
        }
      const std::size_t v = next_cell_vertex++;
      pos[v] = {s[0] / cnt, s[1] / cnt, s[2] / cnt};
      tags[v] = VertexTag{static_cast<std::int32_t>(i), static_cast<std::int32_t>(j),
                          static_cast<std::int32_t>(k), VertexKind::Cell};
      ids[12 + m] = static_cast<std::uint32_t>(v);
    }
    for (int t = 0; t < cs.num_triangles; ++t)
      out.mesh.triangles[tri++] = {ids[cs.triangles[t][0]], ids[cs.triangles[t][1]],
                                   ids[cs.triangles[t][2]]};
  }
}

}  // namespace detail_ref

inline IsoSurface extract_isosurface(const ScalarField& field, double tau, const McOptions& opt) {
  opt.validate();
  const Lattice& lat = field.lattice();
  if (!std::isfinite(tau)) throw InvalidInput("marching cubes: isovalue is not finite");
  Box region = opt.region.empty() ? lat.box() : opt.region.intersect(lat.box());
  if (!opt.region.empty() && region.empty())
    throw InvalidInput("marching cubes: region " + opt.region.to_string() +
                       " does not overlap the lattice " + lat.box().to_string());
  for (int a = 0; a < 3; ++a) {
    if (region.size(a) < 2)
      throw InvalidInput(field.describe() + ": needs at least 2 lattice points along axis " +
                         std::to_string(a) + " to extract a surface (has " +
                         std::to_string(region.size(a)) + ")");
    if (lat.dims[a] > std::numeric_limits<std::int32_t>::max())
      throw InvalidInput(field.describe() + ": dims exceed 2^31 - 1");
  }
  IsoSurface out;
  out.lattice = lat;
  out.iso = tau;
  detail_ref::Geometry g;
  g.region = region;
  g.b = opt.brick;
  g.dims = lat.dims;
  for (int a = 0; a < 3; ++a) g.nbricks[a] = (region.size(a) - 1 + g.b - 1) / g.b;
  const std::int64_t nb = g.nbricks[0] * g.nbricks[1] * g.nbricks[2];
  std::vector<detail_ref::BrickData> bricks(static_cast<std::size_t>(nb));
  for (std::int64_t id = 0; id < nb; ++id) {
    const Index3 bi{id % g.nbricks[0], (id / g.nbricks[0]) % g.nbricks[1],
                    id / (g.nbricks[0] * g.nbricks[1])};
    detail_ref::BrickData& bd = bricks[static_cast<std::size_t>(id)];
    for (int a = 0; a < 3; ++a) {
      bd.cells.lo[a] = region.lo[a] + bi[a] * g.b;
      bd.cells.hi[a] = std::min(bd.cells.lo[a] + g.b, region.hi[a] - 1);
      bd.points.lo[a] = bd.cells.lo[a];
      // The last brick along an axis also owns the region's last layer of points.
      bd.points.hi[a] = (bi[a] == g.nbricks[a] - 1) ? region.hi[a] : bd.cells.hi[a];
    }
  }

  std::atomic<bool> cancelled{false};
  std::atomic<std::int64_t> done{0};
  using namespace detail_ref;
  tbb::enumerable_thread_specific<Scratch> scratch;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, bricks.size(), 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      auto& s = scratch.local();
                      for (std::size_t q = r.begin(); q < r.end(); ++q) {
                        if (cancelled.load(std::memory_order_relaxed)) return;
                        pass1(field, tau, opt.edge_clamp, g, bricks[q], s);
                        const std::int64_t n = done.fetch_add(1) + 1;
                        if (opt.progress && !opt.progress(n, 2 * nb)) cancelled = true;
                      }
                    });
  if (cancelled) throw Cancelled("marching cubes: cancelled by the progress callback");

  // Scan (serial, brick order: deterministic).
  std::uint64_t nv = 0, nt = 0;
  for (BrickData& bd : bricks) {
    bd.vertex_offset = nv;
    bd.triangle_offset = nt;
    nv += bd.keys.size() + bd.cell_vertices;
    nt += bd.triangles;
    out.stats.edge_vertices += bd.keys.size();
    out.stats.cell_vertices += bd.cell_vertices;
    out.stats.active_cells += bd.active.size();
    out.stats.ambiguous_faces += bd.ambiguous_faces;
    out.stats.bricks_skipped += bd.skipped ? 1 : 0;
  }
  out.stats.bricks = static_cast<std::uint64_t>(nb);
  out.stats.cells = static_cast<std::uint64_t>((region.size(0) - 1) * (region.size(1) - 1) *
                                               (region.size(2) - 1));
  if (nv > std::numeric_limits<std::uint32_t>::max())
    throw InvalidInput(field.describe() + ": surface has " + std::to_string(nv) +
                       " vertices, more than 32-bit vertex ids allow; extract a sub-box (--crop)");
  // Zero-filled (what std::vector's resize did), so that identical_test compares the
  // unwritten-then-filled arrays of the extraction against arrays that start at zero.
  out.mesh.positions.assign(nv, Vec3{});
  out.tags.assign(nv, VertexTag{});
  out.mesh.triangles.assign(nt, Triangle{});

  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, bricks.size(), 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t q = r.begin(); q < r.end(); ++q) {
                        if (cancelled.load(std::memory_order_relaxed)) return;
                        pass2(g, lat, bricks, q, out, scratch.local());
                        const std::int64_t n = done.fetch_add(1) + 1;
                        if (opt.progress && !opt.progress(n, 2 * nb)) cancelled = true;
                      }
                    });
  if (cancelled) throw Cancelled("marching cubes: cancelled by the progress callback");
  return out;
}

}  // namespace isoparam::testing::reference
