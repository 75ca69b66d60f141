// DESIGN.md asks marching cubes to keep two loops of one cell apart and its surface free of
// self-intersections. The raw output (no smoothing) is checked with the triangle-triangle
// test of shroud.hpp on the smooth analytic shapes. Not asserted yet, because the checker
// reports crossings there (not yet told apart from touching contacts): the gyroid at
// n = 48 (14 pairs in 42,920 triangles), random 12^3 fields (42 in the first trial), and
// the ch2better crop [80,200)x[100,240)x[150,240) at iso 30 (3,921 in 134,768, the same
// for every edge clamp).
#include <gtest/gtest.h>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/shroud.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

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
  };
  for (const Shape& s : shapes) {
    const IsoSurface surf = extract_isosurface(*s.field, s.iso);
    ASSERT_GT(surf.mesh.num_triangles(), 100u) << s.name;
    EXPECT_EQ(count_self_intersections(surf), 0u) << s.name;
  }
}

}  // namespace
}  // namespace isoparam
