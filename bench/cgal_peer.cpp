// See cgal_peer.hpp. CGAL 5.5's Fixed_border_parameterizer_3 assembles one row per vertex
// (the border's rows the identity), then calls the solver twice, once for u and once for v,
// each call factorizing the matrix again: that is the library as a user calls it.
#include "cgal_peer.hpp"

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_parameterization/Circular_border_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Error_code.h>
#include <CGAL/Surface_mesh_parameterization/Mean_value_coordinates_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/parameterize.h>
#include <CGAL/Polygon_mesh_processing/measure.h>

#include <Eigen/SparseLU>

#include <chrono>

namespace isoparam::bench {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;
using VertexIndex = Mesh::Vertex_index;
namespace SMP = CGAL::Surface_mesh_parameterization;
using Border = SMP::Circular_border_arc_length_parameterizer_3<Mesh>;
using EigenMatrix = CGAL::Eigen_sparse_matrix<double>::EigenType;
using IlutTraits = CGAL::Eigen_solver_traits<Eigen::BiCGSTAB<EigenMatrix, Eigen::IncompleteLUT<double>>>;
using LuTraits = CGAL::Eigen_solver_traits<Eigen::SparseLU<EigenMatrix, Eigen::COLAMDOrdering<int>>>;

template <class Traits>
SMP::Error_code run(Mesh& m, Mesh::Halfedge_index border,
                    Mesh::Property_map<VertexIndex, Kernel::Point_2> uv) {
  using Parameterizer = SMP::Mean_value_coordinates_parameterizer_3<Mesh, Border, Traits>;
  return SMP::parameterize(m, Parameterizer(), border, uv);
}

}  // namespace

CgalRun cgal_mean_value(const TriMesh& mesh, CgalSolver solver) {
  using clock = std::chrono::steady_clock;
  CgalRun out;
  auto t0 = clock::now();
  Mesh m;
  m.reserve(static_cast<Mesh::size_type>(mesh.num_vertices()),
            static_cast<Mesh::size_type>(3 * mesh.num_triangles() / 2 + mesh.num_vertices()),
            static_cast<Mesh::size_type>(mesh.num_triangles()));
  for (const Vec3& p : mesh.positions) m.add_vertex(Kernel::Point_3(p[0], p[1], p[2]));
  for (const Triangle& t : mesh.triangles)
    if (m.add_face(VertexIndex(t[0]), VertexIndex(t[1]), VertexIndex(t[2])) == Mesh::null_face()) {
      out.status = "CGAL::Surface_mesh refused a triangle (not a manifold disk)";
      return out;
    }
  const Mesh::Halfedge_index border = CGAL::Polygon_mesh_processing::longest_border(m).first;
  auto uv = m.add_property_map<VertexIndex, Kernel::Point_2>("v:uv").first;
  out.convert_seconds = std::chrono::duration<double>(clock::now() - t0).count();

  t0 = clock::now();
  const SMP::Error_code e =
      solver == CgalSolver::SparseLu ? run<LuTraits>(m, border, uv) : run<IlutTraits>(m, border, uv);
  out.seconds = std::chrono::duration<double>(clock::now() - t0).count();
  out.ok = e == SMP::OK;
  out.status = SMP::get_error_message(e);
  out.uv.resize(mesh.num_vertices());
  for (std::size_t v = 0; v < out.uv.size(); ++v) {
    const Kernel::Point_2& q = uv[VertexIndex(static_cast<Mesh::size_type>(v))];
    out.uv[v] = Vec2{q.x(), q.y()};
  }
  return out;
}

}  // namespace isoparam::bench
