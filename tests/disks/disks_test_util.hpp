#pragma once
// Shared helpers of the disks tests: binary masks of synthetic shapes, the real volumes.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <string>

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
