#pragma once
// Indexed triangle mesh, one array per attribute (structure of arrays).
#include <array>
#include <cstdint>
#include <vector>

#include "isoparam/lattice.hpp"

namespace isoparam {

using Triangle = std::array<std::uint32_t, 3>;

struct TriMesh {
  std::vector<Vec3> positions;       ///< world coordinates
  std::vector<Triangle> triangles;   ///< counter-clockwise seen from the outside (low F)

  std::size_t num_vertices() const { return positions.size(); }
  std::size_t num_triangles() const { return triangles.size(); }
};

/// What a vertex of an isosurface lies on.
enum class VertexKind : std::uint8_t {
  XEdge = 0,  ///< on the lattice edge (i,j,k)-(i+1,j,k): lies on planes y=j and z=k
  YEdge = 1,  ///< on (i,j,k)-(i,j+1,k): planes x=i and z=k
  ZEdge = 2,  ///< on (i,j,k)-(i,j,k+1): planes x=i and y=j
  Cell = 3,   ///< inside cell (i,j,k) (the few loops with no valid triangulation)
};

/// The lattice element a vertex belongs to (16 bytes).
struct VertexTag {
  std::int32_t i = 0, j = 0, k = 0;
  VertexKind kind = VertexKind::XEdge;

  bool on_edge() const { return kind != VertexKind::Cell; }
  int axis() const { return static_cast<int>(kind); }  ///< edge axis (0,1,2) for edge vertices
  bool operator==(const VertexTag&) const = default;
};

}  // namespace isoparam
