#pragma once
// Pictures of the parameter domain, like the paper's Fig. 6: the uv triangulation drawn
// lightly, the 4*-network lines on top in one colour per family (planes x = i, y = j,
// z = k), and flipped triangles filled red. One drawing code through Cairo gives the SVG,
// the PDF and the raster (anti-aliased; written as PNG through libpng). No display is
// needed; the same bytes for any number of threads.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "isoparam/mesh.hpp"
#include "isoparam/vec.hpp"  // Vec2

namespace isoparam {

/// Polylines over mesh vertices. family[p]: 0 for a line in a plane x = i, 1 for y = j,
/// 2 for z = k. closed[p]: the last vertex joins the first (the first vertex is not
/// repeated at the end).
struct DomainLines {
  std::vector<std::vector<std::uint32_t>> polylines;
  std::vector<std::uint8_t> family;
  std::vector<bool> closed;
  /// Plane index (i, j or k) of each polyline.
  std::vector<std::int32_t> plane;
};

/// The 4*-network lines of a tagged isosurface mesh. A network edge is a mesh edge whose
/// two end points are edge vertices lying on a common lattice plane (a vertex on an x-edge
/// at (i, j, k) lies on the planes y = j and z = k, on a y-edge on x = i and z = k, on a
/// z-edge on x = i and y = j); the edges of each plane are chained into polylines, open ones
/// running from an end (a vertex with one network neighbour in that plane, or more than two
/// where the mesh is not a valid 4*-network) and closed ones otherwise. Order: by family,
/// then plane index; within a plane the open lines from their ends in increasing vertex
/// index, then the closed lines by their smallest vertex; the same for any thread count.
/// Throws InvalidInput if tags.size() != mesh vertices or a triangle has an index out of
/// range.
DomainLines domain_lines(const TriMesh& mesh, std::span<const VertexTag> tags);

using Rgb = std::array<std::uint8_t, 3>;

/// The picture files: vector SVG and PDF, raster PNG.
enum class PictureFormat : std::uint8_t { Svg, Png, Pdf };
/// The format of a picture path by its extension (.svg, .png or .pdf, any case). Throws
/// InvalidInput for another extension.
PictureFormat picture_format(const std::string& path);

struct DomainPictureOptions {
  std::uint32_t size = 1024;  ///< width and height in pixels (PNG), or SVG user units; [16, 16384]
  std::uint32_t margin = 16;  ///< pixels between the picture's border and the uv bounding box
  bool draw_triangulation = true;
  bool draw_lines = true;
  bool mark_flipped = true;  ///< fill flipped triangles (as classify_orientation finds them)
  double triangulation_width = 0.5;  ///< line widths in pixels, in (0, 64]
  double line_width = 1.25;
  Rgb background{255, 255, 255};
  Rgb triangulation_color{176, 176, 176};
  std::array<Rgb, 3> family_colors{Rgb{31, 119, 180}, Rgb{44, 160, 44}, Rgb{255, 127, 14}};
  Rgb flipped_color{214, 39, 40};
  void validate() const;
};

/// Where uv lands in the picture: pixel = (offset_x + scale * u, offset_y - scale * v),
/// pixel (0, 0) the top left corner of the image (pixel centres at half integers). The uv
/// bounding box is centred, aspect kept, inside the margins.
struct DomainTransform {
  double scale = 1.0, offset_x = 0.0, offset_y = 0.0;
  std::array<double, 2> apply(const Vec2& p) const {
    return {offset_x + scale * p[0], offset_y - scale * p[1]};
  }
};
DomainTransform domain_transform(std::span<const Vec2> uv,
                                 const DomainPictureOptions& options = {});

/// The drawing, in order: the background; the triangulation's edges (each once) in paths of
/// up to 4096 edges; the flipped triangles, filled and outlined one pixel wide, in paths of
/// up to 4096; one stroked path per network line (closed ones closed). Coordinates are the
/// picture's pixels (domain_transform()), held by Cairo to 1/256 pixel.
///
/// Writes the picture as SVG: a viewBox of size x size user units, one <path> element per
/// path above (a filled and an outlined one per batch of flipped triangles). Throws
/// InvalidInput for sizes that do not match or a non-finite uv, IoError naming the path (no
/// partial file is left).
void write_domain_svg(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                      const std::string& path, const DomainPictureOptions& options = {});
/// The same picture as PDF (one page of size x size points). Errors as write_domain_svg().
void write_domain_pdf(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                      const std::string& path, const DomainPictureOptions& options = {});

/// An RGB raster of the same picture (row-major from the top, 3 bytes per pixel).
struct RgbImage {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> pixels;
  Rgb at(std::uint32_t x, std::uint32_t y) const {
    const std::size_t o = (static_cast<std::size_t>(y) * width + x) * 3;
    return {pixels[o], pixels[o + 1], pixels[o + 2]};
  }
};
RgbImage render_domain(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                       const DomainPictureOptions& options = {});

/// render_domain() written as an 8-bit RGB PNG. Errors as write_domain_svg().
void write_domain_png(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                      const std::string& path, const DomainPictureOptions& options = {});

/// write_domain_svg(), _png() or _pdf() by the path's extension (picture_format()).
void write_domain_picture(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                          const std::string& path, const DomainPictureOptions& options = {});

}  // namespace isoparam
