#pragma once
// Indexed triangle mesh, one array per attribute (structure of arrays).
#include <array>
#include <cstdint>
#include <type_traits>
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

/// The largest lattice index a VertexTag holds: 20 bits per axis, so lattices of up to
/// kMaxTagIndex + 1 = 1,048,576 points per axis (extraction refuses larger ones).
inline constexpr std::int64_t kMaxTagIndex = (std::int64_t{1} << 20) - 1;

/// The lattice element a vertex belongs to, in one 64-bit word (8 bytes; it was 16: int32
/// i, j, k and a kind byte): the kind in bits 0-3, i in 4-23, j in 24-43, k in 44-63, so
/// that the words order as (k, j, i, kind). Read t.i(), t.j(), t.k() (int32, 0..kMaxTagIndex)
/// and t.kind(). Trivial (one word, no initializer), so that a MeshArray of tags is not
/// zeroed when it is sized; VertexTag{} is all zero (i = j = k = 0, XEdge). The constructor
/// keeps the low 20 bits of each index: callers that cannot show 0 <= index <= kMaxTagIndex
/// check first with tag_fits (extraction refuses larger lattices, the PLY reader such tags).
class VertexTag {
 public:
  VertexTag() = default;
  constexpr VertexTag(std::int64_t i, std::int64_t j, std::int64_t k, VertexKind kind)
      : bits_(static_cast<std::uint64_t>(kind) | (field(i) << 4) | (field(j) << 24) |
              (field(k) << 44)) {}

  constexpr std::int32_t i() const { return static_cast<std::int32_t>((bits_ >> 4) & kMask); }
  constexpr std::int32_t j() const { return static_cast<std::int32_t>((bits_ >> 24) & kMask); }
  constexpr std::int32_t k() const { return static_cast<std::int32_t>(bits_ >> 44); }
  constexpr VertexKind kind() const { return static_cast<VertexKind>(bits_ & 3); }
  constexpr std::uint64_t bits() const { return bits_; }  ///< the word itself

  bool on_edge() const { return kind() != VertexKind::Cell; }
  int axis() const { return static_cast<int>(kind()); }  ///< edge axis (0,1,2) for edge vertices
  bool operator==(const VertexTag&) const = default;

 private:
  static constexpr std::uint64_t kMask = (std::uint64_t{1} << 20) - 1;
  static constexpr std::uint64_t field(std::int64_t x) { return static_cast<std::uint64_t>(x) & kMask; }
  std::uint64_t bits_;
};
static_assert(sizeof(VertexTag) == 8, "VertexTag is one 64-bit word");
static_assert(std::is_trivial_v<VertexTag>, "a MeshArray<VertexTag> is sized unwritten");

/// True when 0 <= i, j, k <= kMaxTagIndex.
constexpr bool tag_fits(std::int64_t i, std::int64_t j, std::int64_t k) {
  return i >= 0 && j >= 0 && k >= 0 && i <= kMaxTagIndex && j <= kMaxTagIndex && k <= kMaxTagIndex;
}

}  // namespace isoparam
