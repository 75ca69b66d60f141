// Multi-chart output (charts.hpp): shelf packing of parameterized disks into the unit
// square, the packed mesh (its picture is in lib/viz: pictures.hpp).
#include "isoparam/charts.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <numeric>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"

namespace isoparam {

void PackOptions::validate() const {
  if (!(gap >= 0.0 && gap < 0.2))
    throw InvalidInput("pack: gap must be in [0, 0.2), got " + format_double(gap));
}

namespace {

struct Rect {
  double w = 0, h = 0;
};

struct Layout {
  std::vector<Vec2> pos;
  double side = 0;
};

/// Shelves of width `width`, rectangles in `order`, gap g around and between them.
Layout shelf(const std::vector<Rect>& rects, const std::vector<std::size_t>& order, double width,
             double g) {
  Layout l;
  l.pos.assign(rects.size(), Vec2{0, 0});
  double x = g, y = g, shelf_h = 0, used_w = 0;
  for (const std::size_t i : order) {
    const Rect& r = rects[i];
    if (x > g && x + r.w + g > width) {
      y += shelf_h + g;
      x = g;
      shelf_h = 0;
    }
    l.pos[i] = {x, y};
    x += r.w + g;
    used_w = std::max(used_w, x);
    shelf_h = std::max(shelf_h, r.h);
  }
  l.side = std::max(used_w, y + shelf_h + g);
  return l;
}

Layout best_shelf(const std::vector<Rect>& rects, const std::vector<std::size_t>& order, double g) {
  double max_w = 0, sum_w = 0;
  for (const Rect& r : rects) {
    max_w = std::max(max_w, r.w);
    sum_w += r.w;
  }
  const double lo = max_w + 2 * g, hi = sum_w + static_cast<double>(rects.size() + 1) * g;
  Layout best = shelf(rects, order, hi, g);
  const int steps = 64;
  for (int s = 0; s <= steps; ++s) {
    const double w = lo * std::pow(hi / lo, static_cast<double>(s) / steps);
    Layout l = shelf(rects, order, w, g);
    if (l.side < best.side) best = std::move(l);
  }
  return best;
}

double uv_area(const TriMesh& mesh, std::span<const Vec2> uv) {
  double a = 0;
  for (const Triangle& t : mesh.triangles) {
    const Vec2& p = uv[t[0]];
    const Vec2& q = uv[t[1]];
    const Vec2& r = uv[t[2]];
    a += 0.5 * std::abs((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]));
  }
  return a;
}

double mesh_area(const TriMesh& mesh) {
  double a = 0;
  for (const Triangle& t : mesh.triangles) {
    const Vec3& p = mesh.positions[t[0]];
    const Vec3& q = mesh.positions[t[1]];
    const Vec3& r = mesh.positions[t[2]];
    const Vec3 u{q[0] - p[0], q[1] - p[1], q[2] - p[2]}, v{r[0] - p[0], r[1] - p[1], r[2] - p[2]};
    const Vec3 x{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    a += 0.5 * std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]);
  }
  return a;
}

}  // namespace

PackedCharts pack_charts(std::span<const Chart> charts, const PackOptions& options) {
  options.validate();
  if (charts.empty()) throw InvalidInput("pack: no charts to pack");
  const std::size_t n = charts.size();
  std::vector<Rect> rects(n);
  std::vector<double> scale(n, 1.0);
  std::vector<Vec2> lo(n);
  for (std::size_t c = 0; c < n; ++c) {
    const Chart& ch = charts[c];
    const TriMesh& m = ch.surface.mesh;
    if (ch.uv.size() != m.num_vertices() || ch.surface.tags.size() != m.num_vertices())
      throw InvalidInput("pack: chart " + std::to_string(c) + " (" + ch.name + ") has " +
                         std::to_string(ch.uv.size()) + " uv points and " +
                         std::to_string(ch.surface.tags.size()) + " tags for " +
                         std::to_string(m.num_vertices()) + " vertices");
    Vec2 hi{-1e300, -1e300};
    lo[c] = {1e300, 1e300};
    for (const Vec2& p : ch.uv) {
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]))
        throw InvalidInput("pack: chart " + std::to_string(c) + " (" + ch.name +
                           ") has a non-finite uv");
      for (std::size_t f = 0; f < 2; ++f) {
        lo[c][f] = std::min(lo[c][f], p[f]);
        hi[f] = std::max(hi[f], p[f]);
      }
    }
    if (ch.uv.empty() || !(hi[0] > lo[c][0]) || !(hi[1] > lo[c][1]))
      throw InvalidInput("pack: chart " + std::to_string(c) + " (" + ch.name +
                         ") has an empty uv bounding box");
    if (options.equal_density) {
      const double a_uv = uv_area(m, ch.uv), a_3d = mesh_area(m);
      if (a_uv > 0 && a_3d > 0) scale[c] = std::sqrt(a_3d / a_uv);
    }
    rects[c] = {scale[c] * (hi[0] - lo[c][0]), scale[c] * (hi[1] - lo[c][1])};
  }
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return rects[a].h > rects[b].h; });
  // The gap is a fraction of the final side: iterate the layout's side a few times.
  double total = 0;
  for (const Rect& r : rects) total += r.w * r.h;
  double side = std::sqrt(total);
  Layout layout;
  for (int it = 0; it < 6; ++it) {
    layout = best_shelf(rects, order, options.gap * side);
    side = layout.side;
  }
  layout = best_shelf(rects, order, options.gap * side);
  const double k = 1.0 / layout.side;

  PackedCharts out;
  out.vertex_offset.push_back(0);
  out.triangle_offset.push_back(0);
  for (std::size_t c = 0; c < n; ++c) {
    const Chart& ch = charts[c];
    ChartPlacement pl;
    pl.scale = scale[c] * k;
    pl.uv_min = lo[c];
    pl.offset = {layout.pos[c][0] * k, layout.pos[c][1] * k};
    pl.size = {rects[c].w * k, rects[c].h * k};
    out.fill += pl.size[0] * pl.size[1];
    const auto base = static_cast<std::uint32_t>(out.mesh.positions.size());
    const TriMesh& m = ch.surface.mesh;
    out.mesh.positions.insert(out.mesh.positions.end(), m.positions.begin(), m.positions.end());
    out.tags.insert(out.tags.end(), ch.surface.tags.begin(), ch.surface.tags.end());
    for (const Vec2& p : ch.uv)
      out.uv.push_back({std::clamp(pl.offset[0] + pl.scale * (p[0] - lo[c][0]), 0.0, 1.0),
                        std::clamp(pl.offset[1] + pl.scale * (p[1] - lo[c][1]), 0.0, 1.0)});
    for (const Triangle& t : m.triangles)
      out.mesh.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    out.vertex_offset.push_back(static_cast<std::uint32_t>(out.mesh.positions.size()));
    out.triangle_offset.push_back(static_cast<std::uint32_t>(out.mesh.triangles.size()));
    out.placements.push_back(pl);
  }
  return out;
}

void write_charts_mesh(const PackedCharts& packed, const std::string& path, bool binary_ply) {
  MeshWriteOptions o;
  o.binary = binary_ply;
  o.tags = packed.tags;
  o.uv = packed.uv;
  write_mesh(packed.mesh, path, o);
}

}  // namespace isoparam
