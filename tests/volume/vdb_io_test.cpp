// OpenVDB reader and writer: a sparse sphere round trip, the lattice (active bbox + 1),
// may_cross soundness, transforms, and bad grids.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"
#include "temp_files.hpp"
#include "io_test_util.hpp"

namespace isoparam {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) { return testing::io_tmp_path("vdb_io", name); }

using testing::invalid_input;

constexpr double kBand = 3.0;

/// A narrow-band sphere: signed distance clamped to +-kBand; +kBand is the background.
ProceduralField sphere(Index3 dims, Vec3 spacing, Vec3 origin, Vec3 c, double r) {
  Lattice l;
  l.dims = dims;
  l.spacing = spacing;
  l.origin = origin;
  return ProceduralField(
      l,
      [c, r](double i, double j, double k) {
        const double d =
            std::sqrt((i - c[0]) * (i - c[0]) + (j - c[1]) * (j - c[1]) + (k - c[2]) * (k - c[2])) -
            r;
        return std::clamp(d, -kBand, kBand);
      },
      "sphere");
}

/// Bounding box of the points whose value differs from `bg`.
Box non_background_bbox(const Volume& v, float bg) {
  Box b{{1 << 30, 1 << 30, 1 << 30}, {-1, -1, -1}};
  const auto& d = v.lattice().dims;
  for (std::int64_t k = 0; k < d[2]; ++k)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i)
        if (static_cast<float>(v.value(i, j, k)) != bg) {
          const Index3 p{i, j, k};
          for (int a = 0; a < 3; ++a) {
            b.lo[a] = std::min(b.lo[a], p[a]);
            b.hi[a] = std::max(b.hi[a], p[a] + 1);
          }
        }
  return b;
}

TEST(VdbIo, SparseSphereRoundTrip) {
  const auto field =
      sphere({56, 48, 40}, {0.5, 0.5, 0.5}, {1.0, -2.0, 3.5}, {27.0, 22.5, 19.0}, 11.3);
  const Volume dense = materialize(field);
  const std::string p = tmp_path("sphere.vdb");
  write_vdb(field, p, kBand, "sdf");
  EXPECT_TRUE(testing::leftover_temporaries(p).empty());
  const auto r = read_vdb(p);
  const Lattice& l = r->lattice();

  // Lattice: the active bounding box grown by one voxel on every side.
  const Box act = non_background_bbox(dense, static_cast<float>(kBand));
  for (int a = 0; a < 3; ++a) EXPECT_EQ(l.dims[a], act.size(a) + 2) << a;
  const Vec3 o =
      field.lattice().world(static_cast<double>(act.lo[0] - 1), static_cast<double>(act.lo[1] - 1),
                            static_cast<double>(act.lo[2] - 1));
  for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(l.origin[a], o[a]);
  EXPECT_EQ(l.spacing, (Vec3{0.5, 0.5, 0.5}));

  // Values: every lattice point equals the original field at the same world position.
  std::vector<float> got(static_cast<std::size_t>(l.points()));
  r->sample(l.box(), got);
  std::size_t q = 0, bg = 0;
  for (std::int64_t k = 0; k < l.dims[2]; ++k)
    for (std::int64_t j = 0; j < l.dims[1]; ++j)
      for (std::int64_t i = 0; i < l.dims[0]; ++i, ++q) {
        const std::int64_t si = i + act.lo[0] - 1, sj = j + act.lo[1] - 1, sk = k + act.lo[2] - 1;
        ASSERT_EQ(got[q], static_cast<float>(dense.value(si, sj, sk))) << i << " " << j << " " << k;
        bg += got[q] == static_cast<float>(kBand);
      }
  EXPECT_GT(bg, 0u);  // the border layer is background

  ASSERT_TRUE(r->range().has_value());
  EXPECT_EQ(r->range()->min, -kBand);
  EXPECT_EQ(r->range()->max, kBand);
  EXPECT_THAT(r->describe(), HasSubstr("sdf"));

  // Any sub-box samples the same values as the whole.
  const Box sub{{3, 5, 7}, {20, 11, 30}};
  std::vector<float> part(static_cast<std::size_t>(sub.count()));
  r->sample(sub, part);
  q = 0;
  for (std::int64_t k = sub.lo[2]; k < sub.hi[2]; ++k)
    for (std::int64_t j = sub.lo[1]; j < sub.hi[1]; ++j)
      for (std::int64_t i = sub.lo[0]; i < sub.hi[0]; ++i, ++q)
        ASSERT_EQ(part[q], got[static_cast<std::size_t>(l.linear(i, j, k))]);
}

TEST(VdbIo, MayCrossIsConservativeAndSkipsBackground) {
  const auto field = sphere({64, 64, 64}, {1, 1, 1}, {0, 0, 0}, {31.5, 31.5, 31.5}, 20.0);
  const std::string p = tmp_path("s.vdb");
  write_vdb(field, p, kBand);
  const auto r = read_vdb(p);
  const Lattice& l = r->lattice();
  std::vector<float> all(static_cast<std::size_t>(l.points()));
  r->sample(l.box(), all);
  const double tau = 0.0;
  // A corner box: all background.
  EXPECT_FALSE(r->may_cross(Box{{0, 0, 0}, {6, 6, 6}}, tau));
  // A box straddling the surface, and the whole lattice.
  const std::int64_t c = l.dims[0] / 2;
  const std::int64_t s = c - 20 + 1;  // near the surface along x (lattice starts at bbox - 1)
  EXPECT_TRUE(r->may_cross(Box{{s - 3, c - 2, c - 2}, {s + 3, c + 2, c + 2}}, tau));
  EXPECT_TRUE(r->may_cross(l.box(), tau));
  // Deep inside: all -kBand (tiles after pruning), no crossing at 0, a crossing at -5 none either.
  EXPECT_FALSE(r->may_cross(Box{{c - 4, c - 4, c - 4}, {c + 4, c + 4, c + 4}}, tau));
  EXPECT_FALSE(r->may_cross(l.box(), -5.0));
  EXPECT_FALSE(r->may_cross(l.box(), 3.0));  // F > 3 nowhere
  // Soundness on random boxes: false only if all values lie on one side.
  std::mt19937 rng(7);
  for (int t = 0; t < 400; ++t) {
    Box b;
    for (int a = 0; a < 3; ++a) {
      std::uniform_int_distribution<std::int64_t> lo(0, l.dims[a] - 2);
      b.lo[a] = lo(rng);
      std::uniform_int_distribution<std::int64_t> len(2, 20);
      b.hi[a] = std::min(l.dims[a], b.lo[a] + len(rng));
    }
    const double tt = std::uniform_real_distribution<double>(-3.5, 3.5)(rng);
    bool above = false, below = false;
    for (std::int64_t k = b.lo[2]; k < b.hi[2]; ++k)
      for (std::int64_t j = b.lo[1]; j < b.hi[1]; ++j)
        for (std::int64_t i = b.lo[0]; i < b.hi[0]; ++i)
          (all[static_cast<std::size_t>(l.linear(i, j, k))] > tt ? above : below) = true;
    if (above && below) {
      ASSERT_TRUE(r->may_cross(b, tt)) << b.to_string() << " tau " << tt;
    }
  }
}

TEST(VdbIo, ConcurrentSamplingMatchesSerial) {
  const auto field = sphere({40, 40, 40}, {1, 1, 1}, {0, 0, 0}, {20, 20, 20}, 12.0);
  const std::string p = tmp_path("c.vdb");
  write_vdb(field, p, kBand);
  const auto r = read_vdb(p);
  const Lattice& l = r->lattice();
  std::vector<float> serial(static_cast<std::size_t>(l.points()));
  r->sample(l.box(), serial);
  std::vector<Box> bricks;
  for_each_brick(l.box(), 8, [&](const Box& b) { bricks.push_back(b); });
  std::vector<std::vector<float>> out(bricks.size());
  tbb::parallel_for(std::size_t{0}, bricks.size(), [&](std::size_t q) {
    out[q].resize(static_cast<std::size_t>(bricks[q].count()));
    r->sample(bricks[q], out[q]);
    (void)r->may_cross(bricks[q], 0.0);
  });
  for (std::size_t q = 0; q < bricks.size(); ++q) {
    std::size_t o = 0;
    const Box& b = bricks[q];
    for (std::int64_t k = b.lo[2]; k < b.hi[2]; ++k)
      for (std::int64_t j = b.lo[1]; j < b.hi[1]; ++j)
        for (std::int64_t i = b.lo[0]; i < b.hi[0]; ++i)
          ASSERT_EQ(out[q][o++], serial[static_cast<std::size_t>(l.linear(i, j, k))]);
  }
}

TEST(VdbIo, PerAxisSpacingRoundTripsAndVolumeInput) {
  Lattice l;
  l.dims = {10, 9, 8};
  l.spacing = {0.5, 1.5, 2.0};
  l.origin = {-3, 4, 5};
  std::vector<std::uint8_t> d(static_cast<std::size_t>(l.points()), 0);
  d[static_cast<std::size_t>(l.linear(3, 4, 5))] = 200;
  d[static_cast<std::size_t>(l.linear(6, 4, 2))] = 100;
  const Volume v(l, d);
  const std::string p = tmp_path("aniso.vdb");
  write_vdb(v, p, 0.0);
  const auto r = read_vdb(p);
  EXPECT_EQ(r->lattice().dims, (Index3{6, 3, 6}));  // bbox x 3..6, y 4..4, z 2..5, + 1 each side
  EXPECT_EQ(r->lattice().spacing, l.spacing);
  const Vec3 o = l.world(2, 3, 1);
  EXPECT_EQ(r->lattice().origin, o);
  std::vector<float> one(1);
  r->sample(Box{{1, 1, 4}, {2, 2, 5}}, one);  // index (3,4,5) of the original
  EXPECT_EQ(one[0], 200.0f);
  EXPECT_EQ(r->range()->min, 0.0);
  EXPECT_EQ(r->range()->max, 200.0);
}

void write_grid(const std::string& path, const openvdb::GridBase::Ptr& g) {
  openvdb::io::File f(path);
  f.write(openvdb::GridPtrVec{g});
  f.close();
}

TEST(VdbIo, BadGrids) {
  openvdb::initialize();
  {  // rotated transform
    auto g = openvdb::FloatGrid::create(0.0f);
    g->tree().setValue(openvdb::Coord(1, 2, 3), 1.0f);
    auto xf = openvdb::math::Transform::createLinearTransform(1.0);
    xf->postRotate(0.3, openvdb::math::Z_AXIS);
    g->setTransform(xf);
    const std::string p = tmp_path("rot.vdb");
    write_grid(p, g);
    const std::string msg = invalid_input([&] { read_vdb(p); });
    EXPECT_THAT(msg, HasSubstr(p));
    EXPECT_THAT(msg, HasSubstr("rotated or sheared"));
  }
  {  // NaN voxel
    auto g = openvdb::FloatGrid::create(0.0f);
    g->tree().setValue(openvdb::Coord(1, 2, 3), std::numeric_limits<float>::quiet_NaN());
    const std::string p = tmp_path("nan.vdb");
    write_grid(p, g);
    const std::string msg = invalid_input([&] { read_vdb(p); });
    EXPECT_THAT(msg, HasSubstr("(1, 2, 3)"));
    EXPECT_THAT(msg, HasSubstr("NaN"));
  }
  {  // no active voxel
    auto g = openvdb::FloatGrid::create(0.0f);
    const std::string p = tmp_path("empty.vdb");
    write_grid(p, g);
    EXPECT_THAT(invalid_input([&] { read_vdb(p); }), HasSubstr("no active voxels"));
  }
  {  // not a float grid; a name that is not there
    auto g = openvdb::Int32Grid::create(0);
    g->setName("ints");
    g->tree().setValue(openvdb::Coord(0), 5);
    const std::string p = tmp_path("int.vdb");
    write_grid(p, g);
    EXPECT_THAT(invalid_input([&] { read_vdb(p); }), HasSubstr("no float grid"));
    EXPECT_THAT(invalid_input([&] { read_vdb(p, "ints"); }), HasSubstr("only FloatGrid"));
    EXPECT_THAT(invalid_input([&] { read_vdb(p, "nope"); }), HasSubstr("grids: 'ints'"));
  }
  {  // garbage and truncated files
    const std::string p = tmp_path("garbage.vdb");
    std::ofstream(p) << "this is not a vdb file, just text that is long enough to read";
    EXPECT_THAT(invalid_input([&] { read_vdb(p); }), HasSubstr(p));
    const auto field = sphere({16, 16, 16}, {1, 1, 1}, {0, 0, 0}, {8, 8, 8}, 5.0);
    const std::string good = tmp_path("good.vdb");
    write_vdb(field, good, kBand);
    std::ifstream in(good, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    const std::string cut = tmp_path("cut.vdb");
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    EXPECT_THAT(invalid_input([&] { read_vdb(cut); }), HasSubstr(cut));
  }
  EXPECT_THROW(read_vdb(tmp_path("missing.vdb")), IoError);
  const auto field = sphere({8, 8, 8}, {1, 1, 1}, {0, 0, 0}, {4, 4, 4}, 2.0);
  EXPECT_THROW(write_vdb(field, tmp_path("bg.vdb"), std::nan("")), InvalidInput);
  EXPECT_THROW(write_vdb(field, tmp_path("no/such/dir/x.vdb"), 0.0), IoError);
}

}  // namespace
}  // namespace isoparam
