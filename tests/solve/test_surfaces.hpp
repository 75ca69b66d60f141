#pragma once
// Surfaces for the network and parameterization tests: hand-made tagged meshes whose
// network can be written down, the synthetic disks, and disks cropped from real volumes.
#include <gtest/gtest.h>

#include <filesystem>
#include <optional>
#include <string>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/surface_ops.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/topology.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam::testing {

/// The plane z = 2.5 through an nx x ny x 6 lattice, as marching cubes tags it: one z-edge
/// vertex per (i, j) at (i, j, 2.5), two triangles per cell with the diagonal from (i, j) to
/// (i+1, j+1) (not in a lattice plane). Its network: nx open lines in the planes x = i (ny
/// vertices each), ny open lines in y = j; the square's rim is the boundary.
inline IsoSurface plane_surface(int nx, int ny) {
  IsoSurface s;
  s.lattice.dims = {nx, ny, 6};
  s.iso = 0.0;
  auto id = [&](int i, int j) { return static_cast<std::uint32_t>(i + nx * j); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      s.mesh.positions.push_back({double(i), double(j), 2.5});
      s.tags.push_back(VertexTag{i, j, 2, VertexKind::ZEdge});
    }
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      s.mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      s.mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return s;
}

inline IsoSurface extract(const ScalarField& f, double iso, Box region = {},
                          double edge_clamp = McOptions{}.edge_clamp) {
  McOptions o;
  o.region = region;
  o.edge_clamp = edge_clamp;
  return extract_isosurface(f, iso, o);
}

inline IsoSurface example1_surface(std::int64_t n = 32, double clamp = McOptions{}.edge_clamp) {
  auto f = synthetic::example1(n);
  return extract(*f, synthetic::example1_iso, {}, clamp);
}
/// A small mold, 1974 unknowns (the default 30 x 150 x 200 one has ~30k: too slow for the
/// iterative solvers in a unit test).
inline IsoSurface mold_surface(double clamp = McOptions{}.edge_clamp) {
  auto f = synthetic::mold(12, 36, 48);
  return extract(*f, synthetic::mold_iso, {}, clamp);
}
/// A spherical cap: the sphere r = 9 in 24^3 above z = 15 (the region cuts it: one disk).
inline IsoSurface sphere_cap_surface(double clamp = McOptions{}.edge_clamp) {
  auto f = synthetic::sphere(24, 9.0);
  return extract(*f, synthetic::sphere_iso, Box{{0, 0, 15}, {24, 24, 24}}, clamp);
}
/// A patch of the gyroid cut by a small box (two components: not a disk).
inline IsoSurface gyroid_patch_surface() {
  auto f = synthetic::gyroid(48, 2.0);
  return extract(*f, synthetic::gyroid_iso, Box{{4, 4, 4}, {16, 16, 16}});
}

/// The synthetic disks, by name: "example1" (the paper's, n = 32), "mold", "sphere_cap".
inline IsoSurface synthetic_disk(const std::string& name, double clamp = McOptions{}.edge_clamp) {
  if (name == "example1") return example1_surface(32, clamp);
  if (name == "mold") return mold_surface(clamp);
  if (name == "sphere_cap") return sphere_cap_surface(clamp);
  throw std::invalid_argument("no synthetic disk " + name);
}
inline const std::vector<std::string>& synthetic_disk_names() {
  static const std::vector<std::string> names{"example1", "mold", "sphere_cap"};
  return names;
}

inline std::string shared_data(const std::string& file) {
  return std::string(ISOPARAM_SHARED_DATA) + "/" + file;
}

/// The largest component of the surface (with its tags).
inline IsoSurface largest_component(const IsoSurface& s) {
  const Topology t = analyze_topology(s.mesh);
  return select_component(s, t, 0);
}

}  // namespace isoparam::testing
