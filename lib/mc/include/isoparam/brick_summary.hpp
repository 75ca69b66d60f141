#pragma once
// A per-brick value summary for marching cubes, made once per field and reusable across
// isovalues, and the extraction that uses it to skip bricks without reading their voxels.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "isoparam/marching_cubes.hpp"

namespace isoparam {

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

/// The same surface, skipping the bricks that `summary` rules out (it must have been made
/// for this field's lattice with the same brick and region options: InvalidInput if not).
IsoSurface extract_isosurface(const ScalarField& field, double tau, const BrickSummary& summary,
                              const McOptions& = {});
/// The same into a caller's surface, its capacity reused (see extract_isosurface_into).
void extract_isosurface_into(const ScalarField& field, double tau, const BrickSummary& summary,
                             IsoSurface& out, const McOptions& = {});

}  // namespace isoparam
