// The count-scan-fill extraction gives the same output as the extraction it replaced
// (mc_reference.hpp): the same vertices (positions to the bit, tags) in the same order and
// the same triangles, on analytic fields, random fields full of ties in every voxel type,
// and the real volumes of ../shared/data; on 1, 2 and 4 threads; with and without a brick
// summary, which is reusable across isovalues and skips bricks without changing anything.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>

#include "isoparam/error.hpp"
#include "isoparam/brick_summary.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/volume_io.hpp"
#include "mc_reference.hpp"
#include "same_surface.hpp"

namespace isoparam {
namespace {

std::string shared_file(const char* name) { return std::string(ISOPARAM_SHARED_DATA) + "/" + name; }

using testing::extract_on_threads;

// Keeps the compiler from dropping the stores to a block that is freed right after.
void benchmark_clobber(void* p) { asm volatile("" : : "r"(p) : "memory"); }

// Bit for bit, and the same lattice work (edge vertices, cells, bricks) as the reference.
void expect_same(const IsoSurface& a, const IsoSurface& b, const std::string& what) {
  testing::expect_same_surface(a, b, what);
  if (::testing::Test::HasFatalFailure()) return;
  EXPECT_EQ(a.stats.edge_vertices, b.stats.edge_vertices) << what;
  EXPECT_EQ(a.stats.cells, b.stats.cells) << what;
  EXPECT_EQ(a.stats.bricks, b.stats.bricks) << what;
}

// The reference, then the rewrite on 1, 2 and 4 threads, and with a summary.
void check_field(const ScalarField& f, double tau, const McOptions& o, const std::string& what) {
  const IsoSurface ref = testing::reference::extract_isosurface(f, tau, o);
  for (int threads : {1, 2, 4})
    expect_same(extract_on_threads(threads, f, tau, o), ref, what + ", " + std::to_string(threads) + " threads");
  const BrickSummary summary = BrickSummary::of(f, o);
  expect_same(extract_isosurface(f, tau, summary, o), ref, what + ", with a brick summary");
}

template <class T>
Volume random_volume(Index3 dims, int levels, std::uint32_t seed, double scale = 1.0, double shift = 0.0) {
  Lattice l;
  l.dims = dims;
  l.spacing = {0.7, 1.3, 2.1};
  l.origin = {-3.0, 5.0, 0.25};
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> d(0, levels - 1);
  std::vector<T> v(static_cast<std::size_t>(l.points()));
  for (T& x : v) x = static_cast<T>(scale * d(rng) + shift);
  return Volume(l, std::move(v), "random");
}

TEST(McIdentical, AnalyticFieldsOnAnyBrickLayout) {
  const auto sphere = synthetic::sphere(41, 15.3);
  const auto torus = synthetic::torus(48, 14.0, 6.0);
  const auto gyroid = synthetic::gyroid(50, 3.0);
  const auto ex1 = synthetic::example1(64);
  for (std::int64_t brick : {32, 8, 13, 2, 70}) {
    McOptions o;
    o.brick = brick;
    const std::string b = " brick " + std::to_string(brick);
    check_field(*sphere, synthetic::sphere_iso, o, "sphere" + b);
    check_field(*torus, synthetic::torus_iso, o, "torus" + b);
    check_field(*gyroid, synthetic::gyroid_iso, o, "gyroid" + b);
    check_field(*ex1, synthetic::example1_iso, o, "example1" + b);
  }
  McOptions o;
  o.brick = 7;
  o.region = Box{{3, 5, 2}, {40, 33, 47}};
  o.edge_clamp = 0.1;
  check_field(*gyroid, 0.3, o, "gyroid region");
}

TEST(McIdentical, RandomFieldsWithTiesInEveryVoxelType) {
  const Index3 dims{37, 29, 23};
  for (std::int64_t brick : {32, 5, 2}) {
    McOptions o;
    o.brick = brick;
    const std::string b = " brick " + std::to_string(brick);
    const Volume u8 = random_volume<std::uint8_t>(dims, 4, 1);
    for (double tau : {1.0, 1.5, 0.0, 2.999, -7.0, 300.0}) check_field(u8, tau, o, "uint8 tau " + std::to_string(tau) + b);
    const Volume i16 = random_volume<std::int16_t>(dims, 5, 2, 1000.0, -2000.0);
    for (double tau : {0.0, -1000.0, -999.5, -40000.0}) check_field(i16, tau, o, "int16 tau " + std::to_string(tau) + b);
    const Volume u16 = random_volume<std::uint16_t>(dims, 3, 3, 30000.0);
    for (double tau : {30000.0, 29999.99, 70000.0}) check_field(u16, tau, o, "uint16 tau " + std::to_string(tau) + b);
    const Volume f32 = random_volume<float>(dims, 7, 4, 0.1, -0.3);
    // 0.1 * 3 - 0.3 is a float that differs from the double 0.0: ties in float, not double.
    for (double tau : {0.0, static_cast<double>(static_cast<float>(0.1 * 4 - 0.3)), 0.1, 1e30, -1e30})
      check_field(f32, tau, o, "float tau " + std::to_string(tau) + b);
  }
}

// A dense volume's bricks are cut out of rows classified over a span of bricks: spans of
// several words, bricks starting at every bit offset (odd brick sizes, a region starting at
// odd x), skipped bricks inside a span (the summary), in every voxel type.
TEST(McIdentical, DenseRowsCutAtAnyBitOffset) {
  const Index3 dims{203, 11, 9};
  const Volume u8 = random_volume<std::uint8_t>(dims, 3, 11);
  const Volume i16 = random_volume<std::int16_t>(dims, 3, 12, 7.0, -5.0);
  const Volume u16 = random_volume<std::uint16_t>(dims, 3, 13, 100.0);
  const Volume f32 = random_volume<float>(dims, 3, 14, 0.5, -0.5);
  for (std::int64_t brick : {5, 13, 31, 70, 1024}) {
    for (const Box& region : {Box{}, Box{{3, 1, 0}, {202, 11, 8}}, Box{{67, 2, 1}, {190, 9, 9}}}) {
      McOptions o;
      o.brick = brick;
      o.region = region;
      const std::string b = " brick " + std::to_string(brick) + " region " + region.to_string();
      check_field(u8, 0.5, o, "uint8" + b);
      check_field(i16, 0.0, o, "int16" + b);
      check_field(u16, 100.0, o, "uint16" + b);
      check_field(f32, 0.0, o, "float" + b);
    }
  }
  // Sparse: a ball in a wide volume, so the summary skips bricks between used ones.
  Lattice l;
  l.dims = {260, 24, 20};
  std::vector<float> v(static_cast<std::size_t>(l.points()));
  for (std::int64_t k = 0; k < l.dims[2]; ++k)
    for (std::int64_t j = 0; j < l.dims[1]; ++j)
      for (std::int64_t i = 0; i < l.dims[0]; ++i) {
        const double x = static_cast<double>(i % 90) - 40.0, y = static_cast<double>(j) - 11.5,
                     z = static_cast<double>(k) - 9.5;
        v[static_cast<std::size_t>(l.linear(i, j, k))] = static_cast<float>(8.0 - std::sqrt(x * x + y * y + z * z));
      }
  const Volume balls(l, std::move(v), "balls");
  for (std::int64_t brick : {7, 16}) {
    McOptions o;
    o.brick = brick;
    check_field(balls, 0.0, o, "balls brick " + std::to_string(brick));
  }
}

// The output arrays are sized without being written (MeshArray, no zero-fill) and pass 2
// fills them, so every element must be written by the fill. Over storage that held a
// pattern just before (small arrays come from the heap the pattern's blocks went back to;
// arrays of 2 MiB and more are fresh mappings, which read as zero, and no vertex or
// triangle of a surface is all zero: a vertex at t = 0 of its edge or a triangle (0, 0, 0)),
// the surface is the zero-filled reference's, on 1, 2 and 4 threads.
TEST(McIdentical, OutputIsWrittenWholeOverDirtyStorage) {
  const auto sphere = synthetic::sphere(41, 15.3);
  const auto gyroid = synthetic::gyroid(64, 63.0 / 8.0);  // about 0.3 M triangles: mapped arrays
  for (const ScalarField* f : {static_cast<const ScalarField*>(sphere.get()),
                               static_cast<const ScalarField*>(gyroid.get())}) {
    const IsoSurface ref = testing::reference::extract_isosurface(*f, 0.0, {});
    ASSERT_GT(ref.mesh.num_triangles(), 1000u);
    for (int threads : {1, 2, 4}) {
      for (const std::size_t bytes : {ref.mesh.num_vertices() * sizeof(Vec3), ref.mesh.num_vertices() * sizeof(VertexTag),
                                      ref.mesh.num_triangles() * sizeof(Triangle)}) {
        void* dirt = ::operator new(bytes);
        std::memset(dirt, 0xa5, bytes);
        benchmark_clobber(dirt);
        ::operator delete(dirt);
      }
      expect_same(extract_on_threads(threads, *f, 0.0, {}), ref,
                  f->describe() + " over dirty storage, " + std::to_string(threads) + " threads");
    }
  }
}

TEST(McIdentical, RealVolumes) {
  struct Case {
    const char* file;
    double tau;
    Box crop;
  };
  const Case cases[] = {
      {"cgal_skull_64.nrrd", 2.9, {}},
      {"dxsamples_mri_head_128x128x16.nrrd", 8000.0, {}},
      {"mricron_ch2_brainmask_181x217x181.nrrd", 0.5, {}},
      {"mricron_ch2_181x217x181.nrrd", 60.0, {}},
      {"mricron_ch2_181x217x181.nrrd", 110.0, {{40, 50, 60}, {140, 150, 120}}},
      {"mricron_ch2better_301x370x316.nrrd", 30.0, {}},
  };
  int found = 0;
  for (const Case& c : cases) {
    if (!std::filesystem::exists(shared_file(c.file))) continue;
    ++found;
    const Volume v = read_nrrd(shared_file(c.file));
    McOptions o;
    o.region = c.crop;
    check_field(v, c.tau, o, c.file);
  }
  if (found == 0) GTEST_SKIP() << "no volumes in " << ISOPARAM_SHARED_DATA;
}

TEST(McIdentical, SummaryIsReusedAcrossIsovaluesAndSkipsBricks) {
  const auto field = synthetic::sphere(100, 30.0);
  const Volume v = materialize(*field);
  McOptions o;
  o.brick = 16;
  const BrickSummary summary = BrickSummary::of(v, o);
  EXPECT_EQ(summary.bricks(), 7u * 7u * 7u);
  for (double tau : {-10.0, 0.0, 5.5, 29.0}) {
    const IsoSurface a = extract_isosurface(v, tau, o);
    const IsoSurface b = extract_isosurface(v, tau, summary, o);
    expect_same(b, a, "tau " + std::to_string(tau));
    EXPECT_EQ(a.stats.bricks_skipped, 0u);
    EXPECT_GT(b.stats.bricks_skipped, 0u) << tau;
    EXPECT_GT(b.mesh.num_triangles(), 0u) << tau;
  }
  // Outside the range: every brick skipped, an empty surface.
  const IsoSurface none = extract_isosurface(v, 1e6, summary, o);
  EXPECT_EQ(none.stats.bricks_skipped, none.stats.bricks);
  EXPECT_EQ(none.mesh.num_vertices(), 0u);
  // A summary made for other options is refused.
  McOptions other = o;
  other.brick = 8;
  EXPECT_THROW(extract_isosurface(v, 0.0, summary, other), InvalidInput);
  other = o;
  other.region = Box{{0, 0, 0}, {50, 100, 100}};
  EXPECT_THROW(extract_isosurface(v, 0.0, summary, other), InvalidInput);
}

TEST(McIdentical, SummaryRejectsNonFiniteSamplesAndHonoursCancel) {
  Lattice l;
  l.dims = {20, 20, 20};
  ProceduralField bad(l, [](double i, double, double) { return i > 10 ? std::nan("") : 1.0; }, "nan");
  EXPECT_THROW(BrickSummary::of(bad), InvalidInput);
  const auto field = synthetic::sphere(64, 20.0);
  McOptions o;
  o.brick = 8;
  o.progress = [](std::int64_t done, std::int64_t) { return done < 3; };
  EXPECT_THROW(BrickSummary::of(*field, o), Cancelled);
}


// extract_isosurface_into writes the surface into a caller's arrays, keeping their capacity:
// the same bytes as a fresh extraction whether the new surface is smaller than the last
// (written over the old one's data, in place), as large again, or larger (the arrays grow);
// with a summary too; a cancelled call leaves the surface empty, its capacity kept.
TEST(McIdentical, IntoAnExistingSurfaceReusesItsCapacity) {
  const Volume big = materialize(*synthetic::gyroid(64, 63.0 / 8.0));  // 0.3 M triangles: mapped arrays
  const auto small = synthetic::sphere(41, 15.3);
  const auto bigger = synthetic::gyroid(80, 79.0 / 8.0);
  const BrickSummary summary = BrickSummary::of(big);
  const IsoSurface ref_big = extract_isosurface(big, 0.0);
  const IsoSurface ref_small = extract_isosurface(*small, 0.0);
  const IsoSurface ref_bigger = extract_isosurface(*bigger, 0.0);
  ASSERT_LT(ref_small.mesh.num_vertices(), ref_big.mesh.num_vertices());
  ASSERT_LT(ref_big.mesh.num_vertices(), ref_bigger.mesh.num_vertices());
  for (int threads : {1, 2}) {
    tbb::task_arena arena(threads);
    arena.execute([&] {
      const std::string on = ", " + std::to_string(threads) + " threads";
      IsoSurface s;
      extract_isosurface_into(big, 0.0, s);
      expect_same(s, ref_big, "first call" + on);
      const Vec3* pos = s.mesh.positions.data();
      const VertexTag* tags = s.tags.data();
      const Triangle* tri = s.mesh.triangles.data();
      const std::size_t cap = s.mesh.positions.capacity();
      extract_isosurface_into(*small, 0.0, s);
      expect_same(s, ref_small, "smaller, over the last surface" + on);
      EXPECT_EQ(s.mesh.positions.data(), pos);
      EXPECT_EQ(s.tags.data(), tags);
      EXPECT_EQ(s.mesh.triangles.data(), tri);
      EXPECT_EQ(s.mesh.positions.capacity(), cap);
      extract_isosurface_into(big, 0.0, summary, s);
      expect_same(s, ref_big, "as large again, with a summary" + on);
      EXPECT_EQ(s.mesh.positions.data(), pos);
      EXPECT_EQ(s.mesh.triangles.data(), tri);
      extract_isosurface_into(*bigger, 0.0, s);
      expect_same(s, ref_bigger, "larger: the arrays grow" + on);
      EXPECT_GE(s.mesh.positions.capacity(), ref_bigger.mesh.num_vertices());
      const std::size_t grown = s.mesh.triangles.capacity();
      McOptions cancel;
      cancel.progress = [](std::int64_t done, std::int64_t total) { return done < total / 2; };
      EXPECT_THROW(extract_isosurface_into(big, 0.0, s, cancel), Cancelled);
      EXPECT_EQ(s.mesh.num_vertices(), 0u);
      EXPECT_EQ(s.mesh.num_triangles(), 0u);
      EXPECT_EQ(s.tags.size(), 0u);
      EXPECT_EQ(s.mesh.triangles.capacity(), grown);
      extract_isosurface_into(*small, 0.0, s);
      expect_same(s, ref_small, "after a cancelled call" + on);
    });
  }
}

}  // namespace
}  // namespace isoparam
