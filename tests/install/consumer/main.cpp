// A consumer that knows isoparam only through find_package(isoparam).
#include <isoparam/marching_cubes.hpp>
#include <isoparam/synthetic.hpp>

#include <cstdio>

int main() {
  auto field = isoparam::synthetic::sphere(16, 5.0);
  const auto surf = isoparam::extract_isosurface(*field, 0.0);
  std::printf("consumer: sphere with %zu vertices, %zu triangles\n", surf.mesh.num_vertices(),
              surf.mesh.num_triangles());
  return surf.mesh.num_triangles() > 0 ? 0 : 1;
}
