#pragma once
// The marching cubes case table, built at first use from the construction in DESIGN.md
// (not written by hand): for each of the 256 corner sign patterns and the 64 face
// decisions, the loops the faces' segments form on the cell's surface, and for each loop
// a triangulation without new vertices in which no diagonal joins two vertices of one
// face; where no such triangulation exists, one cell vertex and a fan.
//
// Conventions (all local to a cell with corners c = x | y<<1 | z<<2):
//  - corner c is at (c & 1, (c >> 1) & 1, (c >> 2) & 1); bit c of `signs` is set when
//    F(corner) > tau (inside);
//  - edges 0-3 are along x, 4-7 along y, 8-11 along z (see kEdgeCorners);
//  - face f = 2 * axis + side (side 0 at coordinate 0); its corners in cyclic order are
//    kFaceCorners[f]; bit f of `decisions` is set when, on an ambiguous face, the inside
//    pair of corners is joined across the face (saddle of the bilinear interpolant > tau);
//  - local vertex ids 0-11 are the edge vertices; 12 + m is the m-th cell vertex.
#include <array>
#include <cstdint>
#include <vector>

namespace isoparam::detail {

inline constexpr std::array<std::array<int, 2>, 12> kEdgeCorners{{
    {0, 1}, {2, 3}, {4, 5}, {6, 7},     // x
    {0, 2}, {1, 3}, {4, 6}, {5, 7},     // y
    {0, 4}, {1, 5}, {2, 6}, {3, 7}}};   // z
inline constexpr int edge_axis(int e) { return e / 4; }

inline constexpr std::array<std::array<int, 4>, 6> kFaceCorners{{
    {0, 2, 6, 4}, {1, 3, 7, 5},   // x = 0, x = 1   (cycle over y, z)
    {0, 1, 5, 4}, {2, 3, 7, 6},   // y = 0, y = 1   (cycle over x, z)
    {0, 1, 3, 2}, {4, 5, 7, 6}}}; // z = 0, z = 1   (cycle over x, y)

struct McCase {
  std::uint8_t num_triangles = 0;
  std::uint8_t num_cell_vertices = 0;
  std::uint8_t num_loops = 0;
  std::uint8_t reserved = 0;  // keeps the struct free of padding (cases are compared bytewise)
  std::uint16_t edge_mask = 0;  ///< edges with a vertex
  std::array<std::array<std::uint8_t, 3>, 12> triangles{};
  /// Edges whose vertices the m-th cell vertex is the mean of (its loop), as a bit mask.
  std::array<std::uint16_t, 2> cell_vertex_loops{};
  /// Loops in this cell, each as its ordered edge list (for tests and diagnostics).
  std::array<std::array<std::uint8_t, 12>, 4> loops{};
  std::array<std::uint8_t, 4> loop_sizes{};
};

class McTable {
 public:
  /// Case for (signs, decisions); decision bits of faces that are not ambiguous are ignored.
  const McCase& lookup(unsigned signs, unsigned decisions) const {
    return cases_[index_[signs * 64u + (decisions & ambiguous_mask_[signs])]];
  }
  std::uint16_t case_id(unsigned signs, unsigned decisions) const {
    return index_[signs * 64u + (decisions & ambiguous_mask_[signs])];
  }
  const McCase& by_id(std::uint16_t id) const { return cases_[id]; }
  /// case_id(signs, 0): the case of a sign pattern without ambiguous faces, from 512 bytes
  /// (index_ holds it at a stride of 128 bytes, one cache line per pattern).
  std::uint16_t plain_id(unsigned signs) const { return plain_id_[signs]; }
  /// by_id(id)'s num_triangles | num_cell_vertices << 8, 2 bytes per case: the count pass
  /// reads these rather than the 98-byte cases.
  std::uint16_t counts(std::uint16_t id) const { return counts_[id]; }
  /// Faces (bits) that are ambiguous under `signs`.
  unsigned ambiguous_faces(unsigned signs) const { return ambiguous_mask_[signs]; }
  std::size_t unique_cases() const { return cases_.size(); }
  /// Number of (signs, decisions on ambiguous faces) entries that needed a cell vertex.
  std::size_t entries_with_cell_vertices() const { return entries_with_cell_vertices_; }

  static const McTable& get();  ///< built once, immutable, thread-safe

 private:
  McTable();
  std::vector<McCase> cases_;
  std::vector<std::uint16_t> index_;  // 256 * 64
  std::array<unsigned, 256> ambiguous_mask_{};
  std::array<std::uint16_t, 256> plain_id_{};
  std::vector<std::uint16_t> counts_;
  std::size_t entries_with_cell_vertices_ = 0;
};

}  // namespace isoparam::detail
