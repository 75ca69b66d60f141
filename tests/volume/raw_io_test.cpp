// Raw volumes with an explicit spec, and the spec parser.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdint>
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

std::string tmp_path(const std::string& name) { return testing::io_tmp_path("raw_io", name); }

void write_bytes(const std::string& path, std::string_view bytes) { testing::write_test_bytes(path, bytes); }

TEST(RawIo, ReadsEveryTypeWithHeaderSkipAndByteOrder) {
  std::vector<std::uint16_t> v(4 * 3 * 2);
  for (std::size_t q = 0; q < v.size(); ++q) v[q] = static_cast<std::uint16_t>(q * 2749 + 1);
  std::string le, be;
  for (auto x : v) {
    le += static_cast<char>(x & 0xff);
    le += static_cast<char>(x >> 8);
    be += static_cast<char>(x >> 8);
    be += static_cast<char>(x & 0xff);
  }
  RawSpec spec = parse_raw_spec("4x3x2:uint16");
  spec.header_bytes = 5;
  spec.spacing = {0.5, 0.25, 3};
  spec.origin = {1, 2, 3};
  const std::string p = tmp_path("le.raw");
  write_bytes(p, "HEADR" + le);
  const Volume r = read_raw(p, spec);
  EXPECT_TRUE(std::ranges::equal(r.data<std::uint16_t>(), v));
  EXPECT_EQ(r.lattice().spacing, (Vec3{0.5, 0.25, 3}));
  EXPECT_EQ(r.lattice().origin, (Vec3{1, 2, 3}));

  RawSpec bspec = parse_raw_spec("4x3x2:uint16:be");
  const std::string pb = tmp_path("be.raw");
  write_bytes(pb, be);
  EXPECT_TRUE(std::ranges::equal(read_raw(pb, bspec).data<std::uint16_t>(), v));

  const std::string pf = tmp_path("f.raw");
  std::vector<float> f = {1.5f, -2.25f, 3e8f, 0.0f, 1e-20f, -7.0f};
  write_bytes(pf, std::string(reinterpret_cast<const char*>(f.data()), f.size() * 4));
  EXPECT_TRUE(std::ranges::equal(read_raw(pf, parse_raw_spec("1x2x3:float32")).data<float>(), f));
  EXPECT_EQ(read_raw(pf, parse_raw_spec("24x1x1:uint8")).type(), VoxelType::UInt8);
  EXPECT_EQ(read_raw(pf, parse_raw_spec("3x2x2:int16")).type(), VoxelType::Int16);
}

TEST(RawIo, FileSizeMustMatchExactly) {
  const std::string p = tmp_path("v.raw");
  write_bytes(p, std::string(25, '\0'));
  for (const char* spec : {"4x3x2:uint8", "4x3x2:uint16", "5x5x2:uint8"}) {
    SCOPED_TRACE(spec);
    try {
      read_raw(p, parse_raw_spec(spec));
      ADD_FAILURE() << "no exception";
    } catch (const InvalidInput& e) {
      EXPECT_THAT(e.what(), HasSubstr(p));
      EXPECT_THAT(e.what(), HasSubstr("file size is 25 bytes"));
      EXPECT_THAT(e.what(), HasSubstr("need exactly"));
    }
  }
  RawSpec s = parse_raw_spec("4x3x2:uint8");
  s.header_bytes = 1;
  EXPECT_NO_THROW(read_raw(p, s));
  s.header_bytes = 100;
  EXPECT_THROW(read_raw(p, s), InvalidInput);
  EXPECT_THROW(read_raw(tmp_path("missing.raw"), s), IoError);
  std::vector<float> nan(6, std::numeric_limits<float>::quiet_NaN());
  write_bytes(p, std::string(reinterpret_cast<const char*>(nan.data()), 24));
  try {
    read_raw(p, parse_raw_spec("1x2x3:float"));
    ADD_FAILURE() << "no exception";
  } catch (const InvalidInput& e) {
    EXPECT_THAT(e.what(), HasSubstr("NaN"));
  }
}

TEST(RawIo, ParseSpec) {
  const RawSpec s = parse_raw_spec("128x128x16:uint16");
  EXPECT_EQ(s.dims, (Index3{128, 128, 16}));
  EXPECT_EQ(s.type, VoxelType::UInt16);
  EXPECT_FALSE(s.big_endian);
  EXPECT_TRUE(parse_raw_spec("1x2x3:int16:be").big_endian);
  EXPECT_FALSE(parse_raw_spec("1x2x3:int16:le").big_endian);
  EXPECT_EQ(parse_raw_spec("1x2x3:f32").type, VoxelType::Float32);
  EXPECT_EQ(parse_raw_spec("1x2x3:u8").type, VoxelType::UInt8);
  for (const char* bad : {"", "128x128:uint16", "128x128x16", "128x128x16:int32", "0x1x1:uint8",
                          "-1x1x1:uint8", "1x1x1:uint8:xe", "1x1x1:uint8:be:x", "1x1x1x:uint8",
                          "axbxc:uint8", "4000000x4000000x4000000:uint8", " 1x1x1:uint8"}) {
    try {
      parse_raw_spec(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InvalidInput& e) {
      EXPECT_THAT(e.what(), HasSubstr(std::string("'") + bad + "'"));
    }
  }
}

}  // namespace
}  // namespace isoparam
