#pragma once
// Indexed triangle mesh, one array per attribute (structure of arrays).
#include <array>
#include <cstdint>
#include <vector>

#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/lattice.hpp"

namespace isoparam {

using Triangle = std::array<std::uint32_t, 3>;

/// The arrays of a mesh (positions, triangles, vertex tags): a std::vector whose blocks of
/// 2 MiB and more are mapped on their own and advised huge pages, and whose resize(n) and
/// MeshArray<T>(n) leave the new elements UNWRITTEN (the element types are trivial). Use
/// assign(n, value) or resize(n, value) where the elements must start at a value. Why: the
/// marching cubes' threads write every element of their output; a value-initializing resize
/// zero-filled the gyroid's 5.3 GB (one thread per array) before the fill wrote it again
/// (docs/mc.md).
template <class T>
using MeshArray = std::vector<T, detail::LargeAllocator<T, /*kDefaultInit=*/true>>;

struct TriMesh {
  MeshArray<Vec3> positions;       ///< world coordinates
  MeshArray<Triangle> triangles;   ///< counter-clockwise seen from the outside (low F)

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

/// The lattice element a vertex belongs to (16 bytes). Trivial (no member initializers),
/// so that a MeshArray of tags is not zeroed when it is sized; VertexTag{} is all zero.
struct VertexTag {
  std::int32_t i, j, k;
  VertexKind kind;

  bool on_edge() const { return kind != VertexKind::Cell; }
  int axis() const { return static_cast<int>(kind); }  ///< edge axis (0,1,2) for edge vertices
  bool operator==(const VertexTag&) const = default;
};

}  // namespace isoparam
