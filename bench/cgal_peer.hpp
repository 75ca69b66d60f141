// CGAL's fixed-border parameterization of a disk (Surface_mesh_parameterization): the peer
// of isoparam's parameterize() in flatten_bench. Built only when CGAL (libcgal-dev) is
// found; flatten_bench says so otherwise.
#pragma once

#include <string>
#include <vector>

#include "isoparam/mesh.hpp"

namespace isoparam::bench {

enum class CgalSolver { BicgstabIlut, SparseLu };

struct CgalRun {
  bool ok = false;
  std::string status;           ///< CGAL's error message when !ok
  double convert_seconds = 0;   ///< isoparam's arrays -> CGAL::Surface_mesh (not counted)
  double seconds = 0;           ///< CGAL::Surface_mesh_parameterization::parameterize()
  std::vector<Vec2> uv;         ///< per vertex of the input mesh, in its order
};

/// Mean-value coordinates (Floater 2003) with the border on the unit circle by arc length,
/// solved by `solver` (CGAL's default: Eigen's BiCGSTAB with IncompleteLUT).
CgalRun cgal_mean_value(const TriMesh& mesh, CgalSolver solver);

}  // namespace isoparam::bench
