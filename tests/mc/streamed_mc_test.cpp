// Marching cubes over a StreamedVolume gives the in-memory volume's surface bit for bit (the
// same vertices in the same order, the same tags and triangles): on files written here in
// every sample type and byte order, with sizes that are not multiples of the brick or the
// chunk, through caches that evict, on 1 and 2 threads, with a brick summary; and on the real
// volumes of ../shared/data.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <filesystem>

#include "isoparam/brick_summary.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/streamed_volume.hpp"
#include "isoparam/volume_io.hpp"
#include "volume/io_test_util.hpp"
#include "volume/stream_files.hpp"
#include "same_surface.hpp"

namespace isoparam {
namespace {

using testing::FileSample;
namespace fs = std::filesystem;

std::string tmp(const std::string& name) { return testing::io_tmp_path("streamed_mc", name); }

using testing::extract_on_threads;

void expect_same(const IsoSurface& a, const IsoSurface& b, const std::string& what) {
  ASSERT_GT(b.mesh.num_triangles(), 0u) << what << ": the test needs a surface";
  testing::expect_same_surface(a, b, what);
}

/// The streamed field's surface on 1 and 2 threads, and with a summary, equals the
/// in-memory volume's.
void check(const StreamedVolume& s, const Volume& v, double tau, const McOptions& o,
           const std::string& what) {
  const IsoSurface ref = extract_isosurface(v, tau, o);
  for (int threads : {1, 2})
    expect_same(extract_on_threads(threads, s, tau, o), ref,
                what + ", " + std::to_string(threads) + " threads");
  expect_same(extract_isosurface(s, tau, BrickSummary::of(s, o), o), ref,
              what + ", with a summary");
}

// Blobs with plateaus: many ties at integer isovalues, ambiguous faces, several components.
double blobs(std::int64_t i, std::int64_t j, std::int64_t k) {
  const double x = static_cast<double>(i), y = static_cast<double>(j), z = static_cast<double>(k);
  return std::sin(0.31 * x) + std::cos(0.27 * y) + std::sin(0.23 * z + 0.1 * x);
}

struct TypeCase {
  FileSample type;
  double scale, shift, tau;
};

TEST(StreamedMc, SameSurfaceForEveryTypeByteOrderAndOddSize) {
  const Index3 d{70, 45, 39};
  const TypeCase cases[] = {{FileSample::UInt8, 40, 128, 130},
                            {FileSample::Int8, 40, 0, 2},
                            {FileSample::Int16, 9000, 0, 1200},
                            {FileSample::UInt16, 9000, 30000, 31000},
                            {FileSample::Float32, 1, 0, 0.3}};
  for (const TypeCase& c : cases)
    for (bool big : {false, true}) {
      const std::string name = std::string(testing::nrrd_type_name(c.type)) + (big ? "_be" : "_le");
      SCOPED_TRACE(name);
      const auto value = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
        const double b = c.scale * blobs(i, j, k) + c.shift;
        return c.type == FileSample::Float32 ? b : std::round(b);
      };
      const std::string p = tmp(name + (big ? ".nhdr" : ".nrrd"));  // big endian: detached
      testing::write_raw_nrrd(p, d, c.type, big, testing::sample_bytes(d, c.type, big, value), big);
      const Volume v = read_nrrd(p);
      StreamOptions so;
      so.cache_bytes = 64 << 10;
      const auto s = StreamedVolume::open(p, so);
      for (std::int64_t brick : {16, 32}) {
        McOptions o;
        o.brick = brick;
        check(*s, v, c.tau, o, name + ", brick " + std::to_string(brick));
      }
      McOptions crop;
      crop.region = Box{{3, 5, 2}, {61, 44, 37}};
      check(*s, v, c.tau, crop, name + ", crop");
    }
}

/// A minimal NIfTI-1 .nii (native byte order, int16, unit spacing) written byte by byte:
/// the 348-byte header at its documented offsets, 4 bytes of extension flag, the voxels.
std::string nifti_int16(const Index3& d, const std::string& voxels) {
  std::string h(352, '\0');
  const auto put = [&](std::size_t at, const auto v) { std::memcpy(h.data() + at, &v, sizeof(v)); };
  put(0, std::int32_t{348});  // sizeof_hdr
  const std::int16_t dim[8] = {3,
                               static_cast<std::int16_t>(d[0]),
                               static_cast<std::int16_t>(d[1]),
                               static_cast<std::int16_t>(d[2]),
                               1,
                               1,
                               1,
                               1};
  std::memcpy(h.data() + 40, dim, sizeof(dim));  // dim
  put(70, std::int16_t{4});                      // datatype: DT_INT16
  put(72, std::int16_t{16});                     // bitpix
  const float pixdim[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  std::memcpy(h.data() + 76, pixdim, sizeof(pixdim));  // pixdim
  put(108, 352.0f);                                    // vox_offset
  std::memcpy(h.data() + 344, "n+1", 4);               // magic
  return h + voxels;
}

TEST(StreamedMc, SameSurfaceFromNiftiAndRaw) {
  const Index3 d{53, 41, 35};
  const auto value = [](std::int64_t i, std::int64_t j, std::int64_t k) {
    return std::round(900 * blobs(i, j, k));
  };
  const std::string bytes =
      testing::sample_bytes(d, FileSample::Int16, std::endian::native == std::endian::big, value);
  const std::string nii = tmp("blobs.nii");
  testing::write_file(nii, nifti_int16(d, bytes));
  StreamOptions so;
  so.cache_bytes = 256 << 10;
  check(*StreamedVolume::open(nii, so), read_nifti(nii), 100, {}, "nifti int16");

  const std::string raw = tmp("blobs.raw");
  testing::write_file(raw, bytes);
  RawSpec spec;
  spec.dims = d;
  spec.type = VoxelType::Int16;
  check(*StreamedVolume::open_raw(raw, spec, so), read_raw(raw, spec), -100, {}, "raw int16");
}

struct SharedCase {
  const char* file;
  double iso;
};

// Each real volume (gzip NRRD) written as raw NRRD and streamed; the brain mask also straight
// from its gzip file, decompressed to a temporary.
TEST(StreamedMc, SameSurfaceOnTheRealVolumes) {
  const SharedCase cases[] = {{"cgal_skull_64.nrrd", 2.9},
                              {"dxsamples_mri_head_128x128x16.nrrd", 8000},
                              {"mricron_ch2_181x217x181.nrrd", 60},
                              {"mricron_ch2_brainmask_181x217x181.nrrd", 0.5},
                              {"mricron_ch2better_301x370x316.nrrd", 30}};
  int found = 0;
  for (const SharedCase& c : cases) {
    const std::string src = std::string(ISOPARAM_SHARED_DATA) + "/" + c.file;
    if (!fs::exists(src)) continue;
    ++found;
    SCOPED_TRACE(c.file);
    const Volume v = read_nrrd(src);
    const std::string raw = tmp(std::string("raw_") + c.file);
    NrrdWriteOptions w;
    w.gzip = false;
    write_nrrd(v, raw, w);
    StreamOptions so;
    so.cache_bytes = 8 << 20;
    const auto s = StreamedVolume::open(raw, so);
    const IsoSurface ref = extract_on_threads(2, v, c.iso, {});
    expect_same(extract_on_threads(2, *s, c.iso, {}), ref, std::string(c.file) + " streamed, 2 threads");
    if (std::string(c.file).find("brainmask") != std::string::npos) {
      expect_same(extract_on_threads(1, *s, c.iso, {}), ref, std::string(c.file) + " streamed, 1 thread");
      StreamOptions gz = so;
      gz.decompress_gzip = true;
      gz.temp_dir = fs::path(raw).parent_path().string();
      expect_same(extract_on_threads(2, *StreamedVolume::open(src, gz), c.iso, {}), ref,
                  std::string(c.file) + " decompressed to a temporary");
    }
    fs::remove(raw);
  }
  if (found == 0) GTEST_SKIP() << "no volumes in " << ISOPARAM_SHARED_DATA;
}

}  // namespace
}  // namespace isoparam
