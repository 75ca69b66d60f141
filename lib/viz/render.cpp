// Domain pictures: options, the uv -> picture transform, input checks, and the one drawing
// code (draw_domain) that gives the raster, the SVG and the PDF through Cairo. Drawing is
// serial and in a fixed order (triangulation, flipped triangles, network lines), so the
// bytes are the same for any thread count.
//
// Speed: the triangulation of a million triangles is about 1.5 million edges. The raster
// strokes it without round caps and with Cairo's fast anti-aliasing (4 x 4 samples, ample
// for lines of half a pixel), in paths of a few thousand edges (one giant path is slower and
// holds all its edges in memory at once).
#include "isoparam/render.hpp"

#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "detail/canvas.hpp"
#include "detail/render_util.hpp"
#include "isoparam/detail/image_io.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/quality.hpp"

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

constexpr std::size_t kBatch = 4096;  // edges or triangles per path

void draw_domain(detail::Canvas& cv, const TriMesh& mesh, std::span<const Vec2> uv,
                 const DomainLines& lines, const DomainPictureOptions& options) {
  cairo_t* cr = cv.cairo();
  const DomainTransform tf = domain_transform(uv, options);
  cv.paint(options.background);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  auto at = [&](std::uint32_t v) { return tf.apply(uv[v]); };

  if (options.draw_triangulation) {
    const auto edges = detail::unique_edges(mesh);
    cairo_save(cr);
    if (cv.format() == PictureFormat::Png) cairo_set_antialias(cr, CAIRO_ANTIALIAS_FAST);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    cairo_set_line_width(cr, options.triangulation_width);
    cv.set_color(options.triangulation_color);
    for (std::size_t e = 0; e < edges.size(); ++e) {
      const auto a = at(edges[e][0]), b = at(edges[e][1]);
      cairo_move_to(cr, a[0], a[1]);
      cairo_line_to(cr, b[0], b[1]);
      if ((e + 1) % kBatch == 0 || e + 1 == edges.size()) cairo_stroke(cr);
    }
    cairo_restore(cr);
  }
  const std::vector<std::uint32_t> flipped = detail::flipped_to_mark(mesh, uv, options);
  if (!flipped.empty()) {
    cairo_set_line_width(cr, 1.0);
    cv.set_color(options.flipped_color);
    for (std::size_t k = 0; k < flipped.size(); ++k) {
      const Triangle& t = mesh.triangles[flipped[k]];
      const auto a = at(t[0]), b = at(t[1]), c = at(t[2]);
      cairo_move_to(cr, a[0], a[1]);
      cairo_line_to(cr, b[0], b[1]);
      cairo_line_to(cr, c[0], c[1]);
      cairo_close_path(cr);
      if ((k + 1) % kBatch == 0 || k + 1 == flipped.size()) {
        // The outline keeps a flipped triangle smaller than a pixel visible. Flipped
        // triangles share one orientation, so the nonzero fill is their union.
        cairo_fill_preserve(cr);
        cairo_stroke(cr);
      }
    }
  }
  if (options.draw_lines) {
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_line_width(cr, options.line_width);
    for (std::size_t p = 0; p < lines.polylines.size(); ++p) {
      const auto& line = lines.polylines[p];
      cv.set_color(options.family_colors[lines.family[p]]);
      const auto a = at(line[0]);
      cairo_move_to(cr, a[0], a[1]);
      for (std::size_t k = 1; k < line.size(); ++k) {
        const auto b = at(line[k]);
        cairo_line_to(cr, b[0], b[1]);
      }
      if (lines.closed[p]) cairo_close_path(cr);
      cairo_stroke(cr);
    }
  }
}

void draw_to(PictureFormat format, const TriMesh& mesh, std::span<const Vec2> uv,
             const DomainLines& lines, const std::string& path,
             const DomainPictureOptions& options) {
  static constexpr const char* kWhat[3] = {"domain SVG", "domain PNG", "domain PDF"};
  const std::string what = kWhat[static_cast<int>(format)];
  options.validate();
  detail::check_picture_inputs(mesh, uv, lines, what + " '" + path + "'");
  if (format == PictureFormat::Png) {
    const RgbImage img = render_domain(mesh, uv, lines, options);
    detail::write_png_rgb8(path, img.width, img.height, img.pixels, what);
    return;
  }
  detail::Canvas cv(format, options.size, options.size, what);
  cv.set_title("parameter domain");
  draw_domain(cv, mesh, uv, lines, options);
  cv.write(path);
}

}  // namespace

RgbImage render_domain(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                       const DomainPictureOptions& options) {
  options.validate();
  detail::check_picture_inputs(mesh, uv, lines, "domain picture");
  detail::Canvas cv(PictureFormat::Png, options.size, options.size, "domain picture");
  draw_domain(cv, mesh, uv, lines, options);
  return cv.image();
}

void write_domain_svg(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                      const std::string& path, const DomainPictureOptions& options) {
  draw_to(PictureFormat::Svg, mesh, uv, lines, path, options);
}

void write_domain_png(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                      const std::string& path, const DomainPictureOptions& options) {
  draw_to(PictureFormat::Png, mesh, uv, lines, path, options);
}

void write_domain_pdf(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                      const std::string& path, const DomainPictureOptions& options) {
  draw_to(PictureFormat::Pdf, mesh, uv, lines, path, options);
}

void write_domain_picture(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                          const std::string& path, const DomainPictureOptions& options) {
  draw_to(picture_format(path), mesh, uv, lines, path, options);
}

}  // namespace isoparam
