#pragma once
// Shared by the SVG and PNG writers of the domain pictures.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "isoparam/render.hpp"

namespace isoparam::detail {

/// Throws InvalidInput (prefixed with `what`) unless uv has one finite point per vertex,
/// triangle indices are in range, and `lines` is consistent (one family < 3 and one closed
/// flag per polyline, indices in range, at least two vertices per polyline).
void check_picture_inputs(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                          const std::string& what);

/// The undirected edges of the triangles, each once (a < b), sorted.
std::vector<std::array<std::uint32_t, 2>> unique_edges(const TriMesh& mesh);

/// The triangles to fill: classify_orientation()'s flipped ones (empty if not asked for).
std::vector<std::uint32_t> flipped_to_mark(const TriMesh& mesh, std::span<const Vec2> uv,
                                           const DomainPictureOptions& options);

}  // namespace isoparam::detail
