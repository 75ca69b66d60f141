// DESIGN.md asks marching cubes to keep two loops of one cell apart and its surface free of
// self-intersections. The raw output (no smoothing) is checked with CGAL's exact test
// (Polygon_mesh_processing::self_intersections on exact predicates: triangles that share a
// vertex or an edge count only if they overlap beyond it), which must find no pair on the
// analytic shapes, the dense gyroid, random fields full of ties and the real volumes (crops
// where the whole volume would make the test slow). Built when CGAL is found.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;

// Intersecting triangle pairs (exact); -1 if the mesh is not a valid oriented manifold.
std::int64_t self_intersecting_pairs(const IsoSurface& s) {
  Mesh m;
  std::vector<Mesh::Vertex_index> vs;
  vs.reserve(s.mesh.num_vertices());
  for (const Vec3& p : s.mesh.positions) vs.push_back(m.add_vertex(Kernel::Point_3(p[0], p[1], p[2])));
  for (const Triangle& t : s.mesh.triangles)
    if (m.add_face(vs[t[0]], vs[t[1]], vs[t[2]]) == Mesh::null_face()) return -1;
  std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> pairs;
  CGAL::Polygon_mesh_processing::self_intersections(m, std::back_inserter(pairs));
  return static_cast<std::int64_t>(pairs.size());
}

TEST(SelfIntersection, NoneOnTheAnalyticShapes) {
  struct Shape {
    const char* name;
    std::unique_ptr<ProceduralField> field;
    double iso;
  };
  Shape shapes[] = {
      {"sphere", synthetic::sphere(40, 15.0), synthetic::sphere_iso},
      {"torus", synthetic::torus(48, 14.0, 6.0), synthetic::torus_iso},
      {"double torus", synthetic::double_torus(48), synthetic::double_torus_iso},
      {"example1", synthetic::example1(64), synthetic::example1_iso},
      {"gyroid n = 48", synthetic::gyroid(48), synthetic::gyroid_iso},
      {"dense gyroid, 8 voxels per period", synthetic::gyroid(64, 8.0), synthetic::gyroid_iso},
  };
  for (const Shape& s : shapes) {
    const IsoSurface surf = extract_isosurface(*s.field, s.iso);
    ASSERT_GT(surf.mesh.num_triangles(), 100u) << s.name;
    EXPECT_EQ(self_intersecting_pairs(surf), 0) << s.name;
  }
}

TEST(SelfIntersection, NoneOnRandomFields) {
  // Few levels: ties, ambiguous faces and cell vertices everywhere.
  Lattice l;
  l.dims = {14, 13, 12};
  std::mt19937 rng(7);
  std::int64_t triangles = 0, cell_vertices = 0;
  for (int trial = 0; trial < 12; ++trial) {
    std::uniform_int_distribution<int> d(0, trial % 2 ? 2 : 9);
    std::vector<std::uint8_t> v(static_cast<std::size_t>(l.points()));
    for (auto& x : v) x = static_cast<std::uint8_t>(d(rng));
    const Volume vol(l, std::move(v), "random");
    const double tau = trial % 2 ? 1.0 : 4.5;
    const IsoSurface s = extract_isosurface(vol, tau);
    triangles += static_cast<std::int64_t>(s.mesh.num_triangles());
    cell_vertices += static_cast<std::int64_t>(s.stats.cell_vertices);
    EXPECT_EQ(self_intersecting_pairs(s), 0) << "trial " << trial;
  }
  EXPECT_GT(triangles, 10000);
  EXPECT_GT(cell_vertices, 0);  // the fans around cell vertices are among those checked
}

TEST(SelfIntersection, NoneOnTheRealVolumes) {
  struct Case {
    const char* file;
    double iso;
    Box crop;
  };
  const Case cases[] = {
      {"cgal_skull_64.nrrd", 2.9, {}},
      {"mricron_ch2_brainmask_181x217x181.nrrd", 0.5, {}},
      {"dxsamples_mri_head_128x128x16.nrrd", 8000.0, {}},
      {"mricron_ch2better_301x370x316.nrrd", 30.0, {{80, 100, 150}, {200, 240, 240}}},
  };
  int found = 0;
  for (const Case& c : cases) {
    const std::string path = std::string(ISOPARAM_SHARED_DATA) + "/" + c.file;
    if (!std::filesystem::exists(path)) continue;
    ++found;
    const Volume v = read_nrrd(path);
    McOptions o;
    o.region = c.crop;
    const IsoSurface s = extract_isosurface(v, c.iso, o);
    ASSERT_GT(s.mesh.num_triangles(), 1000u) << c.file;
    EXPECT_EQ(self_intersecting_pairs(s), 0) << c.file;
  }
  if (found == 0) GTEST_SKIP() << "no volumes in " << ISOPARAM_SHARED_DATA;
}

}  // namespace
}  // namespace isoparam
