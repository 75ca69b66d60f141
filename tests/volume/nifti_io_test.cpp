// NIfTI-1 reader, tested on files written here with nifticlib itself.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nifti1_io.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"
#include "io_test_util.hpp"

namespace isoparam {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) { return testing::io_tmp_path("nifti_io", name); }

std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

void write_bytes(const std::string& path, std::string_view bytes) { testing::write_test_bytes(path, bytes); }

using testing::invalid_input;

struct NiftiSpec {
  std::vector<int> dims{6, 5, 4};  // nx ny nz [nt ...]
  int datatype = DT_INT16;
  float pixdim[3] = {0.5f, 1.25f, 2.0f};
  float scl_slope = 0.0f;
  float scl_inter = 0.0f;
  int sform_code = 0;
  mat44 sform{};
  int qform_code = 0;
};

struct NiftiDeleter {
  void operator()(nifti_image* p) const { nifti_image_free(p); }
};

/// A nifti_image with the spec's header and a copy of `data`.
std::unique_ptr<nifti_image, NiftiDeleter> make_image(const NiftiSpec& s, const void* data,
                                                      std::size_t bytes) {
  int dims[8] = {static_cast<int>(s.dims.size()), 1, 1, 1, 1, 1, 1, 1};
  for (std::size_t q = 0; q < s.dims.size(); ++q) dims[q + 1] = s.dims[q];
  std::unique_ptr<nifti_image, NiftiDeleter> nim(nifti_make_new_nim(dims, s.datatype, 1));
  EXPECT_TRUE(nim);
  EXPECT_EQ(nim->nvox * static_cast<std::size_t>(nim->nbyper), bytes);
  std::memcpy(nim->data, data, bytes);
  nim->dx = nim->pixdim[1] = s.pixdim[0];
  nim->dy = nim->pixdim[2] = s.pixdim[1];
  nim->dz = nim->pixdim[3] = s.pixdim[2];
  nim->scl_slope = s.scl_slope;
  nim->scl_inter = s.scl_inter;
  nim->sform_code = s.sform_code;
  nim->sto_xyz = s.sform;
  nim->qform_code = s.qform_code;
  if (s.qform_code > 0) {
    nim->quatern_b = nim->quatern_c = nim->quatern_d = 0.0f;
    nim->qoffset_x = -10.0f;
    nim->qoffset_y = 20.5f;
    nim->qoffset_z = 3.0f;
    nim->qfac = 1.0f;
    nim->qto_xyz = nifti_quatern_to_mat44(0, 0, 0, -10.0f, 20.5f, 3.0f, s.pixdim[0], s.pixdim[1],
                                          s.pixdim[2], 1.0f);
  }
  return nim;
}

/// Writes a .nii or .nii.gz (by the path's extension) with nifticlib.
void write_nifti(const std::string& path, const NiftiSpec& s, const void* data, std::size_t bytes) {
  auto nim = make_image(s, data, bytes);
  ASSERT_EQ(nifti_set_filenames(nim.get(), path.c_str(), 0, 1), 0);
  nifti_image_write(nim.get());
  ASSERT_TRUE(fs::exists(path)) << path;
}

template <class T>
std::vector<T> pattern(std::size_t n) {
  std::vector<T> v(n);
  for (std::size_t q = 0; q < n; ++q)
    v[q] =
        static_cast<T>(static_cast<std::int64_t>(q * 37 % 251) + (std::is_signed_v<T> ? -120 : 0));
  v[0] = std::numeric_limits<T>::lowest();
  v[1] = std::numeric_limits<T>::max();
  return v;
}

template <class T, class Stored = T>
void round_trip(int datatype, VoxelType expect) {
  for (const char* ext : {".nii", ".nii.gz"}) {
    SCOPED_TRACE(std::string(nifti_datatype_string(datatype)) + ext);
    NiftiSpec s;
    s.datatype = datatype;
    const auto v = pattern<T>(6 * 5 * 4);
    const std::string p = tmp_path(std::string("rt_") + nifti_datatype_string(datatype) + ext);
    write_nifti(p, s, v.data(), v.size() * sizeof(T));
    const Volume r = read_nifti(p);
    EXPECT_EQ(r.type(), expect);
    EXPECT_EQ(r.lattice().dims, (Index3{6, 5, 4}));
    EXPECT_EQ(r.lattice().spacing, (Vec3{0.5, 1.25, 2.0}));
    EXPECT_EQ(r.lattice().origin, (Vec3{0, 0, 0}));
    const auto d = r.data<Stored>();
    ASSERT_EQ(d.size(), v.size());
    for (std::size_t q = 0; q < v.size(); ++q) ASSERT_EQ(d[q], static_cast<Stored>(v[q])) << q;
  }
}

TEST(NiftiIo, RoundTripEveryType) {
  round_trip<std::uint8_t>(DT_UINT8, VoxelType::UInt8);
  round_trip<std::int8_t, std::int16_t>(DT_INT8, VoxelType::Int16);
  round_trip<std::int16_t>(DT_INT16, VoxelType::Int16);
  round_trip<std::uint16_t>(DT_UINT16, VoxelType::UInt16);
  round_trip<float>(DT_FLOAT32, VoxelType::Float32);
}

TEST(NiftiIo, OriginFromAxisAlignedSformOrQform) {
  const auto v = pattern<std::int16_t>(120);
  {
    NiftiSpec s;
    s.sform_code = 1;
    s.sform.m[0][0] = -0.5f;  // a flipped axis: spacing is its length
    s.sform.m[1][1] = 1.25f;
    s.sform.m[2][2] = 2.0f;
    s.sform.m[0][3] = 7.0f;
    s.sform.m[1][3] = -8.5f;
    s.sform.m[2][3] = 9.25f;
    s.sform.m[3][3] = 1.0f;
    s.pixdim[0] = -0.5f;
    const std::string p = tmp_path("sform.nii");
    write_nifti(p, s, v.data(), v.size() * 2);
    const Volume r = read_nifti(p);
    EXPECT_EQ(r.lattice().origin, (Vec3{7.0, -8.5, 9.25}));
    EXPECT_EQ(r.lattice().spacing, (Vec3{0.5, 1.25, 2.0}));
  }
  {
    NiftiSpec s;
    s.qform_code = 1;
    const std::string p = tmp_path("qform.nii.gz");
    write_nifti(p, s, v.data(), v.size() * 2);
    EXPECT_EQ(read_nifti(p).lattice().origin, (Vec3{-10.0, 20.5, 3.0}));
  }
  {  // rotated sform: the origin stays zero (documented), the spacing is pixdim
    NiftiSpec s;
    s.sform_code = 1;
    s.sform.m[0][1] = 1.0f;
    s.sform.m[1][0] = 1.0f;
    s.sform.m[2][2] = 1.0f;
    s.sform.m[0][3] = 5.0f;
    s.sform.m[3][3] = 1.0f;
    const std::string p = tmp_path("rotated.nii");
    write_nifti(p, s, v.data(), v.size() * 2);
    EXPECT_EQ(read_nifti(p).lattice().origin, (Vec3{0, 0, 0}));
  }
}

TEST(NiftiIo, FourDWithOneVolumeIsRead) {
  NiftiSpec s;
  s.dims = {6, 5, 4, 1};
  const auto v = pattern<std::int16_t>(120);
  const std::string p = tmp_path("t1.nii");
  write_nifti(p, s, v.data(), v.size() * 2);
  const Volume r = read_nifti(p);
  EXPECT_EQ(r.lattice().dims, (Index3{6, 5, 4}));
  EXPECT_TRUE(std::ranges::equal(r.data<std::int16_t>(), v));
}

TEST(NiftiIo, BigEndianFile) {
  // nifticlib writes native order; build a big-endian file from its header by hand.
  NiftiSpec s;
  s.datatype = DT_UINT16;
  const auto v = pattern<std::uint16_t>(120);
  auto nim = make_image(s, v.data(), v.size() * 2);
  nim->iname_offset = 352;
  nifti_1_header h = nifti_convert_nim2nhdr(nim.get());
  std::memcpy(h.magic, "n+1", 4);
  h.vox_offset = 352.0f;
  swap_nifti_header(&h, 1);
  std::string bytes(reinterpret_cast<const char*>(&h), sizeof h);
  bytes += std::string(4, '\0');  // no extensions
  for (std::uint16_t x : v) {
    bytes += static_cast<char>(x >> 8);
    bytes += static_cast<char>(x & 0xff);
  }
  const std::string p = tmp_path("big.nii");
  write_bytes(p, bytes);
  const Volume r = read_nifti(p);
  EXPECT_EQ(r.lattice().spacing, (Vec3{0.5, 1.25, 2.0}));
  EXPECT_TRUE(std::ranges::equal(r.data<std::uint16_t>(), v));
}

TEST(NiftiIo, IdentityScalingIsAcceptedOtherScalingRejected) {
  const auto v = pattern<std::int16_t>(120);
  const auto with = [&](float slope, float inter, const std::string& name) {
    NiftiSpec s;
    s.scl_slope = slope;
    s.scl_inter = inter;
    const std::string p = tmp_path(name);
    write_nifti(p, s, v.data(), v.size() * 2);
    return p;
  };
  EXPECT_NO_THROW(read_nifti(with(0.0f, 0.0f, "s0.nii")));
  EXPECT_NO_THROW(read_nifti(with(0.0f, 7.0f, "s0i.nii")));  // slope 0: no scaling at all
  EXPECT_NO_THROW(read_nifti(with(1.0f, 0.0f, "s1.nii")));
  for (auto [slope, inter] :
       {std::pair{2.0f, 0.0f}, std::pair{1.0f, 5.0f}, std::pair{-1.0f, 0.0f}}) {
    const std::string p = with(slope, inter, "scaled.nii");
    const std::string msg = invalid_input([&] { read_nifti(p); });
    EXPECT_THAT(msg, HasSubstr(p));
    EXPECT_THAT(msg, HasSubstr("scl_slope"));
    EXPECT_THAT(msg, HasSubstr("isovalue"));
  }
}

TEST(NiftiIo, BadInput) {
  const auto v = pattern<std::int16_t>(240);
  {  // unsupported types
    for (int dt : {DT_FLOAT64, DT_INT32, DT_RGB24}) {
      NiftiSpec s;
      s.datatype = dt;
      std::vector<char> raw(
          120 * static_cast<std::size_t>(dt == DT_RGB24 ? 3 : (dt == DT_FLOAT64 ? 8 : 4)), 0);
      const std::string p = tmp_path(std::string("type_") + nifti_datatype_string(dt) + ".nii");
      write_nifti(p, s, raw.data(), raw.size());
      const std::string msg = invalid_input([&] { read_nifti(p); });
      EXPECT_THAT(msg, HasSubstr(p));
      EXPECT_THAT(msg, HasSubstr(nifti_datatype_string(dt)));
      EXPECT_THAT(msg, HasSubstr("supported: uint8"));
    }
  }
  {  // 4-D with 2 volumes
    NiftiSpec s;
    s.dims = {6, 5, 4, 2};
    const std::string p = tmp_path("t2.nii");
    write_nifti(p, s, v.data(), v.size() * 2);
    const std::string msg = invalid_input([&] { read_nifti(p); });
    EXPECT_THAT(msg, HasSubstr("dim[4] is 2"));
  }
  {  // NaN voxel
    NiftiSpec s;
    s.datatype = DT_FLOAT32;
    std::vector<float> f(120, 1.0f);
    f[5] = std::numeric_limits<float>::quiet_NaN();
    const std::string p = tmp_path("nan.nii.gz");
    write_nifti(p, s, f.data(), f.size() * 4);
    const std::string msg = invalid_input([&] { read_nifti(p); });
    EXPECT_THAT(msg, HasSubstr(p));
    EXPECT_THAT(msg, HasSubstr("NaN"));
  }
  NiftiSpec s;
  const std::string good = tmp_path("good.nii");
  write_nifti(good, s, v.data(), 240);
  const std::string bytes = read_bytes(good);
  {  // truncated .nii: data cut
    const std::string p = tmp_path("cut.nii");
    write_bytes(p, bytes.substr(0, bytes.size() - 10));
    const std::string msg = invalid_input([&] { read_nifti(p); });
    EXPECT_THAT(msg, HasSubstr(p));
    EXPECT_THAT(msg, HasSubstr("truncated"));
    EXPECT_THAT(msg, HasSubstr("240 bytes"));
  }
  {  // truncated .nii: inside the header
    const std::string p = tmp_path("cut_header.nii");
    write_bytes(p, bytes.substr(0, 200));
    const std::string msg = invalid_input([&] { read_nifti(p); });
    EXPECT_THAT(msg, HasSubstr(p));
    EXPECT_THAT(msg, HasSubstr("truncated"));
  }
  {  // truncated .nii.gz
    const std::string gz = tmp_path("good.nii.gz");
    write_nifti(gz, s, v.data(), 240);
    const std::string z = read_bytes(gz);
    const std::string p = tmp_path("cut.nii.gz");
    write_bytes(p, z.substr(0, z.size() / 2));
    const std::string msg = invalid_input([&] { read_nifti(p); });
    EXPECT_THAT(msg, HasSubstr(p));
  }
  {  // not NIfTI at all
    const std::string p = tmp_path("garbage.nii");
    write_bytes(p, std::string(400, 'x'));
    EXPECT_THAT(invalid_input([&] { read_nifti(p); }), HasSubstr("not a NIfTI-1 file"));
  }
  {  // zero dims, NIfTI-2, a .hdr/.img magic (nifticlib would silently turn dim 0 into 1)
    const auto patched = [&](const std::string& name, auto&& edit) {
      nifti_1_header h = nifti_convert_nim2nhdr(make_image(s, v.data(), 240).get());
      std::memcpy(h.magic, "n+1", 4);
      h.vox_offset = 352.0f;
      edit(h);
      const std::string p = tmp_path(name);
      write_bytes(
          p, std::string(reinterpret_cast<const char*>(&h), sizeof h) + std::string(4 + 240, '\0'));
      return invalid_input([&] { read_nifti(p); });
    };
    EXPECT_THAT(patched("dim0.nii", [](nifti_1_header& h) { h.dim[2] = 0; }),
                HasSubstr("dim[2] is 0"));
    EXPECT_THAT(patched("ndim2.nii", [](nifti_1_header& h) { h.dim[0] = 2; }),
                HasSubstr("dim[0] is 2"));
    EXPECT_THAT(patched("n2.nii", [](nifti_1_header& h) { h.sizeof_hdr = 540; }),
                HasSubstr("NIfTI-2"));
    EXPECT_THAT(patched("pair.nii", [](nifti_1_header& h) { std::memcpy(h.magic, "ni1", 4); }),
                HasSubstr(".hdr/.img pair"));
    EXPECT_THAT(patched("bitpix.nii", [](nifti_1_header& h) { h.bitpix = 8; }),
                HasSubstr("bitpix"));
    EXPECT_THAT(patched("offset.nii", [](nifti_1_header& h) { h.vox_offset = 100.0f; }),
                HasSubstr("vox_offset"));
  }
  {  // a huge declared size in a small file is rejected before allocating
    nifti_1_header h = nifti_convert_nim2nhdr(make_image(s, v.data(), 240).get());
    h.dim[1] = h.dim[2] = h.dim[3] = 8000;
    std::memcpy(h.magic, "n+1", 4);
    h.vox_offset = 352.0f;
    const std::string p = tmp_path("huge.nii");
    write_bytes(
        p, std::string(reinterpret_cast<const char*>(&h), sizeof h) + std::string(4 + 240, '\0'));
    const std::string msg = invalid_input([&] { read_nifti(p); });
    EXPECT_THAT(msg, HasSubstr("truncated"));
  }
  EXPECT_THROW(read_nifti(tmp_path("missing.nii")), IoError);
}

}  // namespace
}  // namespace isoparam
