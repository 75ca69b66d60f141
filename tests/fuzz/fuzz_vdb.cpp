// Fuzz target: OpenVDB. The bytes go to a scratch .vdb file. An accepted grid must sample
// without error, and may_cross() must never deny a crossing that its samples show.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "fuzz/fuzz_target.hpp"
#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam::fuzz {

bool run_one(const std::uint8_t* data, std::size_t size) {
  static const ScratchFile file(".vdb");
  file.write(data, size);
  std::unique_ptr<ScalarField> f;
  try {
    f = read_vdb(file.path());
  } catch (const InvalidInput&) {
    return false;
  } catch (const IoError&) {
    return false;
  }
  const Lattice& l = f->lattice();
  if (l.points() <= (1 << 18)) {
    std::vector<float> v(static_cast<std::size_t>(l.points()));
    f->sample(l.box(), v);
    const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
    require(f->range() && f->range()->min <= *lo && *hi <= f->range()->max,
            "range() holds every sampled value");
    const double mid = 0.5 * (static_cast<double>(*lo) + static_cast<double>(*hi));
    if (*lo < *hi) require(f->may_cross(l.box(), mid), "may_cross(whole lattice) where values cross");
    require(!f->may_cross(l.box(), static_cast<double>(*hi)), "may_cross is false above the max");
  } else {
    std::vector<float> v(8);
    f->sample(Box{{0, 0, 0}, {2, 2, 2}}, v);
  }
  return true;
}

std::vector<std::string> seeds() {
  std::vector<std::string> out;
  const ScratchFile tmp(".seed.vdb");
  Lattice l;
  l.dims = {12, 10, 9};
  l.spacing = {0.5, 0.5, 0.5};
  l.origin = {1, 2, 3};
  const ProceduralField sphere(
      l,
      [](double i, double j, double k) {
        const double d = std::sqrt((i - 6) * (i - 6) + (j - 5) * (j - 5) + (k - 4) * (k - 4)) - 3;
        return std::clamp(d, -2.0, 2.0);
      },
      "sphere");
  write_vdb(sphere, tmp.path(), 2.0);
  out.push_back(read_file(tmp.path()));
  Lattice a = l;
  a.dims = {4, 3, 2};
  a.spacing = {1, 2, 3};
  std::vector<std::uint8_t> d(24, 0);
  d[5] = 9;
  d[17] = 4;
  write_vdb(Volume(a, d), tmp.path(), 0.0, "mask");
  out.push_back(read_file(tmp.path()));
  return out;
}

std::vector<std::string> dictionary() { return {}; }

}  // namespace isoparam::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  isoparam::fuzz::run_one(data, size);
  return 0;
}
