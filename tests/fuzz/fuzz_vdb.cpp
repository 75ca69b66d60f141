// Fuzz target: OpenVDB. The bytes go to a scratch .vdb file. An accepted grid must sample
// without error, and may_cross() must never deny a crossing that its samples show.
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetSphere.h>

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
    if (*lo < *hi)
      require(f->may_cross(l.box(), mid), "may_cross(whole lattice) where values cross");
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

  // Files written by OpenVDB itself: a level set (inactive values +-background, selection
  // masks) under each compression, saved as half floats, and a file whose first grid is
  // not a float grid, with metadata of several types.
  openvdb::initialize();
  const auto ls = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
      4.0f, openvdb::Vec3f(1.5f, -2.0f, 0.5f), 0.5f, 2.0f);
  ls->setName("ls");
  const std::uint32_t compressions[] = {
      openvdb::io::COMPRESS_ZIP | openvdb::io::COMPRESS_ACTIVE_MASK, openvdb::io::COMPRESS_NONE,
      openvdb::io::COMPRESS_ACTIVE_MASK, openvdb::io::COMPRESS_BLOSC};
  for (const std::uint32_t c : compressions) {
    openvdb::io::File f(tmp.path());
    f.setCompression(c);
    f.write(openvdb::GridCPtrVec{ls});
    f.close();
    out.push_back(read_file(tmp.path()));
  }
  {
    const auto half = ls->deepCopy();
    half->setSaveFloatAsHalf(true);
    openvdb::io::File f(tmp.path());
    f.write(openvdb::GridCPtrVec{half});
    f.close();
    out.push_back(read_file(tmp.path()));
  }
  {
    auto ints = openvdb::Int32Grid::create(0);
    ints->setName("ints");
    ints->tree().setValue(openvdb::Coord(1, 2, 3), 7);
    auto g = openvdb::FloatGrid::create(1.0f);
    g->setName("f");
    g->tree().setValue(openvdb::Coord(-5, 9, 4000), 2.0f);
    g->tree().addTile(1, openvdb::Coord(128, 0, 0), 3.0f, true);
    g->insertMeta("note", openvdb::StringMetadata("x"));
    g->insertMeta("k", openvdb::Int64Metadata(5));
    g->insertMeta("v", openvdb::Vec3DMetadata(openvdb::Vec3d(1, 2, 3)));
    g->insertMeta("on", openvdb::BoolMetadata(true));
    openvdb::MetaMap file_meta;
    file_meta.insertMeta("author", openvdb::StringMetadata("seed"));
    file_meta.insertMeta("m", openvdb::Mat4DMetadata(openvdb::Mat4d::identity()));
    openvdb::io::File f(tmp.path());
    f.write(openvdb::GridCPtrVec{ints, g}, file_meta);
    f.close();
    out.push_back(read_file(tmp.path()));
  }
  return out;
}

std::vector<std::string> dictionary() { return {}; }

}  // namespace isoparam::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  isoparam::fuzz::run_one(data, size);
  return 0;
}
