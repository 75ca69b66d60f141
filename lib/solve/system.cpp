// Assembly of system (6), its residual, and the final uv (system.hpp).
//
// Assembly, parallel and independent of the thread count: the unknowns numbered over fixed
// blocks of vertices (count, scan, fill); the rows' sizes counted, scanned into the CSR
// offsets; then the rows, in parallel over fixed blocks of rows, written in place (their
// weights and up to five (column, value) entries), each block keeping its first error; the
// first error by row order is thrown.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/error.hpp"
#include "isoparam/system.hpp"
#include "residual.hpp"
#include "weights.hpp"

namespace isoparam {

namespace {

constexpr std::uint32_t kNone = kNoVertex;


std::string vertex_text(const IsoSurface& s, std::uint32_t v) {
  const VertexTag& t = s.tags[v];
  const Vec3& p = s.mesh.positions[v];
  std::ostringstream o;
  static const char* kinds[] = {"x-edge", "y-edge", "z-edge", "cell"};
  o << "vertex " << v << " (" << kinds[static_cast<int>(t.kind()) & 3] << " at " << t.i() << ","
    << t.j() << "," << t.k() << ", position " << p[0] << "," << p[1] << "," << p[2] << ")";
  return o.str();
}

enum class RowError : std::uint8_t { None, MissingNeighbour, ZeroLength, NotFinite, Unmapped };


}  // namespace

SystemRow system_row(std::uint64_t diagonal, const Vec3& p, const std::array<Vec3, 4>& q,
                     const std::array<std::uint64_t, 4>& column,
                     const std::array<Vec2, 4>& fixed_uv, double alpha) {
  SystemRow row;
  double d[4] = {0, 0, 0, 0};
  for (int s = 0; s < 4; ++s) {
    d[s] = std::hypot(p[0] - q[s][0], p[1] - q[s][1], p[2] - q[s][2]);
    if (!std::isfinite(d[s]) || !(d[s] > 0.0)) {
      row.bad_slot = s;
      row.not_finite = !std::isfinite(d[s]);
      return row;
    }
  }
  // Each distance's logarithm once (it was taken three times: weights, ratio, scale;
  // the same operations on the same values, so the same bits).
  double ld[4];
  for (int s = 0; s < 4; ++s) ld[s] = std::log(d[s]);
  std::array<double, 4>& w = row.weights;
  for (int s = 0; s < 2; ++s) {
    const CurveWeights cw = detail::weights_from_logs(ld[2 * s], ld[2 * s + 1], alpha);
    w[2 * s] = cw.minus;
    w[2 * s + 1] = cw.plus;
    row.min_weight = std::min({row.min_weight, cw.minus, cw.plus});
    row.max_log_ratio = std::max(row.max_log_ratio, std::abs(ld[2 * s + 1] - ld[2 * s]));
  }
  {
    // ln c_k = ln 2 + ln(d-^-alpha + d+^-alpha), by log-sum-exp (no overflow for any
    // alpha the weights allow); s = exp of the mean of the two, kept finite.
    double lc = 0.0;
    for (int k = 0; k < 2; ++k) {
      const double a0 = -alpha * ld[2 * k], a1 = -alpha * ld[2 * k + 1];
      const double hi = std::max(a0, a1);
      lc += std::log(2.0) + hi + std::log1p(std::exp(-std::abs(a0 - a1)));
    }
    row.symmetric_scale = std::exp(std::clamp(0.5 * lc, -600.0, 600.0));
  }
  // Entries: the diagonal, then the unknown neighbours; fixed ones go to the rhs.
  row.columns[0] = diagonal;
  row.values[0] = 1.0;
  row.count = 1;
  Vec2 b{0.0, 0.0};
  for (int s = 0; s < 4; ++s) {
    const double a = 0.5 * w[s];
    const std::uint64_t u = column[s];
    if (u != kFixedColumn) {
      std::uint8_t k = 0;
      while (k < row.count && row.columns[k] != u) ++k;
      if (k == row.count) {
        row.columns[k] = u;
        row.values[k] = 0.0;
        ++row.count;
      }
      row.values[k] -= a;
    } else {
      b[0] += a * fixed_uv[s][0];
      b[1] += a * fixed_uv[s][1];
    }
  }
  row.rhs = b;
  // Sort the (at most five) entries by column.
  for (std::uint8_t i = 1; i < row.count; ++i)
    for (std::uint8_t k = i; k > 0 && row.columns[k - 1] > row.columns[k]; --k) {
      std::swap(row.columns[k - 1], row.columns[k]);
      std::swap(row.values[k - 1], row.values[k]);
    }
  return row;
}

ConvexSystem assemble_system(const IsoSurface& surface, const FourStarNetwork& net,
                             const BoundaryMap& bmap, double alpha, const ProgressHook& hook) {
  Progress mon(hook);
  if (!std::isfinite(alpha))
    throw InvalidInput("system (6): alpha is not finite; pass a finite real");
  const TriMesh& mesh = surface.mesh;
  const std::size_t nv = mesh.num_vertices();
  if (net.num_vertices != nv || surface.tags.size() != nv)
    throw InvalidInput("system (6): the network was built from a different surface (" +
                       std::to_string(net.num_vertices) + " vs " + std::to_string(nv) +
                       " vertices)");
  if (bmap.uv.size() != bmap.loop.size())
    throw InvalidInput("system (6): the boundary map has " + std::to_string(bmap.uv.size()) +
                       " uv for " + std::to_string(bmap.loop.size()) + " loop vertices");
  ConvexSystem sys;
  sys.alpha = alpha;
  sys.num_vertices = static_cast<std::uint32_t>(nv);
  sys.boundary = bmap.loop;
  sys.boundary_uv = bmap.uv;
  // The system's big arrays are backed by all threads before their serial fills
  // (detail::reserve_backed): in a profile of the 1e6 relief on one thread, nine tenths of
  // assemble_system's own samples were those fills' stores to fresh 4 KiB pages.
  detail::reserve_backed(sys.vertex_boundary, nv);
  detail::reserve_backed(sys.vertex_unknown, nv);
  sys.vertex_boundary.assign(nv, kNone);
  for (std::size_t i = 0; i < bmap.loop.size(); ++i) {
    const std::uint32_t v = bmap.loop[i];
    if (v >= nv)
      throw InvalidInput("system (6): boundary vertex " + std::to_string(v) + " out of range");
    if (sys.vertex_boundary[v] != kNone)
      throw InvalidInput("system (6): " + vertex_text(surface, v) +
                         " appears twice in the boundary loop (the boundary is pinched: "
                         "not a disk)");
    if (!surface.tags[v].on_edge() || !net.on_boundary[v])
      throw InvalidInput("system (6): boundary loop " + vertex_text(surface, v) +
                         " is not a boundary vertex of the 4*-network");
    sys.vertex_boundary[v] = static_cast<std::uint32_t>(i);
  }

  // Unknowns: interior edge vertices, in increasing id. Counted over fixed blocks of
  // vertices, then numbered in parallel (the first bad vertex by id is the one reported).
  using Range = tbb::blocked_range<std::size_t>;
  constexpr std::size_t kBlock = 4096;
  const std::size_t vblocks = (nv + kBlock - 1) / kBlock;
  std::vector<std::size_t> block_unknowns(vblocks + 1, 0);
  std::vector<std::size_t> block_unmapped(vblocks, nv);  // first unmapped boundary vertex
  sys.vertex_unknown.assign(nv, kNone);
  tbb::parallel_for(Range(0, vblocks, 1), [&](const Range& range) {
    for (std::size_t blk = range.begin(); blk < range.end(); ++blk) {
      std::size_t count = 0;
      const std::size_t v1 = std::min(nv, (blk + 1) * kBlock);
      for (std::size_t v = blk * kBlock; v < v1; ++v) {
        if (!surface.tags[v].on_edge()) continue;
        if (net.on_boundary[v]) {
          if (sys.vertex_boundary[v] == kNone && block_unmapped[blk] == nv) block_unmapped[blk] = v;
          continue;
        }
        ++count;
      }
      block_unknowns[blk + 1] = count;
    }
  });
  for (std::size_t blk = 0; blk < vblocks; ++blk) {
    if (block_unmapped[blk] != nv)
      throw InvalidInput("system (6): " +
                         vertex_text(surface, static_cast<std::uint32_t>(block_unmapped[blk])) +
                         " is on the mesh boundary but not on the boundary loop given (the "
                         "surface has more than one boundary loop?)");
    block_unknowns[blk + 1] += block_unknowns[blk];
  }
  const std::size_t n = block_unknowns[vblocks];
  detail::reserve_backed(sys.unknown_vertex, n);
  sys.unknown_vertex.resize(n);
  tbb::parallel_for(Range(0, vblocks, 1), [&](const Range& range) {
    for (std::size_t blk = range.begin(); blk < range.end(); ++blk) {
      auto u = static_cast<std::uint32_t>(block_unknowns[blk]);
      const std::size_t v1 = std::min(nv, (blk + 1) * kBlock);
      for (std::size_t v = blk * kBlock; v < v1; ++v) {
        if (!surface.tags[v].on_edge() || net.on_boundary[v]) continue;
        sys.vertex_unknown[v] = u;
        sys.unknown_vertex[u++] = static_cast<std::uint32_t>(v);
      }
    }
  });
  detail::reserve_backed(sys.neighbours, n);
  detail::reserve_backed(sys.weights, n);
  detail::reserve_backed(sys.rhs, n);
  detail::reserve_backed(sys.symmetric_scale, n);
  sys.neighbours.resize(n);
  sys.weights.resize(n);
  sys.rhs.assign(n, Vec2{0.0, 0.0});
  sys.symmetric_scale.assign(n, 1.0);

  // Row sizes first (the diagonal and the distinct unknown neighbours, as system_row
  // merges them), so that the rows are then written straight into the CSR arrays. Profile
  // (1e6 relief, one thread): the rows' scratch array this replaced (88 B per row, written,
  // scanned serially, copied) was the largest part of the assembly's first touch of fresh
  // pages (clear_page_erms under populate), 134 of its 526 samples.
  const std::size_t rblocks = (n + kBlock - 1) / kBlock;
  detail::reserve_backed(sys.row_offsets, n + 1);
  sys.row_offsets.assign(n + 1, 0);
  std::vector<std::uint64_t> block_entries(rblocks + 1, 0);
  tbb::parallel_for(Range(0, rblocks, 1), [&](const Range& range) {
    for (std::size_t blk = range.begin(); blk < range.end(); ++blk) {
      std::uint64_t sum = 0;
      const std::size_t r1 = std::min(n, (blk + 1) * kBlock);
      for (std::size_t r = blk * kBlock; r < r1; ++r) {
        const auto& nb = net.neighbour[sys.unknown_vertex[r]];
        std::array<std::uint32_t, 5> cols{static_cast<std::uint32_t>(r)};
        std::uint8_t count = 1;
        for (int s = 0; s < 4; ++s) {
          if (nb[s] == kNone) break;  // an error row (reported below): its size is moot
          const std::uint32_t u = sys.vertex_unknown[nb[s]];
          if (u == kNone) continue;
          std::uint8_t k = 0;
          while (k < count && cols[k] != u) ++k;
          if (k == count) cols[count++] = u;
        }
        sys.row_offsets[r + 1] = count;
        sum += count;
      }
      block_entries[blk + 1] = sum;
    }
  });
  for (std::size_t blk = 0; blk < rblocks; ++blk) block_entries[blk + 1] += block_entries[blk];
  tbb::parallel_for(Range(0, rblocks, 1), [&](const Range& range) {
    for (std::size_t blk = range.begin(); blk < range.end(); ++blk) {
      std::uint64_t o = block_entries[blk];
      const std::size_t r1 = std::min(n, (blk + 1) * kBlock);
      for (std::size_t r = blk * kBlock; r < r1; ++r) {
        o += sys.row_offsets[r + 1];
        sys.row_offsets[r + 1] = o;
      }
    }
  });
  detail::reserve_backed(sys.columns, sys.row_offsets[n]);
  detail::reserve_backed(sys.values, sys.row_offsets[n]);
  sys.columns.resize(sys.row_offsets[n]);
  sys.values.resize(sys.row_offsets[n]);

  // The rows, in parallel over fixed blocks; each block keeps its first error and its
  // first too small weight (by row), and its smallest weight and largest log ratio.
  struct BlockCheck {
    std::size_t error_row, weak_row;
    RowError error = RowError::None;
    std::uint8_t error_slot = 0;
    double weak_min_weight = 1.0, weak_log_ratio = 0.0;
    double min_weight = 1.0, max_log_ratio = 0.0;
  };
  std::vector<BlockCheck> checks(rblocks, BlockCheck{n, n});
  const double rows_total = static_cast<double>(std::max<std::size_t>(n, 1));
  tbb::parallel_for(Range(0, rblocks, 1), [&](const Range& range) {
    for (std::size_t blk = range.begin(); blk < range.end(); ++blk) {
      mon.report("assemble", static_cast<double>(blk * kBlock) / rows_total);
      BlockCheck& bc = checks[blk];
      const std::size_t r1 = std::min(n, (blk + 1) * kBlock);
      for (std::size_t r = blk * kBlock; r < r1; ++r) {
        const std::uint32_t v = sys.unknown_vertex[r];
        const auto& nb = net.neighbour[v];
        sys.neighbours[r] = nb;
        std::array<Vec3, 4> q{};
        std::array<std::uint64_t, 4> column{};
        std::array<Vec2, 4> fixed{};
        RowError error = RowError::None;
        std::uint8_t error_slot = 0;
        for (std::uint8_t s = 0; s < 4 && error == RowError::None; ++s) {
          if (nb[s] == kNone) {
            error = RowError::MissingNeighbour;
            error_slot = s;
            break;
          }
          q[s] = mesh.positions[nb[s]];
          const std::uint32_t u = sys.vertex_unknown[nb[s]];
          column[s] = u == kNone ? kFixedColumn : u;
          if (u != kNone) continue;
          const std::uint32_t bi = sys.vertex_boundary[nb[s]];
          if (bi == kNone) {
            // Not an unknown and not on the loop: a cell vertex, or an unmapped boundary one.
            if (surface.tags[nb[s]].on_edge() && net.on_boundary[nb[s]]) {
              error = RowError::Unmapped;
              error_slot = s;
            }
            continue;
          }
          fixed[s] = sys.boundary_uv[bi];
        }
        SystemRow sr;
        if (error == RowError::None) {
          sr = system_row(r, mesh.positions[v], q, column, fixed, alpha);
          if (sr.bad_slot >= 0) {
            error = sr.not_finite ? RowError::NotFinite : RowError::ZeroLength;
            error_slot = static_cast<std::uint8_t>(sr.bad_slot);
          }
        }
        if (error != RowError::None) {
          if (bc.error == RowError::None) {
            bc.error = error;
            bc.error_row = r;
            bc.error_slot = error_slot;
          }
          continue;
        }
        const std::uint64_t o = sys.row_offsets[r];
        if (o + sr.count != sys.row_offsets[r + 1])
          throw std::logic_error("system (6): row " + std::to_string(r) +
                                 " has another size than counted");
        sys.weights[r] = sr.weights;
        sys.symmetric_scale[r] = sr.symmetric_scale;
        bc.min_weight = std::min(bc.min_weight, sr.min_weight);
        bc.max_log_ratio = std::max(bc.max_log_ratio, sr.max_log_ratio);
        if (bc.weak_row == n && sr.min_weight < kMinWeight) {
          bc.weak_row = r;
          bc.weak_min_weight = sr.min_weight;
          bc.weak_log_ratio = sr.max_log_ratio;
        }
        for (std::uint8_t k = 0; k < sr.count; ++k) {
          sys.columns[o + k] = static_cast<std::uint32_t>(sr.columns[k]);
          sys.values[o + k] = sr.values[k];
        }
        sys.rhs[r] = sr.rhs;
      }
    }
  });

  // The first error in row order.
  for (const BlockCheck& bc : checks) {
    if (bc.error == RowError::None) continue;
    const std::uint32_t v = sys.unknown_vertex[bc.error_row];
    const int s = bc.error_slot;
    const auto plane = vertex_planes(surface.tags[v])[static_cast<std::size_t>(s / 2)];
    const char* fam = plane.family == 0 ? "x" : plane.family == 1 ? "y" : "z";
    const std::string where = " in the plane " + std::string(fam) + " = " +
                              std::to_string(plane.index);
    switch (bc.error) {
      case RowError::MissingNeighbour:
        throw InvalidInput("system (6): interior " + vertex_text(surface, v) + " has no " +
                           (s % 2 ? "next" : "previous") + " network neighbour" + where +
                           " (Theorem 2 violated: interior vertices need valence 4)");
      case RowError::ZeroLength:
        throw InvalidInput("system (6): the network edge from " + vertex_text(surface, v) +
                           " to " + vertex_text(surface, net.neighbour[v][s]) + where +
                           " has zero length (coincident points); the weights |a,b,c| need "
                           "distinct points: extract with an edge clamp >= 1e-3 or merge "
                           "the duplicate vertices");
      case RowError::NotFinite:
        throw InvalidInput("system (6): " + vertex_text(surface, v) + " or its neighbour " +
                           std::to_string(net.neighbour[v][s]) + where +
                           " has a non-finite position");
      case RowError::Unmapped:
        throw InvalidInput("system (6): " + vertex_text(surface, net.neighbour[v][s]) +
                           " is on the mesh boundary but not on the boundary loop given");
      case RowError::None: break;
    }
  }
  // Weights too small to carry (kMinWeight): report the first such row and the largest
  // |alpha| this surface takes, ln(1 / kMinWeight) / max |ln(d+ / d-)| (the smallest
  // weight being about (d_short / d_long)^|alpha|).
  const BlockCheck* weak = nullptr;
  double max_log_ratio = 0.0;
  for (const BlockCheck& bc : checks) {
    sys.min_weight = std::min(sys.min_weight, bc.min_weight);
    max_log_ratio = std::max(max_log_ratio, bc.max_log_ratio);
    if (!weak && bc.weak_row < n) weak = &bc;
  }
  if (weak) {
    std::ostringstream m;
    m << "system (6): alpha = " << alpha << " makes the weight |a,b,c| of "
      << vertex_text(surface, sys.unknown_vertex[weak->weak_row]) << " " << weak->weak_min_weight
      << ", below " << kMinWeight << " (its network edges' lengths differ by a factor "
      << std::exp(weak->weak_log_ratio) << "): (6) would be numerically singular. Use "
      << "|alpha| <= " << std::log(1.0 / kMinWeight) / max_log_ratio << " for this surface";
    throw InvalidInput(m.str());
  }
  double bb = 0.0;
  for (const Vec2& b : sys.rhs) bb += b[0] * b[0] + b[1] * b[1];
  sys.rhs_norm = std::sqrt(bb);

  // Cell vertices: their mesh neighbours, from the triangles (gathered over fixed blocks of
  // triangles in parallel; sorted, so the order of the blocks does not matter).
  const std::size_t nt = mesh.num_triangles();
  constexpr std::size_t kTriBlock = 1 << 15;
  std::vector<std::vector<std::uint64_t>> block_pairs((nt + kTriBlock - 1) / kTriBlock);
  tbb::parallel_for(Range(0, block_pairs.size(), 1), [&](const Range& range) {
    for (std::size_t blk = range.begin(); blk < range.end(); ++blk) {
      std::vector<std::uint64_t>& out = block_pairs[blk];
      const std::size_t t1 = std::min(nt, (blk + 1) * kTriBlock);
      for (std::size_t i = blk * kTriBlock; i < t1; ++i) {
        const Triangle& t = mesh.triangles[i];
        for (int e = 0; e < 3; ++e) {
          const std::uint32_t c = t[e];
          if (surface.tags[c].on_edge()) continue;
          for (int o = 1; o < 3; ++o) {
            const std::uint32_t w = t[(e + o) % 3];
            if (w != c) out.push_back((std::uint64_t{c} << 32) | w);
          }
        }
      }
    }
  });
  std::vector<std::uint64_t> pairs;
  {
    std::size_t total = 0;
    for (const auto& b : block_pairs) total += b.size();
    pairs.reserve(total);
    for (auto& b : block_pairs) {
      pairs.insert(pairs.end(), b.begin(), b.end());
      b = {};
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  for (std::size_t i = 0; i < pairs.size();) {
    const auto c = static_cast<std::uint32_t>(pairs[i] >> 32);
    sys.cell_vertices.push_back(c);
    for (; i < pairs.size() && (pairs[i] >> 32) == c; ++i) {
      const auto w = static_cast<std::uint32_t>(pairs[i] & 0xffffffffu);
      if (!surface.tags[w].on_edge())
        throw InvalidInput("system (6): cell " + vertex_text(surface, c) +
                           " is adjacent to cell " + vertex_text(surface, w) +
                           "; a cell vertex's row is the mean of its edge-vertex neighbours "
                           "(marching cubes never joins two cell vertices)");
      if (sys.vertex_unknown[w] == kNone && sys.vertex_boundary[w] == kNone)
        throw InvalidInput("system (6): cell " + vertex_text(surface, c) + " has neighbour " +
                           vertex_text(surface, w) + " that is neither interior nor boundary");
      sys.cell_neighbours.push_back(w);
    }
    sys.cell_offsets.push_back(static_cast<std::uint32_t>(sys.cell_neighbours.size()));
  }
  mon.done("assemble");
  return sys;
}

namespace detail {

double relative_residual(const ConvexSystem& sys, std::span<const Vec2> x,
                         std::span<double> partial) {
  const std::size_t n = sys.unknowns();
  if (x.size() != n)
    throw InvalidInput("relative_residual: " + std::to_string(x.size()) + " values for " +
                       std::to_string(n) + " unknowns");
  const std::size_t blocks = residual_blocks(sys);
  // Fixed blocks, each summed in row order, then the blocks in order: the same bits for
  // any number of threads.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
    for (std::size_t b = range.begin(); b < range.end(); ++b) {
      double s = 0.0;
      const std::size_t end = std::min(n, (b + 1) * kResidualBlock);
      for (std::size_t r = b * kResidualBlock; r < end; ++r) {
        double ru = sys.rhs[r][0], rv = sys.rhs[r][1];
        for (std::uint64_t k = sys.row_offsets[r]; k < sys.row_offsets[r + 1]; ++k) {
          const Vec2& xc = x[sys.columns[k]];
          ru -= sys.values[k] * xc[0];
          rv -= sys.values[k] * xc[1];
        }
        s += ru * ru + rv * rv;
      }
      partial[b] = s;
    }
  });
  double s = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) s += partial[b];
  const double num = std::sqrt(s);
  if (sys.rhs_norm > 0.0) return num / sys.rhs_norm;
  return num;  // rhs zero: the absolute residual (0 for the exact solution x = 0)
}

}  // namespace detail

double relative_residual(const ConvexSystem& sys, std::span<const Vec2> x) {
  std::vector<double> partial(detail::residual_blocks(sys));
  return detail::relative_residual(sys, x, partial);
}

std::vector<Vec2> compose_uv(const ConvexSystem& sys, std::span<const Vec2> x) {
  if (x.size() != sys.unknowns())
    throw InvalidInput("compose_uv: " + std::to_string(x.size()) + " values for " +
                       std::to_string(sys.unknowns()) + " unknowns");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Vec2> uv;
  detail::reserve_backed(uv, sys.num_vertices);  // fresh pages backed by all threads
  uv.assign(sys.num_vertices, Vec2{nan, nan});
  for (std::size_t r = 0; r < sys.unknowns(); ++r) uv[sys.unknown_vertex[r]] = x[r];
  for (std::size_t i = 0; i < sys.boundary.size(); ++i) uv[sys.boundary[i]] = sys.boundary_uv[i];
  for (std::size_t c = 0; c < sys.cell_vertices.size(); ++c) {
    Vec2 m{0.0, 0.0};
    const std::uint32_t b = sys.cell_offsets[c], e = sys.cell_offsets[c + 1];
    for (std::uint32_t k = b; k < e; ++k) {
      m[0] += uv[sys.cell_neighbours[k]][0];
      m[1] += uv[sys.cell_neighbours[k]][1];
    }
    const double inv = 1.0 / static_cast<double>(e - b);
    uv[sys.cell_vertices[c]] = {m[0] * inv, m[1] * inv};
  }
  return uv;
}

UvDistance uv_distance(std::span<const Vec2> a, std::span<const Vec2> b) {
  if (a.size() != b.size())
    throw InvalidInput("uv_distance: sizes differ (" + std::to_string(a.size()) + " vs " +
                       std::to_string(b.size()) + ")");
  UvDistance d;
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double e = std::hypot(a[i][0] - b[i][0], a[i][1] - b[i][1]);
    d.max = std::max(d.max, e);
    s += e * e;
  }
  d.rms = a.empty() ? 0.0 : std::sqrt(s / static_cast<double>(a.size()));
  return d;
}

}  // namespace isoparam
