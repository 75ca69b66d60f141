#pragma once
// Shared helpers of the disks tests: binary masks of synthetic shapes, the real volumes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/network.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/topology.hpp"
#include "isoparam/volume.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam::testing {

/// uint8 {0, 1} mask of F > iso.
inline Volume binary_mask(const ScalarField& f, double iso) {
  const Volume dense = materialize(f);
  std::vector<std::uint8_t> bits(static_cast<std::size_t>(dense.lattice().points()));
  const auto data = dense.data<float>();
  for (std::size_t i = 0; i < bits.size(); ++i)
    bits[i] = static_cast<double>(data[i]) > iso ? 1 : 0;
  return Volume(dense.lattice(), Volume::Storage(std::move(bits)), "mask of " + f.describe());
}

/// A sphere of radius r in an n^3 float volume, its field perturbed by a fixed hash noise
/// of amplitude `noise` (voxels): the level set gets many small handles and bubbles, like a
/// noisy scan's.
inline Volume noisy_sphere(std::int64_t n, double r, double noise) {
  Lattice lat;
  lat.dims = {n, n, n};
  std::vector<float> data(static_cast<std::size_t>(n * n * n));
  const double c = 0.5 * static_cast<double>(n - 1);
  std::size_t idx = 0;
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i, ++idx) {
        std::uint64_t h = static_cast<std::uint64_t>(idx) * 0x9E3779B97F4A7C15ull;
        h ^= h >> 31;
        h *= 0xBF58476D1CE4E5B9ull;
        h ^= h >> 29;
        const double u = static_cast<double>(h >> 11) / 9007199254740992.0;  // [0, 1)
        const double dx = static_cast<double>(i) - c, dy = static_cast<double>(j) - c,
                     dz = static_cast<double>(k) - c;
        data[idx] = static_cast<float>(r - std::sqrt(dx * dx + dy * dy + dz * dz) +
                                       noise * (2.0 * u - 1.0));
      }
  return Volume(lat, Volume::Storage(std::move(data)), "noisy sphere");
}

inline std::string shared_file(const char* name) {
  return std::string(ISOPARAM_SHARED_DATA) + "/" + name;
}

inline bool have_shared(const char* name) { return std::filesystem::exists(shared_file(name)); }

/// The 4*-network of the surface satisfies Theorem 2 (what parameterize checks).
inline void expect_network_ok(const IsoSurface& s, const std::string& what) {
  const FourStarNetwork net = build_network(s);
  const NetworkReport r = validate_network(net, s);
  EXPECT_TRUE(r.ok()) << what << ": " << r.summary();
}

}  // namespace isoparam::testing
