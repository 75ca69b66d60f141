#pragma once
// Pictures to judge a parameterization at a glance, without a display or GPU: the 3-D
// surface textured with a checkerboard from its uv, and the parameter domain with the same
// checkerboard, drawn by a small software rasterizer (z-buffer, Lambert shading,
// orthographic or perspective camera fitted to the bounding box).
//
// The checkerboard. k x k checks over the square uv box centred on the uv points' bounding
// box with side max(u extent, v extent): a point (u, v) is in check (floor((u - u0) / s),
// floor((v - v0) / s)), s = side / k, and is light when the two indices have an even sum,
// dark otherwise. Where the map preserves angles the checks on the surface are squares;
// stretch shows as long checks, shear as slanted ones.
//
// The raster: supersampled (s x s samples per pixel, averaged), pixel centres at half
// integers, a sample covered when its three edge functions are >= 0; depth ties go to the
// lower triangle index. Rows are rasterized in parallel bands, each band visiting the
// triangles in index order: the image is the same for any number of threads.
#include <cstdint>
#include <span>
#include <string>

#include "isoparam/mesh.hpp"
#include "isoparam/vec.hpp"  // Vec2
#include "isoparam/render.hpp"   // Rgb, RgbImage

namespace isoparam {

enum class Projection : std::uint8_t { Orthographic, Perspective };
enum class Shading : std::uint8_t {
  None,    ///< the checker colours as they are (no light)
  Flat,    ///< Lambert per triangle
  Smooth,  ///< Lambert per pixel from the interpolated vertex normals (area-weighted)
};

/// Checkerboard colours shared by both pictures.
struct CheckerStyle {
  std::uint32_t checks = 8;  ///< k, checks along each side of the uv box; in [1, 4096]
  Rgb light{236, 236, 236};
  Rgb dark{38, 84, 160};
  Rgb background{255, 255, 255};
  void validate() const;
};

struct SurfaceRenderOptions {
  std::uint32_t width = 800, height = 800;  ///< pixels, each in [16, 16384]
  Projection projection = Projection::Orthographic;
  /// Direction the camera looks along (from the camera toward the surface); any non-zero
  /// finite vector.
  Vec3 view_direction{-0.55, -0.75, -0.65};
  /// Up in the picture (its component along the view is removed; if parallel to the view,
  /// another axis is used).
  Vec3 up{0.0, 0.0, 1.0};
  double field_of_view_deg = 35.0;  ///< perspective: full angle, in [1, 150]
  double margin = 0.05;             ///< free border, a fraction of the smaller side, in [0, 0.45]
  Shading shading = Shading::Smooth;
  /// Direction the light travels (toward the surface); zero: a headlight from the camera,
  /// tilted a little from the upper left. Both faces are lit alike (two-sided).
  Vec3 light_direction{0.0, 0.0, 0.0};
  double ambient = 0.25;          ///< in [0, 1]: shade = ambient + (1 - ambient) |n . l|
  std::uint32_t supersample = 2;  ///< samples per pixel along each axis, in [1, 8]
  CheckerStyle checker{};
  void validate() const;
};

/// Renders the surface with the checkerboard from uv. Throws InvalidInput if uv.size() !=
/// vertices, a triangle index is out of range, a position or uv is not finite, the mesh has
/// no triangle, or an option is out of range.
RgbImage render_surface(const TriMesh& mesh, std::span<const Vec2> uv,
                        const SurfaceRenderOptions& options = {});
/// render_surface() as an 8-bit RGB PNG. Throws as render_surface() and IoError naming the
/// path (the partial file is removed).
void write_surface_png(const TriMesh& mesh, std::span<const Vec2> uv, const std::string& path,
                       const SurfaceRenderOptions& options = {});

struct DomainCheckerOptions {
  std::uint32_t size = 800;   ///< width and height in pixels, in [16, 16384]
  std::uint32_t margin = 16;  ///< pixels around the uv bounding box
  /// Shade each point by its 3-D normal (Lambert, light along the surface's mean normal),
  /// so the surface's relief shows in the domain; false: flat checker colours.
  bool shade = true;
  double ambient = 0.35;          ///< in [0, 1]
  std::uint32_t supersample = 2;  ///< in [1, 8]
  CheckerStyle checker{};
  void validate() const;
};

/// The parameter domain: each uv triangle filled with the checkerboard (the uv box in the
/// picture as render.hpp's domain_transform() places it, v upward), background elsewhere.
/// Where triangles overlap (fold-overs) the higher index is drawn last. Throws as
/// render_surface().
RgbImage render_domain_checker(const TriMesh& mesh, std::span<const Vec2> uv,
                               const DomainCheckerOptions& options = {});
void write_domain_checker_png(const TriMesh& mesh, std::span<const Vec2> uv,
                              const std::string& path, const DomainCheckerOptions& options = {});

}  // namespace isoparam
