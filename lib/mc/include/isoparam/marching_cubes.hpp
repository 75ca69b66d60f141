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
#include <vector>

#include "isoparam/mesh.hpp"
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
  std::vector<VertexTag> tags;  ///< one per vertex
  Lattice lattice;              ///< of the field it came from
  double iso = 0.0;
  McStats stats;
};

/// The value range of each brick of one field (the bricks of McOptions::brick over
/// McOptions::region, each with its points and the next layer), made once per field and
/// reusable for any isovalue: a server that extracts many isovalues of one volume keeps
/// it, and extraction skips the bricks whose range cannot cross tau without reading their
/// voxels. Immutable, safe to share between threads; about 16 bytes per brick.
class BrickSummary {
 public:
  BrickSummary() = default;
  /// Reads every voxel once (in parallel; in the native type where the field has one).
  /// Throws InvalidInput like extract_isosurface for a bad region or non-finite values;
  /// Cancelled when opt.progress returns false.
  static BrickSummary of(const ScalarField& field, const McOptions& opt = {});

  /// Whether brick `id` (x fastest, then y, then z) may hold a sign change of F - tau.
  bool may_cross(std::size_t id, double tau) const {
    return ranges_[2 * id + 1] > tau && ranges_[2 * id] <= tau;
  }
  const Lattice& lattice() const { return lattice_; }
  const Box& region() const { return region_; }
  std::int64_t brick() const { return brick_; }
  std::size_t bricks() const { return ranges_.size() / 2; }
  std::size_t bytes() const { return ranges_.size() * sizeof(double); }

 private:
  Lattice lattice_{};
  Box region_{};
  std::int64_t brick_ = 0;
  std::vector<double> ranges_;  // min, max per brick
};

/// Extracts the isosurface F = tau. Throws InvalidInput for a lattice with fewer than two
/// points along an axis, a non-finite tau, or a surface with more than 2^32 - 1 vertices.
///
/// Memory: the output (positions 24 and tags 16 bytes per vertex, 12 per triangle) plus 4
/// bytes per row of points of each brick the surface passes and one brick's scratch per
/// thread. Dense volumes are read in their native type, in place.
IsoSurface extract_isosurface(const ScalarField& field, double tau, const McOptions& = {});

/// The same surface, skipping the bricks that `summary` rules out (it must have been made
/// for this field's lattice with the same brick and region options: InvalidInput if not).
IsoSurface extract_isosurface(const ScalarField& field, double tau, const BrickSummary& summary,
                              const McOptions& = {});

}  // namespace isoparam
