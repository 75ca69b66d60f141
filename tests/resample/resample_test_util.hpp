#pragma once
// Parameterized test surfaces with known maps: a plane, a cylinder patch and a hemisphere.
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

#include "isoparam/mesh.hpp"
#include "isoparam/mesh_io.hpp"

namespace isoparam::test {

struct UvMesh {
  TriMesh mesh;
  std::vector<Vec2> uv;
};

/// Vertices origin + x e1 + y e2 for x = lerp(x0, x1, i / (nx - 1)), y likewise, uv = (x, y);
/// quads split along alternating diagonals; triangles counter-clockwise in uv.
inline UvMesh plane_grid(std::uint32_t nx, std::uint32_t ny, Vec3 origin = {0, 0, 0},
                         Vec3 e1 = {1, 0, 0}, Vec3 e2 = {0, 1, 0}, double x0 = 0.0, double x1 = 1.0,
                         double y0 = 0.0, double y1 = 1.0) {
  UvMesh m;
  for (std::uint32_t j = 0; j < ny; ++j)
    for (std::uint32_t i = 0; i < nx; ++i) {
      const double x = std::lerp(x0, x1, static_cast<double>(i) / (nx - 1));
      const double y = std::lerp(y0, y1, static_cast<double>(j) / (ny - 1));
      m.mesh.positions.push_back({origin[0] + x * e1[0] + y * e2[0],
                                  origin[1] + x * e1[1] + y * e2[1],
                                  origin[2] + x * e1[2] + y * e2[2]});
      m.uv.push_back({x, y});
    }
  for (std::uint32_t j = 0; j + 1 < ny; ++j)
    for (std::uint32_t i = 0; i + 1 < nx; ++i) {
      const std::uint32_t a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      if ((i + j) % 2 == 0) {
        m.mesh.triangles.push_back({a, b, c});
        m.mesh.triangles.push_back({a, c, d});
      } else {
        m.mesh.triangles.push_back({a, b, d});
        m.mesh.triangles.push_back({b, c, d});
      }
    }
  return m;
}

/// (R cos t, R sin t, h) for t in [t0, t1] (nt columns), h in [0, height] (nh rows);
/// uv = (t, h).
inline UvMesh cylinder_patch(double R, double t0, double t1, double height, std::uint32_t nt,
                             std::uint32_t nh) {
  UvMesh m = plane_grid(nt, nh, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, t0, t1, 0.0, height);
  for (std::size_t v = 0; v < m.uv.size(); ++v) {
    const double t = m.uv[v][0], h = m.uv[v][1];
    m.mesh.positions[v] = {R * std::cos(t), R * std::sin(t), h};
  }
  return m;
}

/// Upper hemisphere of radius R: a centre vertex and `rings` rings of `segments` vertices at
/// polar angles phi_k = (k / rings) pi / 2; uv = (x, y) / R, so the boundary ring (z = 0)
/// maps onto the unit circle. Counter-clockwise seen from outside and in uv.
inline UvMesh hemisphere(double R, std::uint32_t rings, std::uint32_t segments) {
  UvMesh m;
  m.mesh.positions.push_back({0.0, 0.0, R});
  m.uv.push_back({0.0, 0.0});
  for (std::uint32_t k = 1; k <= rings; ++k) {
    const double phi = 0.5 * std::numbers::pi * k / rings;
    for (std::uint32_t j = 0; j < segments; ++j) {
      const double t = 2.0 * std::numbers::pi * j / segments;
      const double r = k == rings ? 1.0 : std::sin(phi);
      const double z = k == rings ? 0.0 : std::cos(phi);
      m.mesh.positions.push_back({R * r * std::cos(t), R * r * std::sin(t), R * z});
      m.uv.push_back({r * std::cos(t), r * std::sin(t)});
    }
  }
  const auto id = [&](std::uint32_t k, std::uint32_t j) {
    return 1 + (k - 1) * segments + j % segments;
  };
  for (std::uint32_t j = 0; j < segments; ++j)
    m.mesh.triangles.push_back({0, id(1, j), id(1, j + 1)});
  for (std::uint32_t k = 1; k < rings; ++k)
    for (std::uint32_t j = 0; j < segments; ++j) {
      m.mesh.triangles.push_back({id(k, j), id(k + 1, j), id(k + 1, j + 1)});
      m.mesh.triangles.push_back({id(k, j), id(k + 1, j + 1), id(k, j + 1)});
    }
  return m;
}

}  // namespace isoparam::test
