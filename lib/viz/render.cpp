// Domain pictures: options, the uv -> picture transform, input checks, and the raster
// (render_domain). The raster is drawn serially in a fixed order (triangulation, flipped
// triangles, network lines), in floating point, quantized once at the end, so the image is
// the same for any thread count.
//
// Lines are anti-aliased by coverage: a pixel at distance d from the segment (round caps)
// gets opacity clamp(w/2 + 1/2 - d, 0, 1) for a width w >= 1 (a box-filtered line), and
// w * clamp(1 - d, 0, 1) for thinner lines (a one-pixel line at reduced intensity).
// Triangles are filled by 4 x 4 samples per pixel and outlined by a one-pixel line, so
// that a flipped triangle smaller than a pixel still shows.
#include "isoparam/render.hpp"

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/quality.hpp"
#include "detail/render_util.hpp"

namespace isoparam {

void DomainPictureOptions::validate() const {
  if (size < 16 || size > 16384)
    throw InvalidInput("domain picture: size must be in [16, 16384] pixels, got " +
                       std::to_string(size));
  if (2 * static_cast<std::uint64_t>(margin) + 8 > size)
    throw InvalidInput("domain picture: margin " + std::to_string(margin) +
                       " leaves less than 8 pixels of a " + std::to_string(size) +
                       "-pixel picture; use a smaller margin");
  for (double w : {triangulation_width, line_width})
    if (!(w > 0.0 && w <= 64.0))
      throw InvalidInput("domain picture: line widths must be in (0, 64] pixels, got " +
                         format_double(w));
}

DomainTransform domain_transform(std::span<const Vec2> uv, const DomainPictureOptions& options) {
  options.validate();
  double lo[2] = {std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  double hi[2] = {-lo[0], -lo[1]};
  for (const Vec2& p : uv)
    for (int a = 0; a < 2; ++a)
      if (std::isfinite(p[a])) {
        lo[a] = std::min(lo[a], p[a]);
        hi[a] = std::max(hi[a], p[a]);
      }
  const double half = 0.5 * static_cast<double>(options.size);
  DomainTransform t;
  if (!(lo[0] <= hi[0] && lo[1] <= hi[1])) {  // no finite point
    t.scale = 1.0;
    t.offset_x = half;
    t.offset_y = half;
    return t;
  }
  const double extent = std::max(hi[0] - lo[0], hi[1] - lo[1]);
  const double avail = static_cast<double>(options.size) - 2.0 * options.margin;
  t.scale = extent > 0.0 ? avail / extent : 1.0;
  t.offset_x = half - t.scale * 0.5 * (lo[0] + hi[0]);
  t.offset_y = half + t.scale * 0.5 * (lo[1] + hi[1]);
  return t;
}

namespace detail {

void check_picture_inputs(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                          const std::string& what) {
  const std::size_t nv = mesh.positions.size();
  if (uv.size() != nv)
    throw InvalidInput(what + ": " + std::to_string(uv.size()) + " uv points for " +
                       std::to_string(nv) + " mesh vertices; pass one uv point per vertex");
  for (std::size_t v = 0; v < nv; ++v)
    if (!std::isfinite(uv[v][0]) || !std::isfinite(uv[v][1]))
      throw InvalidInput(what + ": uv of vertex " + std::to_string(v) +
                         " is not finite (did the solve fail? see its report)");
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (std::uint32_t v : mesh.triangles[t])
      if (v >= nv)
        throw InvalidInput(what + ": triangle " + std::to_string(t) + " has vertex index " +
                           std::to_string(v) + ", out of range [0, " + std::to_string(nv) + ")");
  const std::size_t np = lines.polylines.size();
  if (lines.family.size() != np || lines.closed.size() != np ||
      (!lines.plane.empty() && lines.plane.size() != np))
    throw InvalidInput(what + ": the network lines have " + std::to_string(np) + " polylines but " +
                       std::to_string(lines.family.size()) + " families, " +
                       std::to_string(lines.closed.size()) + " closed flags and " +
                       std::to_string(lines.plane.size()) + " planes; give one of each per line");
  for (std::size_t p = 0; p < np; ++p) {
    if (lines.family[p] > 2)
      throw InvalidInput(what + ": network line " + std::to_string(p) + " has family " +
                         std::to_string(lines.family[p]) + " (0, 1 or 2 for x, y, z planes)");
    if (lines.polylines[p].size() < 2)
      throw InvalidInput(what + ": network line " + std::to_string(p) + " has " +
                         std::to_string(lines.polylines[p].size()) + " vertices (at least 2)");
    for (std::uint32_t v : lines.polylines[p])
      if (v >= nv)
        throw InvalidInput(what + ": network line " + std::to_string(p) + " has vertex index " +
                           std::to_string(v) + ", out of range [0, " + std::to_string(nv) + ")");
  }
}

std::vector<std::array<std::uint32_t, 2>> unique_edges(const TriMesh& mesh) {
  std::vector<std::uint64_t> keys;  // (min << 32) | max: sorts as (a, b)
  keys.reserve(mesh.triangles.size() * 3);
  for (const Triangle& t : mesh.triangles)
    for (int c = 0; c < 3; ++c) {
      const std::uint32_t a = t[c], b = t[(c + 1) % 3];
      if (a != b)
        keys.push_back((static_cast<std::uint64_t>(std::min(a, b)) << 32) | std::max(a, b));
    }
  tbb::parallel_sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  std::vector<std::array<std::uint32_t, 2>> e(keys.size());
  for (std::size_t k = 0; k < keys.size(); ++k)
    e[k] = {static_cast<std::uint32_t>(keys[k] >> 32), static_cast<std::uint32_t>(keys[k])};
  return e;
}

std::vector<std::uint32_t> flipped_to_mark(const TriMesh& mesh, std::span<const Vec2> uv,
                                           const DomainPictureOptions& options) {
  if (!options.mark_flipped) return {};
  return classify_orientation(mesh, uv).flipped;
}

}  // namespace detail

namespace {

struct Canvas {
  std::uint32_t w, h;
  std::vector<float> rgb;  // 3 per pixel, 0..255

  void blend(std::int64_t x, std::int64_t y, const Rgb& c, double a) {
    if (x < 0 || y < 0 || x >= w || y >= h || !(a > 0.0)) return;
    const auto alpha = static_cast<float>(std::min(a, 1.0));
    float* p = &rgb[(static_cast<std::size_t>(y) * w + static_cast<std::size_t>(x)) * 3];
    for (int k = 0; k < 3; ++k) p[k] += alpha * (static_cast<float>(c[k]) - p[k]);
  }
};

// Squared distance from p to the segment a + t (b - a), t in [0, 1]; inv_len2 = 1 / |b - a|^2
// (0 for a point).
inline double segment_distance2(double px, double py, double ax, double ay, double dx, double dy,
                                double inv_len2) {
  const double t = std::clamp(((px - ax) * dx + (py - ay) * dy) * inv_len2, 0.0, 1.0);
  const double qx = px - (ax + t * dx), qy = py - (ay + t * dy);
  return qx * qx + qy * qy;
}

// Draws segment a-b of width w (pixels) in colour c; work linear in the segment's length.
void draw_segment(Canvas& cv, std::array<double, 2> a, std::array<double, 2> b, double w,
                  const Rgb& c) {
  const double reach = w < 1.0 ? 1.0 : 0.5 * w + 0.5;  // coverage is zero beyond
  auto coverage = [&](double d) {
    return w < 1.0 ? w * std::clamp(1.0 - d, 0.0, 1.0) : std::clamp(0.5 * w + 0.5 - d, 0.0, 1.0);
  };
  // Iterate along the major axis (m), scanning a band across it (n).
  const bool major_x = std::abs(b[0] - a[0]) >= std::abs(b[1] - a[1]);
  const int m = major_x ? 0 : 1, n = 1 - m;
  const double dm = b[m] - a[m], dn = b[n] - a[n];
  const double slope = dm != 0.0 ? dn / dm : 0.0;
  // A pixel centre within `reach` of the segment lies within reach / cos(angle) of the
  // segment's line across the major axis.
  const double band = reach * std::sqrt(1.0 + slope * slope);
  const double mlo = std::min(a[m], b[m]), mhi = std::max(a[m], b[m]);
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  const double len2 = dx * dx + dy * dy;
  const double inv_len2 = len2 > 0.0 ? 1.0 / len2 : 0.0;
  const double reach2 = reach * reach;
  const double limit_m = static_cast<double>(major_x ? cv.w : cv.h);
  const double limit_n = static_cast<double>(major_x ? cv.h : cv.w);
  const auto i0 = static_cast<std::int64_t>(std::floor(std::max(mlo - reach, 0.0)));
  const auto i1 = static_cast<std::int64_t>(std::ceil(std::min(mhi + reach, limit_m)));
  for (std::int64_t i = i0; i < i1; ++i) {
    const double cm = static_cast<double>(i) + 0.5;
    const double on = a[n] + slope * (std::clamp(cm, mlo, mhi) - a[m]);
    const auto j0 = static_cast<std::int64_t>(std::floor(std::max(on - band - 0.5, 0.0)));
    const auto j1 = static_cast<std::int64_t>(std::floor(std::min(on + band - 0.5, limit_n))) + 1;
    for (std::int64_t j = j0; j < j1; ++j) {
      const double cn = static_cast<double>(j) + 0.5;
      const double px = major_x ? cm : cn, py = major_x ? cn : cm;
      const double d2 = segment_distance2(px, py, a[0], a[1], dx, dy, inv_len2);
      if (!(d2 < reach2)) continue;
      const double cov = coverage(std::sqrt(d2));
      if (cov > 0.0) major_x ? cv.blend(i, j, c, cov) : cv.blend(j, i, c, cov);
    }
  }
}

void fill_triangle(Canvas& cv, std::array<double, 2> p0, std::array<double, 2> p1,
                   std::array<double, 2> p2, const Rgb& c) {
  const double area = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p1[1] - p0[1]) * (p2[0] - p0[0]);
  if (area == 0.0) return;
  const double sgn = area > 0.0 ? 1.0 : -1.0;
  auto edge = [&](const std::array<double, 2>& a, const std::array<double, 2>& b, double x,
                  double y) {
    return sgn * ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]));
  };
  const auto x0 =
      static_cast<std::int64_t>(std::floor(std::max(std::min({p0[0], p1[0], p2[0]}), 0.0)));
  const auto y0 =
      static_cast<std::int64_t>(std::floor(std::max(std::min({p0[1], p1[1], p2[1]}), 0.0)));
  const auto x1 = static_cast<std::int64_t>(
      std::ceil(std::min(std::max({p0[0], p1[0], p2[0]}), static_cast<double>(cv.w))));
  const auto y1 = static_cast<std::int64_t>(
      std::ceil(std::min(std::max({p0[1], p1[1], p2[1]}), static_cast<double>(cv.h))));
  constexpr int kS = 4;
  for (std::int64_t y = y0; y < y1; ++y)
    for (std::int64_t x = x0; x < x1; ++x) {
      int inside = 0;
      for (int sy = 0; sy < kS; ++sy)
        for (int sx = 0; sx < kS; ++sx) {
          const double px = static_cast<double>(x) + (sx + 0.5) / kS;
          const double py = static_cast<double>(y) + (sy + 0.5) / kS;
          if (edge(p0, p1, px, py) >= 0.0 && edge(p1, p2, px, py) >= 0.0 &&
              edge(p2, p0, px, py) >= 0.0)
            ++inside;
        }
      if (inside > 0) cv.blend(x, y, c, static_cast<double>(inside) / (kS * kS));
    }
}

}  // namespace

RgbImage render_domain(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                       const DomainPictureOptions& options) {
  options.validate();
  detail::check_picture_inputs(mesh, uv, lines, "domain picture");
  const DomainTransform tf = domain_transform(uv, options);
  Canvas cv{options.size, options.size, {}};
  cv.rgb.resize(static_cast<std::size_t>(cv.w) * cv.h * 3);
  for (std::size_t p = 0; p < cv.rgb.size(); p += 3)
    for (int k = 0; k < 3; ++k) cv.rgb[p + static_cast<std::size_t>(k)] = options.background[k];

  if (options.draw_triangulation)
    for (const auto& e : detail::unique_edges(mesh))
      draw_segment(cv, tf.apply(uv[e[0]]), tf.apply(uv[e[1]]), options.triangulation_width,
                   options.triangulation_color);
  for (std::uint32_t t : detail::flipped_to_mark(mesh, uv, options)) {
    const Triangle& tri = mesh.triangles[t];
    const auto a = tf.apply(uv[tri[0]]), b = tf.apply(uv[tri[1]]), c = tf.apply(uv[tri[2]]);
    fill_triangle(cv, a, b, c, options.flipped_color);
    draw_segment(cv, a, b, 1.0, options.flipped_color);
    draw_segment(cv, b, c, 1.0, options.flipped_color);
    draw_segment(cv, c, a, 1.0, options.flipped_color);
  }
  if (options.draw_lines)
    for (std::size_t p = 0; p < lines.polylines.size(); ++p) {
      const auto& line = lines.polylines[p];
      const Rgb& color = options.family_colors[lines.family[p]];
      const std::size_t segs = lines.closed[p] ? line.size() : line.size() - 1;
      for (std::size_t s = 0; s < segs; ++s)
        draw_segment(cv, tf.apply(uv[line[s]]), tf.apply(uv[line[(s + 1) % line.size()]]),
                     options.line_width, color);
    }

  RgbImage img;
  img.width = cv.w;
  img.height = cv.h;
  img.pixels.resize(cv.rgb.size());
  for (std::size_t p = 0; p < cv.rgb.size(); ++p)
    img.pixels[p] = static_cast<std::uint8_t>(std::lround(std::clamp(cv.rgb[p], 0.0f, 255.0f)));
  return img;
}

}  // namespace isoparam
