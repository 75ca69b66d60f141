#pragma once
// Synthetic fields for tests, benchmarks and the embedded default. All are procedural
// (evaluated per lattice point, never materialized), at any resolution, with unit
// spacing and zero origin unless stated. Each documents its isovalue and the topology of
// its surface there.
#include <cstdint>
#include <memory>

#include "isoparam/volume.hpp"

namespace isoparam::synthetic {

/// The paper's Example 1: top portion of an ellipsoid with a convex protrusion and a
/// concave dent, a CSG (min/max) of scaled copies of one distance-like field. Default
/// n = 32 as in the paper. Surface at iso = example1_iso is a topological disk leaving
/// the volume through its bottom face.
std::unique_ptr<ProceduralField> example1(std::int64_t n = 32);
inline constexpr double example1_iso = 0.0;

/// A mold-like relief (a stamping mold for a hand tool): height field over y-z, default
/// 30 x 150 x 200 lattice; a disk at iso = mold_iso.
std::unique_ptr<ProceduralField> mold(std::int64_t nx = 30, std::int64_t ny = 150,
                                      std::int64_t nz = 200);
inline constexpr double mold_iso = 0.0;

/// Sphere of radius r (lattice units) centred in an n^3 lattice: F = r - |p - c|
/// (inside positive), closed, chi = 2.
std::unique_ptr<ProceduralField> sphere(std::int64_t n, double r);
/// Torus with major radius R and minor radius r, axis z: chi = 0.
std::unique_ptr<ProceduralField> torus(std::int64_t n, double R, double r);
/// Two tori fused side by side (genus 2): chi = -2.
std::unique_ptr<ProceduralField> double_torus(std::int64_t n);
/// Gyroid sin x cos y + sin y cos z + sin z cos x with `periods` periods per side:
/// high genus, open at the volume faces.
std::unique_ptr<ProceduralField> gyroid(std::int64_t n, double periods = 2.0);

}  // namespace isoparam::synthetic
