// Domain pictures: options, the uv -> picture transform, input checks, and the one drawing
// code (draw_domain) that gives the raster, the SVG and the PDF through Cairo, in a fixed
// order: triangulation, flipped triangles, network lines.
//
// Speed: the triangulation of a million triangles is about 1.5 million edges. The raster
// strokes it without round caps and with Cairo's fast anti-aliasing (4 x 4 samples, ample
// for lines of half a pixel), in paths of a few thousand edges (one giant path is slower and
// holds all its edges in memory at once), and is drawn in bands of 64 rows in parallel: each
// band a Cairo surface of its own that draws, in order, what reaches into it (the parts of
// the network lines as runs of segments). The bands are fixed by the picture's size, not by
// the threads, so the bytes are the same for any thread count. A vector picture is one band.
#include "isoparam/render.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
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

constexpr std::size_t kBatch = 4096;     // edges or triangles per path
constexpr std::uint32_t kBandRows = 64;  // raster rows per band

using Point = std::array<double, 2>;

/// What a domain picture draws, in picture coordinates.
struct DomainDrawing {
  std::vector<Point> at;  // per vertex
  std::vector<std::array<std::uint32_t, 2>> edges;
  std::vector<std::uint32_t> flipped;
};

DomainDrawing prepare(const TriMesh& mesh, std::span<const Vec2> uv,
                      const DomainPictureOptions& options) {
  DomainDrawing d;
  const DomainTransform tf = domain_transform(uv, options);
  d.at.resize(uv.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, uv.size(), 1 << 14),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t v = r.begin(); v != r.end(); ++v) d.at[v] = tf.apply(uv[v]);
                    });
  if (options.draw_triangulation) d.edges = detail::unique_edges(mesh);
  d.flipped = detail::flipped_to_mark(mesh, uv, options);
  return d;
}

/// Draws what reaches into rows [lo, hi) of the picture (more than that may be drawn: the
/// canvas clips). Everything for lo = 0, hi = size.
void draw_domain(detail::Canvas& cv, const TriMesh& mesh, const DomainLines& lines,
                 const DomainPictureOptions& options, const DomainDrawing& d, double lo,
                 double hi) {
  cairo_t* cr = cv.cairo();
  cv.paint(options.background);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  // A segment whose rows lie within `pad` of the band may colour a pixel in it.
  auto reaches = [&](double ya, double yb, double pad) {
    return std::max(ya, yb) >= lo - pad && std::min(ya, yb) <= hi + pad;
  };

  if (options.draw_triangulation) {
    cairo_save(cr);
    if (cv.format() == PictureFormat::Png) cairo_set_antialias(cr, CAIRO_ANTIALIAS_FAST);
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_BUTT);
    cairo_set_line_width(cr, options.triangulation_width);
    cv.set_color(options.triangulation_color);
    const double pad = 0.5 * options.triangulation_width + 1.0;
    std::size_t in_path = 0;
    for (const auto& e : d.edges) {
      const Point& a = d.at[e[0]];
      const Point& b = d.at[e[1]];
      if (!reaches(a[1], b[1], pad)) continue;
      cairo_move_to(cr, a[0], a[1]);
      cairo_line_to(cr, b[0], b[1]);
      if (++in_path == kBatch) {
        cairo_stroke(cr);
        in_path = 0;
      }
    }
    if (in_path > 0) cairo_stroke(cr);
    cairo_restore(cr);
  }
  if (!d.flipped.empty()) {
    cairo_set_line_width(cr, 1.0);
    cv.set_color(options.flipped_color);
    std::size_t in_path = 0;
    for (std::uint32_t f : d.flipped) {
      const Triangle& t = mesh.triangles[f];
      const Point &a = d.at[t[0]], &b = d.at[t[1]], &c = d.at[t[2]];
      if (!reaches(std::min({a[1], b[1], c[1]}), std::max({a[1], b[1], c[1]}), 2.0)) continue;
      cairo_move_to(cr, a[0], a[1]);
      cairo_line_to(cr, b[0], b[1]);
      cairo_line_to(cr, c[0], c[1]);
      cairo_close_path(cr);
      if (++in_path == kBatch) {
        // The outline keeps a flipped triangle smaller than a pixel visible. Flipped
        // triangles share one orientation, so the nonzero fill is their union.
        cairo_fill_preserve(cr);
        cairo_stroke(cr);
        in_path = 0;
      }
    }
    if (in_path > 0) {
      cairo_fill_preserve(cr);
      cairo_stroke(cr);
    }
  }
  if (options.draw_lines) {
    cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
    cairo_set_line_width(cr, options.line_width);
    const double pad = 0.5 * options.line_width + 1.0;
    for (std::size_t p = 0; p < lines.polylines.size(); ++p) {
      const auto& line = lines.polylines[p];
      const std::size_t n = line.size();
      const std::size_t segs = lines.closed[p] ? n : n - 1;
      auto in = [&](std::size_t s) {
        return reaches(d.at[line[s]][1], d.at[line[(s + 1) % n]][1], pad);
      };
      std::size_t first_out = 0;
      while (first_out < segs && in(first_out)) ++first_out;
      bool drawn = false;
      if (first_out == segs) {  // the whole line
        cairo_move_to(cr, d.at[line[0]][0], d.at[line[0]][1]);
        for (std::size_t k = 1; k < n; ++k) cairo_line_to(cr, d.at[line[k]][0], d.at[line[k]][1]);
        if (lines.closed[p]) cairo_close_path(cr);
        drawn = true;
      } else {
        // Runs of segments that reach the band, one subpath each, starting after a segment
        // that does not (a closed line's run may wrap past its first vertex). A run's ends
        // lie outside the band by more than the pen's reach, so its caps do not show.
        bool open_run = false;
        for (std::size_t k = 1; k <= segs; ++k) {
          const std::size_t s = (first_out + k) % segs;
          if (s == 0 && !lines.closed[p]) open_run = false;  // an open line does not wrap
          if (k == segs || !in(s)) {
            open_run = false;
            continue;
          }
          const Point& b = d.at[line[(s + 1) % n]];
          if (!open_run) {
            cairo_move_to(cr, d.at[line[s]][0], d.at[line[s]][1]);
            open_run = drawn = true;
          }
          cairo_line_to(cr, b[0], b[1]);
        }
      }
      if (drawn) {
        cv.set_color(options.family_colors[lines.family[p]]);
        cairo_stroke(cr);
      }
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
  const DomainDrawing d = prepare(mesh, uv, options);
  detail::Canvas cv(format, options.size, options.size, what);
  cv.set_title("parameter domain");
  draw_domain(cv, mesh, lines, options, d, 0.0, options.size);
  cv.write(path);
}

}  // namespace

RgbImage render_domain(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                       const DomainPictureOptions& options) {
  options.validate();
  detail::check_picture_inputs(mesh, uv, lines, "domain picture");
  const DomainDrawing d = prepare(mesh, uv, options);
  RgbImage img;
  img.width = img.height = options.size;
  img.pixels.resize(static_cast<std::size_t>(options.size) * options.size * 3);
  const std::uint32_t bands = (options.size + kBandRows - 1) / kBandRows;
  tbb::parallel_for(
      tbb::blocked_range<std::uint32_t>(0, bands, 1),
      [&](const tbb::blocked_range<std::uint32_t>& r) {
        for (std::uint32_t b = r.begin(); b != r.end(); ++b) {
          const std::uint32_t y0 = b * kBandRows;
          const std::uint32_t rows = std::min(kBandRows, options.size - y0);
          detail::Canvas cv(PictureFormat::Png, options.size, rows, "domain picture");
          cairo_translate(cv.cairo(), 0.0, -static_cast<double>(y0));
          draw_domain(cv, mesh, lines, options, d, y0, y0 + rows);
          const RgbImage band = cv.image();
          std::copy(band.pixels.begin(), band.pixels.end(),
                    img.pixels.begin() + static_cast<std::ptrdiff_t>(y0) * options.size * 3);
        }
      });
  return img;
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
