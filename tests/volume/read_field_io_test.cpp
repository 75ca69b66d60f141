// read_field: the reader is picked by extension.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"
#include "io_test_util.hpp"

namespace isoparam {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) { return testing::io_tmp_path("read_field_io", name); }

Volume small_volume() {
  Lattice l;
  l.dims = {4, 3, 2};
  l.spacing = {1, 2, 3};
  std::vector<std::int16_t> d(24);
  for (std::size_t q = 0; q < d.size(); ++q) d[q] = static_cast<std::int16_t>(q * 3 - 20);
  return Volume(l, d, "small");
}

void expect_same(const ScalarField& f, const Volume& v) {
  ASSERT_EQ(f.lattice().dims, v.lattice().dims);
  std::vector<float> a(24), b(24);
  f.sample(f.lattice().box(), a);
  v.sample(v.lattice().box(), b);
  EXPECT_EQ(a, b);
}

TEST(ReadField, DispatchesByExtension) {
  const Volume v = small_volume();
  for (const char* name : {"a.nrrd", "b.NRRD", "c.nhdr"}) {
    const std::string p = tmp_path(name);
    write_nrrd(v, p, {.gzip = false, .detached = std::string(name) == "c.nhdr"});
    const auto f = read_field(p);
    ASSERT_TRUE(f);
    expect_same(*f, v);
    EXPECT_NE(dynamic_cast<const Volume*>(f.get()), nullptr);
  }
  const std::string pv = tmp_path("d.vdb");
  write_vdb(v, pv, -1000.0);  // no voxel is background: the lattice is the whole volume + 1
  const auto f = read_field(pv);
  EXPECT_EQ(f->lattice().dims, (Index3{6, 5, 4}));
  // A NIfTI extension goes to the NIfTI reader (which rejects a NRRD's bytes).
  const std::string pn = tmp_path("e.nii");
  write_nrrd(v, pn, {.gzip = false});
  EXPECT_THAT([&] { read_field(pn); }, ::testing::Throws<InvalidInput>());
  try {
    read_field(pn);
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("NIfTI"));
  }
}

TEST(ReadField, UnknownAndRawExtensions) {
  for (const char* name : {"x.png", "x", "x.nrrd.bak"}) {
    try {
      read_field(tmp_path(name));
      ADD_FAILURE() << name;
    } catch (const InvalidInput& e) {
      EXPECT_THAT(e.what(), HasSubstr(name));
      EXPECT_THAT(e.what(), HasSubstr("supported extensions: .nrrd, .nhdr"));
      EXPECT_THAT(e.what(), HasSubstr(".nii.gz"));
      EXPECT_THAT(e.what(), HasSubstr(".vdb"));
    }
  }
  try {
    read_field(tmp_path("x.raw"));
    ADD_FAILURE();
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("RawSpec"));
  }
}

}  // namespace
}  // namespace isoparam
