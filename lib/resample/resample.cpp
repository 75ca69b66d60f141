// The inverse map: a uniform bucket grid over the uv triangles (count, scan, fill, then each
// bucket sorted, so its order never depends on threads), queried in parallel over grid rows.
//
// Buckets span the grid's box (points outside it are never queried), so triangles outside
// the box are not indexed. Each triangle is entered in every bucket its uv bounding box,
// widened by the inside tolerance, overlaps; bucket coordinates come from one monotone
// formula for points and boxes, so a point's bucket always lists every triangle that may
// hold it.
#include "isoparam/resample.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/detail/timing.hpp"

namespace isoparam {

namespace {

using detail::Clock;
using detail::seconds_since;

bool finite2(const Vec2& p) { return std::isfinite(p[0]) && std::isfinite(p[1]); }
bool finite3(const Vec3& p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

double cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

/// Twice the signed uv area of triangle t, or 0 when it is degenerate (zero, tiny against
/// its longest edge, or not finite).
double signed_area2(const Vec2& a, const Vec2& b, const Vec2& c) {
  if (!finite2(a) || !finite2(b) || !finite2(c)) return 0.0;
  const double a2 = cross2(b[0] - a[0], b[1] - a[1], c[0] - a[0], c[1] - a[1]);
  const auto sq = [](const Vec2& p, const Vec2& q) {
    return (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]);
  };
  const double longest = std::max({sq(a, b), sq(b, c), sq(c, a)});
  if (!std::isfinite(a2) || !(std::abs(a2) > 1e-15 * longest)) return 0.0;
  return a2;
}

/// Bucket coordinate of x along one axis: floor((x - lo) * inv), clamped to [0, n - 1].
std::int64_t bucket_of(double x, double lo, double inv, std::int64_t n) {
  const double f = std::floor((x - lo) * inv);
  if (!(f >= 0.0)) return 0;  // also NaN
  if (f >= static_cast<double>(n - 1)) return n - 1;
  return static_cast<std::int64_t>(f);
}

struct BucketIndex {
  std::int64_t cols = 1, rows = 1;
  double u0 = 0.0, v0 = 0.0, inv_du = 1.0, inv_dv = 1.0;
  std::vector<std::uint64_t> start;    // cols * rows + 1
  std::vector<std::uint32_t> entries;  // triangle ids, ascending within a bucket
};

struct TriBuckets {
  std::int64_t bu0 = 0, bu1 = -1, bv0 = 0, bv1 = -1;  // inclusive; empty if bu1 < bu0
  std::uint64_t count() const {
    return bu1 < bu0 || bv1 < bv0 ? 0
                                  : static_cast<std::uint64_t>((bu1 - bu0 + 1) * (bv1 - bv0 + 1));
  }
};

void check_mesh_and_uv(const TriMesh& mesh, std::span<const Vec2> uv, const char* what) {
  const std::size_t nv = mesh.num_vertices();
  if (uv.size() != nv)
    throw InvalidInput(std::string(what) + ": " + std::to_string(uv.size()) + " uv points for " +
                       std::to_string(nv) + " mesh vertices; pass one uv point per vertex");
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (std::uint32_t v : mesh.triangles[t])
      if (v >= nv)
        throw InvalidInput(std::string(what) + ": triangle " + std::to_string(t) +
                           " refers to vertex " + std::to_string(v) + " but the mesh has " +
                           std::to_string(nv) + " vertices");
  for (std::size_t v = 0; v < nv; ++v)
    if (!finite3(mesh.positions[v]))
      throw InvalidInput(std::string(what) + ": position of vertex " + std::to_string(v) +
                         " is not finite; remove or repair it");
}

}  // namespace

std::string to_string(GridDomain d) {
  switch (d) {
    case GridDomain::UvBounds:
      return "bounds";
    case GridDomain::UnitSquare:
      return "square";
    case GridDomain::UnitDisk:
      return "disk";
    case GridDomain::Custom:
      return "custom";
  }
  return "unknown";
}

GridDomain parse_grid_domain(const std::string& name) {
  if (name == "bounds") return GridDomain::UvBounds;
  if (name == "square") return GridDomain::UnitSquare;
  if (name == "disk") return GridDomain::UnitDisk;
  throw InvalidInput("grid domain '" + name +
                     "' is not one of: bounds (the uv bounding box), square ([0,1]^2), "
                     "disk ([-1,1]^2)");
}

void ResampleOptions::validate() const {
  if (rows < 2 || rows > 65536 || cols < 2 || cols > 65536)
    throw InvalidInput("resample: grid " + std::to_string(rows) + " x " + std::to_string(cols) +
                       " is out of range; rows and columns must be in [2, 65536]");
  if (static_cast<std::uint64_t>(rows) * cols > std::numeric_limits<std::uint32_t>::max() - 1ull)
    throw InvalidInput("resample: grid " + std::to_string(rows) + " x " + std::to_string(cols) +
                       " has more than 2^32 - 2 points; use a smaller grid");
  if (domain == GridDomain::Custom) {
    if (!(std::isfinite(box.u0) && std::isfinite(box.u1) && std::isfinite(box.v0) &&
          std::isfinite(box.v1) && box.u0 < box.u1 && box.v0 < box.v1))
      throw InvalidInput("resample: custom box [" + format_double(box.u0) + ", " +
                         format_double(box.u1) + "] x [" + format_double(box.v0) + ", " +
                         format_double(box.v1) + "] must be finite with u0 < u1 and v0 < v1");
  }
  if (!(inside_tolerance >= 0.0 && inside_tolerance <= 1e-3))
    throw InvalidInput("resample: inside_tolerance " + format_double(inside_tolerance) +
                       " must be in [0, 1e-3]");
  if (!(buckets_per_triangle >= 0.01 && buckets_per_triangle <= 64.0))
    throw InvalidInput("resample: buckets_per_triangle " + format_double(buckets_per_triangle) +
                       " must be in [0.01, 64]");
}

UvBox grid_box(std::span<const Vec2> uv, const ResampleOptions& options) {
  options.validate();
  switch (options.domain) {
    case GridDomain::UnitSquare:
      return {0.0, 0.0, 1.0, 1.0};
    case GridDomain::UnitDisk:
      return {-1.0, -1.0, 1.0, 1.0};
    case GridDomain::Custom:
      return options.box;
    case GridDomain::UvBounds:
      break;
  }
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  for (const Vec2& p : uv)
    if (finite2(p))
      for (int a = 0; a < 2; ++a) {
        lo[a] = std::min(lo[a], p[a]);
        hi[a] = std::max(hi[a], p[a]);
      }
  if (!(lo[0] < hi[0] && lo[1] < hi[1]))
    throw InvalidInput("resample: the uv points span no area (" + std::to_string(uv.size()) +
                       " points; u in [" + format_double(lo[0]) + ", " + format_double(hi[0]) +
                       "], v in [" + format_double(lo[1]) + ", " + format_double(hi[1]) +
                       "]); parameterize the surface first or give a custom box");
  return {lo[0], lo[1], hi[0], hi[1]};
}

ResampledGrid resample(const TriMesh& mesh, std::span<const Vec2> uv,
                       const ResampleOptions& options,
                       std::span<const std::span<const double>> attributes) {
  options.validate();
  check_mesh_and_uv(mesh, uv, "resample");
  const std::size_t nv = mesh.num_vertices();
  for (std::size_t a = 0; a < attributes.size(); ++a) {
    if (attributes[a].size() != nv)
      throw InvalidInput("resample: attribute " + std::to_string(a) + " has " +
                         std::to_string(attributes[a].size()) + " values for " +
                         std::to_string(nv) + " vertices; pass one value per vertex");
    for (std::size_t v = 0; v < nv; ++v)
      if (!std::isfinite(attributes[a][v]))
        throw InvalidInput("resample: attribute " + std::to_string(a) +
                           " is not finite at vertex " + std::to_string(v));
  }
  if (mesh.triangles.size() >= std::numeric_limits<std::uint32_t>::max())
    throw InvalidInput("resample: more than 2^32 - 2 triangles");

  const auto t_index = Clock::now();
  ResampledGrid g;
  g.rows = options.rows;
  g.cols = options.cols;
  g.box = grid_box(uv, options);
  const std::size_t nt = mesh.triangles.size();
  g.stats.uv_triangles = nt;

  // Signed areas, orientation, degenerate count.
  std::vector<double> area2(nt);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const auto& range) {
    for (std::size_t t = range.begin(); t != range.end(); ++t) {
      const Triangle& tri = mesh.triangles[t];
      area2[t] = signed_area2(uv[tri[0]], uv[tri[1]], uv[tri[2]]);
    }
  });
  std::uint64_t ccw = 0, cw = 0;
  for (double a : area2) {
    ccw += a > 0.0;
    cw += a < 0.0;
  }
  g.stats.degenerate_uv_triangles = nt - ccw - cw;
  g.orientation = cw > ccw ? -1 : 1;

  // Bucket grid over the box.
  const UvBox& box = g.box;
  const double width = box.u1 - box.u0, height = box.v1 - box.v0;
  const double tol = options.inside_tolerance;
  std::vector<TriBuckets> cover(nt);
  BucketIndex index;
  index.u0 = box.u0;
  index.v0 = box.v0;
  {
    // Count the triangles that touch the box to size the bucket grid.
    std::vector<std::uint8_t> touches(nt, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const auto& range) {
      for (std::size_t t = range.begin(); t != range.end(); ++t) {
        if (area2[t] == 0.0) continue;
        const Triangle& tri = mesh.triangles[t];
        const Vec2 &a = uv[tri[0]], &b = uv[tri[1]], &c = uv[tri[2]];
        const double lo_u = std::min({a[0], b[0], c[0]}), hi_u = std::max({a[0], b[0], c[0]});
        const double lo_v = std::min({a[1], b[1], c[1]}), hi_v = std::max({a[1], b[1], c[1]});
        const double pad = (2.0 * tol + 1e-12) * std::max(hi_u - lo_u, hi_v - lo_v) +
                           1e-13 * std::max(width, height);
        if (hi_u + pad < box.u0 || lo_u - pad > box.u1 || hi_v + pad < box.v0 ||
            lo_v - pad > box.v1)
          continue;
        touches[t] = 1;
      }
    });
    std::uint64_t indexed = 0;
    for (std::uint8_t x : touches) indexed += x;
    const double target =
        std::clamp(static_cast<double>(indexed) * options.buckets_per_triangle, 1.0,
                   std::min(static_cast<double>(g.rows) * g.cols, 16777216.0));
    const double aspect = width / height;
    index.cols = std::clamp<std::int64_t>(
        static_cast<std::int64_t>(std::ceil(std::sqrt(target * aspect))), 1, 65536);
    index.rows = std::clamp<std::int64_t>(
        static_cast<std::int64_t>(std::ceil(target / static_cast<double>(index.cols))), 1, 65536);
    index.inv_du = static_cast<double>(index.cols) / width;
    index.inv_dv = static_cast<double>(index.rows) / height;

    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const auto& range) {
      for (std::size_t t = range.begin(); t != range.end(); ++t) {
        if (!touches[t]) continue;
        const Triangle& tri = mesh.triangles[t];
        const Vec2 &a = uv[tri[0]], &b = uv[tri[1]], &c = uv[tri[2]];
        const double lo_u = std::min({a[0], b[0], c[0]}), hi_u = std::max({a[0], b[0], c[0]});
        const double lo_v = std::min({a[1], b[1], c[1]}), hi_v = std::max({a[1], b[1], c[1]});
        const double pad = (2.0 * tol + 1e-12) * std::max(hi_u - lo_u, hi_v - lo_v) +
                           1e-13 * std::max(width, height);
        TriBuckets& tb = cover[t];
        tb.bu0 = bucket_of(lo_u - pad, index.u0, index.inv_du, index.cols);
        tb.bu1 = bucket_of(hi_u + pad, index.u0, index.inv_du, index.cols);
        tb.bv0 = bucket_of(lo_v - pad, index.v0, index.inv_dv, index.rows);
        tb.bv1 = bucket_of(hi_v + pad, index.v0, index.inv_dv, index.rows);
      }
    });
  }
  const std::size_t nb = static_cast<std::size_t>(index.cols * index.rows);
  g.stats.bucket_cols = static_cast<std::uint32_t>(index.cols);
  g.stats.bucket_rows = static_cast<std::uint32_t>(index.rows);
  {
    // Count per bucket, scan, fill, then sort each bucket (the fill order is the threads').
    std::vector<std::atomic<std::uint64_t>> counts(nb);
    for (auto& x : counts) x.store(0, std::memory_order_relaxed);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const auto& range) {
      for (std::size_t t = range.begin(); t != range.end(); ++t) {
        const TriBuckets& tb = cover[t];
        for (std::int64_t bv = tb.bv0; bv <= tb.bv1; ++bv)
          for (std::int64_t bu = tb.bu0; bu <= tb.bu1; ++bu)
            counts[static_cast<std::size_t>(bv * index.cols + bu)].fetch_add(
                1, std::memory_order_relaxed);
      }
    });
    index.start.assign(nb + 1, 0);
    for (std::size_t b = 0; b < nb; ++b)
      index.start[b + 1] = index.start[b] + counts[b].load(std::memory_order_relaxed);
    const std::uint64_t total = index.start[nb];
    g.stats.bucket_entries = total;
    index.entries.resize(total);
    for (std::size_t b = 0; b < nb; ++b) counts[b].store(index.start[b], std::memory_order_relaxed);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nt, 4096), [&](const auto& range) {
      for (std::size_t t = range.begin(); t != range.end(); ++t) {
        const TriBuckets& tb = cover[t];
        for (std::int64_t bv = tb.bv0; bv <= tb.bv1; ++bv)
          for (std::int64_t bu = tb.bu0; bu <= tb.bu1; ++bu) {
            const std::uint64_t slot =
                counts[static_cast<std::size_t>(bv * index.cols + bu)].fetch_add(
                    1, std::memory_order_relaxed);
            index.entries[slot] = static_cast<std::uint32_t>(t);
          }
      }
    });
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 1024), [&](const auto& range) {
      for (std::size_t b = range.begin(); b != range.end(); ++b)
        std::sort(index.entries.begin() + static_cast<std::ptrdiff_t>(index.start[b]),
                  index.entries.begin() + static_cast<std::ptrdiff_t>(index.start[b + 1]));
    });
  }
  g.stats.index_seconds = seconds_since(t_index);

  // Queries, one grid row at a time.
  const auto t_query = Clock::now();
  const std::size_t np = static_cast<std::size_t>(g.rows) * g.cols;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  g.positions.assign(np, Vec3{nan, nan, nan});
  g.inside.assign(np, 0);
  g.triangle.assign(np, kNoTriangle);
  g.weights.assign(np, Vec3{0.0, 0.0, 0.0});
  g.attributes.assign(attributes.size(), std::vector<double>(np, nan));
  std::vector<std::uint64_t> row_tested(g.rows, 0), row_multi(g.rows, 0), row_inside(g.rows, 0);

  Progress mon(options.progress_hook);
  mon.report("resample", 0.0);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, g.rows, 1), [&](const auto& range) {
    for (std::uint32_t r = range.begin(); r != range.end(); ++r) {
      mon.report("resample", static_cast<double>(r) / static_cast<double>(g.rows));
      std::uint64_t tested = 0, multi = 0, inside = 0;
      for (std::uint32_t c = 0; c < g.cols; ++c) {
        const Vec2 p = g.uv(r, c);
        const std::int64_t bu = bucket_of(p[0], index.u0, index.inv_du, index.cols);
        const std::int64_t bv = bucket_of(p[1], index.v0, index.inv_dv, index.rows);
        const std::size_t b = static_cast<std::size_t>(bv * index.cols + bu);
        double best = -std::numeric_limits<double>::infinity();
        std::uint32_t best_t = kNoTriangle;
        Vec3 best_w{0.0, 0.0, 0.0};
        int deep = 0;
        for (std::uint64_t e = index.start[b]; e < index.start[b + 1]; ++e) {
          const std::uint32_t t = index.entries[e];
          const Triangle& tri = mesh.triangles[t];
          const Vec2 &A = uv[tri[0]], &B = uv[tri[1]], &C = uv[tri[2]];
          ++tested;
          const double inv = 1.0 / area2[t];
          const double w0 = cross2(B[0] - p[0], B[1] - p[1], C[0] - p[0], C[1] - p[1]) * inv;
          const double w1 = cross2(C[0] - p[0], C[1] - p[1], A[0] - p[0], A[1] - p[1]) * inv;
          const double w2 = cross2(A[0] - p[0], A[1] - p[1], B[0] - p[0], B[1] - p[1]) * inv;
          const double m = std::min({w0, w1, w2});
          if (m > tol) ++deep;
          if (m > best) {  // entries ascend, so ties keep the lowest triangle index
            best = m;
            best_t = t;
            best_w = {w0, w1, w2};
          }
        }
        if (deep > 1) ++multi;
        if (best_t == kNoTriangle || !(best >= -tol)) continue;
        // Clamp and renormalize: a convex combination, on the triangle.
        Vec3 w{std::max(best_w[0], 0.0), std::max(best_w[1], 0.0), std::max(best_w[2], 0.0)};
        const double s = w[0] + w[1] + w[2];
        w = {w[0] / s, w[1] / s, w[2] / s};
        const Triangle& tri = mesh.triangles[best_t];
        const Vec3 &P0 = mesh.positions[tri[0]], &P1 = mesh.positions[tri[1]],
                   &P2 = mesh.positions[tri[2]];
        const std::size_t i = g.index(r, c);
        g.positions[i] = {w[0] * P0[0] + w[1] * P1[0] + w[2] * P2[0],
                          w[0] * P0[1] + w[1] * P1[1] + w[2] * P2[1],
                          w[0] * P0[2] + w[1] * P1[2] + w[2] * P2[2]};
        g.inside[i] = 1;
        g.triangle[i] = best_t;
        g.weights[i] = w;
        for (std::size_t a = 0; a < attributes.size(); ++a) {
          const auto& f = attributes[a];
          g.attributes[a][i] = w[0] * f[tri[0]] + w[1] * f[tri[1]] + w[2] * f[tri[2]];
        }
        ++inside;
      }
      row_tested[r] = tested;
      row_multi[r] = multi;
      row_inside[r] = inside;
    }
  });
  for (std::uint32_t r = 0; r < g.rows; ++r) {
    g.stats.candidates_tested += row_tested[r];
    g.stats.multiply_covered += row_multi[r];
    g.inside_count += row_inside[r];
  }
  g.outside_count = np - g.inside_count;
  g.stats.query_seconds = seconds_since(t_query);
  mon.done("resample");
  return g;
}

std::vector<double> interpolate_attribute(const ResampledGrid& grid, const TriMesh& mesh,
                                          std::span<const double> values) {
  const std::size_t nv = mesh.num_vertices();
  if (values.size() != nv)
    throw InvalidInput("interpolate_attribute: " + std::to_string(values.size()) + " values for " +
                       std::to_string(nv) + " vertices; pass one per vertex");
  const std::size_t np = grid.triangle.size();
  if (grid.weights.size() != np)
    throw InvalidInput(
        "interpolate_attribute: the grid's triangle and weight arrays differ in size");
  std::vector<double> out(np, std::numeric_limits<double>::quiet_NaN());
  std::atomic<bool> bad{false};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, np, 8192), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const std::uint32_t t = grid.triangle[i];
      if (t == kNoTriangle) continue;
      if (t >= mesh.triangles.size()) {
        bad.store(true, std::memory_order_relaxed);
        continue;
      }
      const Triangle& tri = mesh.triangles[t];
      const Vec3& w = grid.weights[i];
      out[i] = w[0] * values[tri[0]] + w[1] * values[tri[1]] + w[2] * values[tri[2]];
    }
  });
  if (bad.load())
    throw InvalidInput(
        "interpolate_attribute: the grid refers to triangles this mesh does not have "
        "(" +
        std::to_string(mesh.triangles.size()) +
        " triangles); pass the mesh the grid was resampled from");
  return out;
}

std::vector<std::array<std::uint32_t, 4>> grid_quads(const ResampledGrid& grid) {
  std::vector<std::array<std::uint32_t, 4>> quads;
  if (grid.rows < 2 || grid.cols < 2) return quads;
  const std::uint32_t M = grid.cols;
  for (std::uint32_t r = 0; r + 1 < grid.rows; ++r)
    for (std::uint32_t c = 0; c + 1 < M; ++c) {
      const std::uint32_t a = r * M + c, b = a + 1, d = a + M, e = d + 1;
      if (!(grid.inside[a] && grid.inside[b] && grid.inside[d] && grid.inside[e])) continue;
      if (grid.orientation >= 0)
        quads.push_back({a, b, e, d});
      else
        quads.push_back({a, d, e, b});
    }
  return quads;
}

std::vector<Vec3> placeholder_positions(const ResampledGrid& grid) {
  const std::size_t np = grid.positions.size();
  std::vector<Vec3> out = grid.positions;
  if (grid.inside_count == np) return out;
  if (grid.inside_count == 0) {
    std::fill(out.begin(), out.end(), Vec3{0.0, 0.0, 0.0});
    return out;
  }
  std::vector<std::uint32_t> source(np, kNoTriangle);
  std::vector<std::uint32_t> queue;
  queue.reserve(np);
  for (std::size_t i = 0; i < np; ++i)
    if (grid.inside[i]) {
      source[i] = static_cast<std::uint32_t>(i);
      queue.push_back(static_cast<std::uint32_t>(i));
    }
  const std::uint32_t M = grid.cols, N = grid.rows;
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const std::uint32_t i = queue[head];
    const std::uint32_t r = i / M, c = i % M;
    const auto visit = [&](std::uint32_t j) {
      if (source[j] == kNoTriangle) {
        source[j] = source[i];
        queue.push_back(j);
      }
    };
    if (c > 0) visit(i - 1);
    if (c + 1 < M) visit(i + 1);
    if (r > 0) visit(i - M);
    if (r + 1 < N) visit(i + M);
  }
  for (std::size_t i = 0; i < np; ++i)
    if (!grid.inside[i]) out[i] = grid.positions[source[i]];
  return out;
}

TriMesh grid_mesh(const ResampledGrid& grid) {
  TriMesh m;
  const std::vector<Vec3> placeholders = placeholder_positions(grid);
  m.positions.assign(placeholders.begin(), placeholders.end());
  const auto quads = grid_quads(grid);
  m.triangles.reserve(2 * quads.size());
  const auto d2 = [&](std::uint32_t a, std::uint32_t b) {
    const Vec3 &p = grid.positions[a], &q = grid.positions[b];
    return (p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
           (p[2] - q[2]) * (p[2] - q[2]);
  };
  for (const auto& q : quads) {
    if (d2(q[0], q[2]) <= d2(q[1], q[3])) {
      m.triangles.push_back({q[0], q[1], q[2]});
      m.triangles.push_back({q[0], q[2], q[3]});
    } else {
      m.triangles.push_back({q[0], q[1], q[3]});
      m.triangles.push_back({q[1], q[2], q[3]});
    }
  }
  return m;
}

std::vector<Vec2> grid_uv(const ResampledGrid& grid) {
  std::vector<Vec2> out(static_cast<std::size_t>(grid.rows) * grid.cols);
  for (std::uint32_t r = 0; r < grid.rows; ++r)
    for (std::uint32_t c = 0; c < grid.cols; ++c) out[grid.index(r, c)] = grid.uv(r, c);
  return out;
}

}  // namespace isoparam
