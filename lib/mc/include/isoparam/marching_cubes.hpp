#pragma once
// A face-consistent marching cubes whose vertices lie on lattice edges (DESIGN.md).
//
// Separates F > tau (inside) from F <= tau (outside), also where F == tau exactly.
// Promises (tested exhaustively over all 256 x 64 configurations in tests/mc):
//  - one vertex strictly inside each sign-changing lattice edge, at parameter
//    t = clamp((tau - F0) / (F1 - F0), delta, 1 - delta), tagged with its edge;
//  - each face's segments depend on that face's four values only (asymptotic decider:
//    the inside pair is joined iff (a-tau)(c-tau) > (b-tau)(d-tau) for the inside pair
//    a, c and outside pair b, d; equality joins the outside pair);
//  - no triangle lies in a face and no mesh edge lies in a face except the segments;
//  - cell vertices only in the configurations whose loops cannot be triangulated without
//    an in-face diagonal;
//  - an indexed, oriented manifold mesh, normals toward decreasing F;
//  - bit-identical output for any number of threads.
#include <cstdint>
#include <functional>

#include "isoparam/mesh.hpp"
#include "isoparam/progress.hpp"
#include "isoparam/volume.hpp"

namespace isoparam {

struct McOptions {
  /// delta: vertex parameter clamped into [delta, 1 - delta] along its edge, so no vertex
  /// sits on (or within 1e-3 edge lengths of) a lattice point and no network edge has
  /// zero length. Must be in [1e-3, 0.25].
  double edge_clamp = 1e-3;
  /// Brick edge in cells; bricks are the unit of parallel work.
  std::int64_t brick = 32;
  /// Only extract inside this box of lattice points (empty box: the whole lattice).
  Box region{};
  /// Called from worker threads with (bricks done, bricks total); return false to cancel
  /// (extract_isosurface then throws Cancelled). Must be thread-safe.
  std::function<bool(std::int64_t, std::int64_t)> progress{};
  /// The common hook (progress.hpp), stage "extract", called between bricks.
  ProgressHook progress_hook{};
  /// Memory budget in bytes (0: none): the bricks' edge lists are counted as they are
  /// made, the mesh arrays before they are allocated; over it, ResourceError.
  std::uint64_t max_bytes = 0;
  void validate() const;
};

struct McStats {
  std::uint64_t cells = 0;            ///< cells visited
  std::uint64_t active_cells = 0;     ///< cells with at least one sign change
  std::uint64_t edge_vertices = 0;
  std::uint64_t cell_vertices = 0;
  std::uint64_t ambiguous_faces = 0;  ///< faces (counted once) resolved by the decider
  std::uint64_t bricks = 0, bricks_skipped = 0;
};

struct IsoSurface {
  TriMesh mesh;
  MeshArray<VertexTag> tags;  ///< one per vertex
  Lattice lattice;              ///< of the field it came from
  double iso = 0.0;
  McStats stats;
};

/// Extracts the isosurface F = tau. Throws InvalidInput for a lattice with fewer than two
/// points along an axis, a non-finite tau, or a surface with more than 2^32 - 1 vertices.
IsoSurface extract_isosurface(const ScalarField& field, double tau, const McOptions& = {});

/// The same surface (the same bytes as extract_isosurface), written into `out`, whose arrays
/// keep their capacity: for a caller that extracts again and again (a server, many
/// isovalues), a surface that fits is written over memory that is already there, with no
/// new mapping and no page for the kernel to zero; a larger one grows the arrays (without
/// copying the old surface). The capacity stays until `out` is freed or shrunk
/// (shrink_to_fit). On an exception `out` is left empty, its capacity kept.
void extract_isosurface_into(const ScalarField& field, double tau, IsoSurface& out,
                             const McOptions& = {});

}  // namespace isoparam
