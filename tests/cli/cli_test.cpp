// Runs the built `isoparam` program as scripts do and checks what it prints, writes and
// returns: outputs against direct library calls, exit statuses 0/1/2, one-line errors.
#include <gtest/gtest.h>
#include <png.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "isoparam/config.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/resample.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/topology.hpp"
#include "isoparam/volume_io.hpp"
#include "temp_files.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace isoparam {
namespace {

struct Result {
  int status = -1;
  std::string out, err;
};

using testing::read_text;

std::string quote(const std::string& s) {
  std::string q = "'";
  for (const char c : s) {
    if (c == '\'')
      q += "'\\''";
    else
      q += c;
  }
  return q + "'";
}

/// A PNG file decoded to 8-bit RGBA (libpng's simplified API); empty pixels if it is not one.
struct Picture {
  std::uint32_t width = 0, height = 0;
  std::vector<std::uint8_t> rgba;
  std::array<std::uint8_t, 4> at(std::uint32_t x, std::uint32_t y) const {
    const std::size_t o = (static_cast<std::size_t>(y) * width + x) * 4;
    return {rgba[o], rgba[o + 1], rgba[o + 2], rgba[o + 3]};
  }
  /// Distinct RGBA values in the picture.
  std::size_t colours() const {
    std::vector<std::uint32_t> c(rgba.size() / 4);
    for (std::size_t i = 0; i < c.size(); ++i)
      c[i] = static_cast<std::uint32_t>(rgba[4 * i]) << 24 |
             static_cast<std::uint32_t>(rgba[4 * i + 1]) << 16 |
             static_cast<std::uint32_t>(rgba[4 * i + 2]) << 8 | rgba[4 * i + 3];
    std::sort(c.begin(), c.end());
    return static_cast<std::size_t>(std::unique(c.begin(), c.end()) - c.begin());
  }
};

Picture read_png(const fs::path& p) {
  Picture pic;
  png_image image{};
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, p.c_str())) return pic;
  image.format = PNG_FORMAT_RGBA;
  std::vector<std::uint8_t> buf(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, buf.data(), 0, nullptr)) {
    png_image_free(&image);
    return pic;
  }
  pic.width = image.width;
  pic.height = image.height;
  pic.rgba = std::move(buf);
  return pic;
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* bin_dir = std::getenv("ISOPARAM_BIN_DIR");
    if (bin_dir == nullptr)
      GTEST_SKIP() << "ISOPARAM_BIN_DIR is not set (run the tests through ctest)";
    bin_ = fs::path(bin_dir) / "tools" / "isoparam";
    ASSERT_TRUE(fs::exists(bin_)) << bin_
                                  << " was not built (configure with ISOPARAM_BUILD_TOOLS=ON)";
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::path(ISOPARAM_TEST_TMP) / (std::string("cli_") + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }

  /// Runs `isoparam ARGS` in the test's folder; stdout and stderr are captured apart.
  Result run(const std::string& args) const {
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    const std::string cmd = "cd " + quote(dir_.string()) + " && " + quote(bin_.string()) + " " +
                            args + " >" + quote(out.string()) + " 2>" + quote(err.string());
    const int raw = std::system(cmd.c_str());
    Result r;
    r.status = (raw != -1 && WIFEXITED(raw)) ? WEXITSTATUS(raw) : -1;
    r.out = read_text(out);
    r.err = read_text(err);
    return r;
  }

  /// Bad usage: status 2, nothing on stdout, one line on stderr in the documented form.
  void expect_usage_error(const std::string& args, const std::string& mention) const {
    const Result r = run(args);
    EXPECT_EQ(r.status, 2) << args << "\nstderr: " << r.err;
    EXPECT_TRUE(r.out.empty()) << args << "\nstdout: " << r.out;
    EXPECT_EQ(r.err.rfind("isoparam: error: ", 0), 0u) << args << "\nstderr: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << "\nstderr: " << r.err;
    EXPECT_NE(r.err.find(mention), std::string::npos) << args << "\nstderr: " << r.err;
  }

  fs::path path(const std::string& name) const { return dir_ / name; }

  fs::path bin_, dir_;
};

// A small anisotropic uint16 volume with an off-centre blob and a non-zero origin, so world
// coordinates differ from indices on every axis.
Volume blob_volume() {
  Lattice lat;
  lat.dims = {17, 13, 11};
  lat.spacing = {0.5, 1.25, 2.0};
  lat.origin = {-3.0, 10.0, 100.5};
  std::vector<std::uint16_t> v(static_cast<std::size_t>(lat.points()));
  for (std::int64_t k = 0; k < lat.dims[2]; ++k)
    for (std::int64_t j = 0; j < lat.dims[1]; ++j)
      for (std::int64_t i = 0; i < lat.dims[0]; ++i) {
        const double x = static_cast<double>(i) - 7.3, y = static_cast<double>(j) - 6.1,
                     z = static_cast<double>(k) - 5.2;
        const double f =
            1000.0 * std::exp(-(x * x + y * y + z * z) / 18.0) + 7.0 * static_cast<double>(i % 3);
        v[static_cast<std::size_t>(lat.linear(i, j, k))] =
            static_cast<std::uint16_t>(std::lround(f));
      }
  return Volume(lat, std::move(v), "cli test blob");
}

std::size_t count_prefix(const std::string& text, const std::string& prefix) {
  std::size_t n = 0;
  std::istringstream s(text);
  std::string line;
  while (std::getline(s, line))
    if (line.rfind(prefix, 0) == 0) ++n;
  return n;
}

TEST_F(CliTest, HelpOnEveryCommandExitsZero) {
  for (const std::string args : {"--help", "info --help", "extract --help"}) {
    const Result r = run(args);
    EXPECT_EQ(r.status, 0) << args;
    EXPECT_TRUE(r.err.empty()) << args << ": " << r.err;
    EXPECT_NE(r.out.find("synthetic:example1"), std::string::npos) << args << ":\n" << r.out;
  }
  const Result root = run("--help");
  EXPECT_NE(root.out.find("info"), std::string::npos);
  EXPECT_NE(root.out.find("extract"), std::string::npos);
  EXPECT_NE(run("extract --help").out.find("--crop"), std::string::npos);
  EXPECT_NE(run("info --help").out.find("--iso"), std::string::npos);
  const Result v = run("--version");
  EXPECT_EQ(v.status, 0);
  EXPECT_EQ(v.out.rfind("isoparam ", 0), 0u) << v.out;
}

TEST_F(CliTest, InfoOnNrrdReportsHeaderRangeHistogramAndPercentiles) {
  const Volume vol = blob_volume();
  write_nrrd(vol, path("blob.nrrd").string());
  const Result r = run("info blob.nrrd --json");
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["type"], "uint16");
  EXPECT_EQ(j["dims"], json::array({17, 13, 11}));
  EXPECT_EQ(j["spacing"], json::array({0.5, 1.25, 2.0}));
  EXPECT_EQ(j["origin"], json::array({-3.0, 10.0, 100.5}));
  std::vector<std::uint16_t> sorted(vol.data<std::uint16_t>().begin(),
                                    vol.data<std::uint16_t>().end());
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(j["range"]["min"].get<double>(), sorted.front());
  EXPECT_EQ(j["range"]["max"].get<double>(), sorted.back());
  // Nearest rank: the ceil(p n)-th smallest value.
  const auto n = static_cast<double>(sorted.size());
  auto nearest_rank = [&](double p) {
    return static_cast<double>(sorted[static_cast<std::size_t>(std::ceil(p * n)) - 1]);
  };
  EXPECT_EQ(j["percentiles"]["p1"].get<double>(), nearest_rank(0.01));
  EXPECT_EQ(j["percentiles"]["p50"].get<double>(), nearest_rank(0.50));
  EXPECT_EQ(j["percentiles"]["p99"].get<double>(), nearest_rank(0.99));
  const auto counts = j["histogram"]["counts"].get<std::vector<std::uint64_t>>();
  ASSERT_EQ(counts.size(), 16u);
  std::uint64_t total = 0;
  for (auto c : counts) total += c;
  EXPECT_EQ(total, sorted.size());
  EXPECT_GT(counts.front(), 0u);  // the minimum lies in the first bin, the maximum in the last
  EXPECT_GT(counts.back(), 0u);
  EXPECT_FALSE(j.contains("surface"));

  // The text form says the same things.
  const Result t = run("info blob.nrrd");
  ASSERT_EQ(t.status, 0) << t.err;
  EXPECT_NE(t.out.find("17 x 13 x 11"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("uint16"), std::string::npos) << t.out;
  EXPECT_NE(t.out.find("p50"), std::string::npos) << t.out;
}

TEST_F(CliTest, InfoWithIsoMatchesLibraryTopology) {
  const Volume vol = blob_volume();
  write_nrrd(vol, path("blob.nrrd").string());
  const double iso = 300.0;
  const IsoSurface s = extract_isosurface(vol, iso);
  const Topology t = analyze_topology(s.mesh);
  ASSERT_GT(s.mesh.num_triangles(), 0u);
  const Result r = run("info blob.nrrd --iso 300 --json --threads 2");
  ASSERT_EQ(r.status, 0) << r.err;
  const json surf = json::parse(r.out)["surface"];
  EXPECT_EQ(surf["vertices"].get<std::size_t>(), s.mesh.num_vertices());
  EXPECT_EQ(surf["triangles"].get<std::size_t>(), s.mesh.num_triangles());
  EXPECT_EQ(surf["components"].get<std::size_t>(), t.components.size());
  EXPECT_EQ(surf["boundary_loops"].get<std::size_t>(), t.boundary_loops.size());
  EXPECT_EQ(surf["euler"].get<std::int64_t>(), t.euler);
  EXPECT_EQ(surf["threads"].get<int>(), 2);
  std::size_t inside = 0;
  for (auto v : vol.data<std::uint16_t>()) inside += v > iso ? 1 : 0;
  EXPECT_EQ(surf["inside_points"].get<std::size_t>(), inside);
}

TEST_F(CliTest, InfoOnSyntheticShapesGivesTheirTopology) {
  const Result sphere = run("info synthetic:sphere:24 --iso 0 --json");
  ASSERT_EQ(sphere.status, 0) << sphere.err;
  const json sj = json::parse(sphere.out);
  EXPECT_EQ(sj["dims"], json::array({24, 24, 24}));
  EXPECT_EQ(sj["type"], "float32");
  EXPECT_EQ(sj["default_iso"], 0.0);
  const json s = sj["surface"];
  EXPECT_EQ(s["euler"], 2);
  EXPECT_EQ(s["components"], 1);
  EXPECT_EQ(s["closed"], true);
  EXPECT_EQ(s["largest_components"][0]["genus"], 0);

  const Result torus = run("info synthetic:torus:40 --iso 0 --json");
  ASSERT_EQ(torus.status, 0) << torus.err;
  const json t = json::parse(torus.out)["surface"];
  EXPECT_EQ(t["euler"], 0);
  EXPECT_EQ(t["largest_components"][0]["genus"], 1);

  // The embedded default is a disk; text output names the counts.
  const Result ex = run("info synthetic:example1 --iso 0");
  ASSERT_EQ(ex.status, 0) << ex.err;
  EXPECT_NE(ex.out.find("boundary loops  1"), std::string::npos) << ex.out;
  EXPECT_NE(ex.out.find("euler           1"), std::string::npos) << ex.out;
  EXPECT_NE(ex.out.find("disk yes"), std::string::npos) << ex.out;
}

TEST_F(CliTest, ExtractObjHasTheLibraryVertexAndTriangleCounts) {
  const auto field = synthetic::sphere(24, 7.5);
  const IsoSurface s = extract_isosurface(*field, synthetic::sphere_iso);
  const Result r = run("extract synthetic:sphere:24:7.5 -o sphere.obj");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_TRUE(fs::exists(path("sphere.obj")));
  const std::string obj = read_text(path("sphere.obj"));
  EXPECT_EQ(count_prefix(obj, "v "), s.mesh.num_vertices());
  EXPECT_EQ(count_prefix(obj, "f "), s.mesh.num_triangles());
  EXPECT_NE(r.out.find(std::to_string(s.mesh.num_vertices()) + " vertices"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find(std::to_string(s.mesh.num_triangles()) + " triangles"), std::string::npos)
      << r.out;
}

TEST_F(CliTest, ExtractPlyCarriesWorldPositionsAndEdgeTags) {
  const Volume vol = blob_volume();
  write_nrrd(vol, path("blob.nrrd").string());
  const IsoSurface s = extract_isosurface(vol, 300.0);
  const Result r = run("extract blob.nrrd --iso 300 -o blob.ply");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string head = read_text(path("blob.ply")).substr(0, 400);
  EXPECT_EQ(head.rfind("ply\nformat binary_little_endian", 0), 0u) << head;
  const MeshWithUv m = read_mesh(path("blob.ply").string());
  ASSERT_EQ(m.mesh.num_vertices(), s.mesh.num_vertices());
  EXPECT_EQ(m.mesh.triangles, s.mesh.triangles);
  EXPECT_EQ(m.mesh.positions, s.mesh.positions);
  ASSERT_EQ(m.tags, s.tags);
  // World coordinates: on the two lattice planes of its edge, a vertex sits exactly at
  // origin + spacing * index; along the edge, strictly between its end points.
  const Lattice& lat = vol.lattice();
  for (std::size_t v = 0; v < m.tags.size(); ++v) {
    const VertexTag& tag = m.tags[v];
    if (!tag.on_edge()) continue;
    const Vec3 lo = lat.world(tag.i(), tag.j(), tag.k());
    for (int a = 0; a < 3; ++a) {
      const double p = m.mesh.positions[v][static_cast<std::size_t>(a)];
      const double l = lo[static_cast<std::size_t>(a)];
      if (a == tag.axis()) {
        EXPECT_GT(p, l);
        EXPECT_LT(p, l + lat.spacing[static_cast<std::size_t>(a)]);
      } else {
        EXPECT_EQ(p, l);
      }
    }
  }

  const Result ascii = run("extract blob.nrrd --iso 300 --ascii -o blob_ascii.ply");
  ASSERT_EQ(ascii.status, 0) << ascii.err;
  EXPECT_EQ(read_text(path("blob_ascii.ply")).rfind("ply\nformat ascii", 0), 0u);
  EXPECT_EQ(read_mesh(path("blob_ascii.ply").string()).mesh.positions, s.mesh.positions);
}

TEST_F(CliTest, ExtractWithoutInputWritesExample1) {
  const auto field = synthetic::example1();
  const IsoSurface s = extract_isosurface(*field, synthetic::example1_iso);
  const Result r = run("extract");
  ASSERT_EQ(r.status, 0) << r.err;
  ASSERT_TRUE(fs::exists(path("example1.ply")));
  EXPECT_NE(r.out.find("example1.ply"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(std::to_string(s.mesh.num_vertices()) + " vertices"), std::string::npos)
      << r.out;
  EXPECT_EQ(read_mesh(path("example1.ply").string()).mesh.num_vertices(), s.mesh.num_vertices());
}

TEST_F(CliTest, ExtractCropKeepsWorldCoordinatesAndMatchesTheLibrary) {
  const Volume vol = blob_volume();
  write_nrrd(vol, path("blob.nrrd").string());
  McOptions opt;
  opt.region = Box{{2, 3, 1}, {12, 10, 9}};
  const IsoSurface s = extract_isosurface(vol, 300.0, opt);
  const Result r = run("extract blob.nrrd --iso 300 --crop 2:12,3:10,1:9 --json -o crop.ply");
  ASSERT_EQ(r.status, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["vertices"].get<std::size_t>(), s.mesh.num_vertices());
  EXPECT_EQ(j["region"], "2:12,3:10,1:9");
  const MeshWithUv m = read_mesh(path("crop.ply").string());
  EXPECT_EQ(m.mesh.positions, s.mesh.positions);
  const Vec3 lo = vol.lattice().world(2, 3, 1), hi = vol.lattice().world(11, 9, 8);
  for (const Vec3& p : m.mesh.positions)
    for (std::size_t a = 0; a < 3; ++a) {
      EXPECT_GE(p[a], lo[a]);
      EXPECT_LE(p[a], hi[a]);
    }
}

TEST_F(CliTest, OutputIsIdenticalForOneAndTwoThreads) {
  ASSERT_EQ(run("extract synthetic:gyroid:40 --threads 1 -o g1.ply").status, 0);
  ASSERT_EQ(run("extract synthetic:gyroid:40 --threads 2 -o g2.ply").status, 0);
  const std::string a = read_text(path("g1.ply")), b = read_text(path("g2.ply"));
  EXPECT_GT(a.size(), 1000u);
  EXPECT_TRUE(a == b) << "binary PLY differs between 1 and 2 threads";
}

TEST_F(CliTest, BadUsageExitsTwoWithOneLine) {
  expect_usage_error("info missing.nrrd", "missing.nrrd");
  expect_usage_error("extract missing.nrrd --iso 1 -o a.ply", "missing.nrrd");
  expect_usage_error("extract synthetic:sphere:24 --iso abc -o a.ply", "--iso");
  expect_usage_error("extract synthetic:sphere:24 --iso nan -o a.ply", "--iso");
  expect_usage_error("extract synthetic:sphere:24 --crop 0:x -o a.ply", "--crop");
  expect_usage_error("extract synthetic:sphere:24 --crop 0:30,0:10,0:10 -o a.ply", "--crop");
  expect_usage_error("extract synthetic:sphere:24 --crop 3:4,0:10,0:10 -o a.ply", "--crop");
  expect_usage_error("extract synthetic:sphere:24 --bogus -o a.ply", "--bogus");
  expect_usage_error("extract synthetic:sphere:24 --threads 0 -o a.ply", "--threads");
  expect_usage_error("extract synthetic:sphere:24 -o a.stl", "a.stl");
  expect_usage_error("extract synthetic:sphere:24", "-o");
  expect_usage_error("extract synthetic:cube:8 -o a.ply", "cube");
  expect_usage_error("info synthetic:sphere:abc", "abc");
  expect_usage_error("frobnicate", "frobnicate");
  expect_usage_error("", "no command given");
}

TEST_F(CliTest, BadInputExitsTwoWithOneLine) {
  expect_usage_error("extract synthetic:sphere:4 -o a.ply", "sphere");  // too small for a sphere
  // A file input needs --iso; a file that is not a volume is bad input.
  write_nrrd(blob_volume(), path("blob.nrrd").string());
  expect_usage_error("extract blob.nrrd -o a.ply", "--iso");
  {
    std::ofstream f(path("junk.nrrd"), std::ios::binary);
    f << "this is not a NRRD file\n";
  }
  expect_usage_error("info junk.nrrd", "junk.nrrd");
  NrrdWriteOptions raw;
  raw.gzip = false;
  write_nrrd(blob_volume(), path("cut.nrrd").string(), raw);
  fs::resize_file(path("cut.nrrd"), fs::file_size(path("cut.nrrd")) - 100);
  expect_usage_error("extract cut.nrrd --iso 300 -o cut.ply", "cut.nrrd");  // truncated data
  EXPECT_FALSE(fs::exists(path("cut.ply")));
  EXPECT_FALSE(fs::exists(path("a.ply")));
}

TEST_F(CliTest, UnwritableOutputExitsOne) {
  const Result r = run("extract synthetic:sphere:24 -o no_such_dir/a.ply");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(r.err.rfind("isoparam: error: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("no_such_dir/a.ply"), std::string::npos) << r.err;
}

TEST_F(CliTest, RawInputNeedsItsSpec) {
  const Volume vol = blob_volume();
  {
    std::ofstream f(path("blob.raw"), std::ios::binary);
    const auto d = vol.data<std::uint16_t>();
    f.write(reinterpret_cast<const char*>(d.data()), static_cast<std::streamsize>(d.size_bytes()));
  }
  const Result r = run("info blob.raw --raw 17x13x11:uint16 --json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["range"]["max"].get<double>(), vol.range()->max);
  expect_usage_error("info blob.raw --raw 17x13x12:uint16", "blob.raw");  // size mismatch
  expect_usage_error("info synthetic:sphere:24 --raw 17x13x11:uint16", "--raw");
}

}  // namespace
}  // namespace isoparam

namespace isoparam {
namespace {

// `flatten` with no input: Example 1 to example1.obj with one vt per v in the unit disk, the
// report's contract keys, --resample's grid and distances, and the exit status for non-disks.
TEST_F(CliTest, FlattenWithoutInputWritesExample1WithUvReportAndGrid) {
  const Result r = run("flatten --report r.json" +
                       std::string(ISOPARAM_WITH_VIZ ? " --svg d.svg" : "") + " --resample 30x30");
  ASSERT_EQ(r.status, 0) << r.err;
  const MeshWithUv m = read_mesh(path("example1.obj").string());
  ASSERT_GT(m.mesh.num_vertices(), 1000u);
  ASSERT_EQ(m.uv.size(), m.mesh.num_vertices());
  for (const auto& uv : m.uv) ASSERT_LE(uv[0] * uv[0] + uv[1] * uv[1], 1.0 + 1e-12);
  const auto j = nlohmann::json::parse(read_text(path("r.json")));
  for (const char* k : {"mesh", "topology", "solve", "quality", "timings", "resample"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["quality"]["flipped"], 0);
  EXPECT_TRUE(j["solve"]["converged"].get<bool>());
  EXPECT_EQ(j["mesh"]["vertices"].get<std::size_t>(), m.mesh.num_vertices());
  EXPECT_GT(j["resample"]["hausdorff"].get<double>(), 0.0);
  EXPECT_LT(j["resample"]["rms"].get<double>(), j["resample"]["hausdorff"].get<double>());
  EXPECT_TRUE(fs::exists(path("example1_grid.obj")));
  EXPECT_EQ(fs::exists(path("d.svg")), ISOPARAM_WITH_VIZ != 0);
  expect_usage_error("flatten synthetic:sphere:32 -o s.obj", "not a disk");
  // The library's message names FlattenOptions::crop; the CLI says its flag instead.
  expect_usage_error("flatten synthetic:sphere:32 -o s.obj", "--crop x0:x1,y0:y1,z0:z1");
  EXPECT_EQ(run("flatten synthetic:sphere:32 -o s.obj").err.find("Options::"), std::string::npos);
  expect_usage_error("flatten --resample 3 -o e.obj", "NxM");
}

TEST_F(CliTest, FlattenMemoryBudget) {
  // Over the budget: exit 1, one line naming the flag (the library names
  // FlattenOptions::max_bytes), and no output file.
  const Result r = run("flatten synthetic:example1:64 --max-bytes 1M -o e.obj");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("--max-bytes"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("MiB"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("FlattenOptions::"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(path("e.obj")));
  // Within it: the same output as without.
  ASSERT_EQ(run("flatten synthetic:example1:32 --max-bytes 2G -o a.obj").status, 0);
  ASSERT_EQ(run("flatten synthetic:example1:32 -o b.obj").status, 0);
  EXPECT_EQ(read_text(path("a.obj")), read_text(path("b.obj")));
  expect_usage_error("flatten --max-bytes 12Q -o e.obj", "--max-bytes");
  expect_usage_error("flatten --max-memory 0 -o e.obj", "--max-bytes");
}

// The multigrid solver's options from the command line. The default is the paper's line
// sweeps with W-cycles and no pre-smoothing on the finest level: spelling that out gives
// the same bits; Gauss-Seidel (with V-cycles and one pre-step unless told otherwise)
// reaches the same uv within the tolerance in no fewer iterations; bad values are errors
// that name the option.
TEST_F(CliTest, FlattenMultigridSmootherAndCycle) {
  const Result a = run("flatten synthetic:example1:48 --solver multigrid --report a.json -o a.obj");
  ASSERT_EQ(a.status, 0) << a.err;
  const Result b =
      run("flatten synthetic:example1:48 --solver multigrid --multigrid-smoother gauss-seidel "
          "--report b.json -o b.obj");
  ASSERT_EQ(b.status, 0) << b.err;
  const Result c =
      run("flatten synthetic:example1:48 --solver multigrid --multigrid-smoother line-sweep "
          "--multigrid-cycle w --multigrid-fine-pre 0 --report c.json -o c.obj");
  ASSERT_EQ(c.status, 0) << c.err;
  // Gauss-Seidel without finest-level pre-smoothing when asked for: the smoother's defaults
  // yield to the options.
  const Result d =
      run("flatten synthetic:example1:48 --solver multigrid --multigrid-smoother gauss-seidel "
          "--multigrid-fine-pre 0 --report d.json -o d.obj");
  ASSERT_EQ(d.status, 0) << d.err;
  // GCR around the same cycle instead of the default BiCGSTAB: the same solution, another
  // iteration history.
  const Result k =
      run("flatten synthetic:example1:48 --solver multigrid --multigrid-krylov gcr "
          "--report k.json -o k.obj");
  ASSERT_EQ(k.status, 0) << k.err;
  const auto jk = nlohmann::json::parse(read_text(path("k.json")));
  EXPECT_TRUE(jk["solve"]["converged"].get<bool>());
  const auto ja = nlohmann::json::parse(read_text(path("a.json")));
  EXPECT_NE(jk["solve"]["iterations"], ja["solve"]["iterations"]);
  const auto jb = nlohmann::json::parse(read_text(path("b.json")));
  const auto jc = nlohmann::json::parse(read_text(path("c.json")));
  const auto jd = nlohmann::json::parse(read_text(path("d.json")));
  for (const auto* j : {&ja, &jb, &jc, &jd}) {
    EXPECT_EQ((*j)["solve"]["solver"], "multigrid");
    EXPECT_TRUE((*j)["solve"]["converged"].get<bool>());
  }
  EXPECT_LE(ja["solve"]["iterations"].get<int>(), jb["solve"]["iterations"].get<int>());
  EXPECT_EQ(jc["solve"]["iterations"], ja["solve"]["iterations"]);
  EXPECT_EQ(jc["solve"]["relative_residual"], ja["solve"]["relative_residual"]);
  EXPECT_NE(jd["solve"]["relative_residual"], jb["solve"]["relative_residual"]);
  const MeshWithUv ma = read_mesh(path("a.obj").string());
  // The largest uv difference from a's result (infinite when the vertex counts differ).
  auto diff_from_a = [&](const char* obj) {
    const MeshWithUv m = read_mesh(path(obj).string());
    if (m.uv.size() != ma.uv.size()) return std::numeric_limits<double>::infinity();
    double diff = 0.0;
    for (std::size_t i = 0; i < ma.uv.size(); ++i)
      diff =
          std::max({diff, std::abs(ma.uv[i][0] - m.uv[i][0]), std::abs(ma.uv[i][1] - m.uv[i][1])});
    return diff;
  };
  EXPECT_LT(diff_from_a("b.obj"), 1e-6);
  EXPECT_EQ(diff_from_a("c.obj"), 0.0);
  EXPECT_LT(diff_from_a("d.obj"), 1e-6);
  EXPECT_LT(diff_from_a("k.obj"), 1e-6);
  expect_usage_error("flatten --solver multigrid --multigrid-cycle x -o e.obj",
                     "--multigrid-cycle");
  expect_usage_error("flatten --solver multigrid --multigrid-krylov cg -o e.obj",
                     "--multigrid-krylov");
  expect_usage_error("flatten --solver multigrid --multigrid-fine-pre 17 -o e.obj",
                     "--multigrid-fine-pre");
}

#if ISOPARAM_WITH_VIZ
// `--png` draws the parameter domain: a picture with the disk's lines on a background, the
// same run's OBJ unchanged by asking for it; a path of another kind is bad usage.
TEST_F(CliTest, FlattenPngDrawsTheParameterDomain) {
  const Result plain = run("flatten -o plain.obj");
  ASSERT_EQ(plain.status, 0) << plain.err;
  const Result r = run("flatten -o e.obj --png d.png");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read_text(path("e.obj")), read_text(path("plain.obj")));
  const Picture pic = read_png(path("d.png"));
  ASSERT_GE(pic.width, 64u) << "not a PNG";
  ASSERT_GE(pic.height, 64u);
  // The unit disk fills the middle; the corners are background; the triangulation and the
  // three families of network lines make several colours.
  EXPECT_NE(pic.at(pic.width / 2, pic.height / 2), pic.at(0, 0));
  EXPECT_EQ(pic.at(0, 0), pic.at(pic.width - 1, pic.height - 1));
  EXPECT_GE(pic.colours(), 4u);
  expect_usage_error("flatten -o e.obj --png d.jpg", "--png");
  expect_usage_error("flatten synthetic:sphere:24 --disks auto -o s.obj --png s.png", "--picture");
}
#endif

// `resample` on a flattened Example 1: grid point (r, c) is vertex r * M + c with its (u, v)
// on the regular grid of the uv bounding box, the same grid as the library's resample(); the
// report counts inside and outside points and gives the distance to the input; the pictures
// and the geometry image are written (the pictures where they are built: ISOPARAM_BUILD_VIZ).
TEST_F(CliTest, ResampleWritesTheGridItsReportAndPictures) {
  ASSERT_EQ(run("flatten -o e.obj").status, 0);
  const std::string pictures =
      ISOPARAM_WITH_VIZ ? " --render s.png --render-grid gs.png --domain-picture dp.png" : "";
  const Result r = run("resample e.obj --grid 20x30 -o g.obj --report g.json" + pictures +
                       " --image gi.tiff --preview gi.png --points p.txt");
  ASSERT_EQ(r.status, 0) << r.err;
  const MeshWithUv in = read_mesh(path("e.obj").string());
  const MeshWithUv g = read_mesh(path("g.obj").string());
  ASSERT_EQ(g.mesh.num_vertices(), 20u * 30u);
  ASSERT_EQ(g.uv.size(), g.mesh.num_vertices());
  ResampleOptions ro;
  ro.rows = 20;
  ro.cols = 30;
  const ResampledGrid lib = resample(in.mesh, in.uv, ro);
  const UvBox& box = lib.box;
  for (std::uint32_t row = 0; row < 20; ++row)
    for (std::uint32_t col = 0; col < 30; ++col) {
      const Vec2 uv = g.uv[row * 30 + col];
      EXPECT_NEAR(uv[0], box.u0 + col * (box.u1 - box.u0) / 29.0, 1e-12);
      EXPECT_NEAR(uv[1], box.v0 + row * (box.v1 - box.v0) / 19.0, 1e-12);
    }
  const auto j = nlohmann::json::parse(read_text(path("g.json")));
  EXPECT_EQ(j["grid"]["rows"], 20);
  EXPECT_EQ(j["grid"]["cols"], 30);
  EXPECT_EQ(j["inside"].get<std::uint64_t>(), lib.inside_count);
  EXPECT_EQ(j["outside"].get<std::uint64_t>(), lib.outside_count);
  EXPECT_EQ(lib.inside_count + lib.outside_count, 600u);
  EXPECT_GT(lib.outside_count, 0u);  // the unit disk leaves its bounding box's corners
  EXPECT_GT(j["hausdorff"].get<double>(), 0.0);
  EXPECT_LE(j["rms"].get<double>(), j["hausdorff"].get<double>());
  for (const char* k : {"grid", "image", "preview", "points"})
    EXPECT_TRUE(j["outputs"].contains(k)) << k;
  for (const char* k : {"render", "render_grid", "domain_picture"})
    EXPECT_EQ(j["outputs"].contains(k), ISOPARAM_WITH_VIZ != 0) << k;
  std::vector<std::string> pngs{"gi.png"};
  if (ISOPARAM_WITH_VIZ) pngs.insert(pngs.end(), {"s.png", "gs.png", "dp.png"});
  for (const std::string& png : pngs) {
    const Picture pic = read_png(path(png));
    EXPECT_GE(pic.width, 16u) << png;
    EXPECT_GE(pic.colours(), 3u) << png;
  }
  const Picture preview = read_png(path("gi.png"));
  EXPECT_EQ(preview.width, 30u);
  EXPECT_EQ(preview.height, 20u);
  EXPECT_TRUE(fs::file_size(path("gi.tiff")) > 20u * 30u * 12u);
  expect_usage_error("resample e.obj --grid 1x5 -o g.obj", "NxM");
  expect_usage_error("resample missing.obj -o g.obj", "does not exist");
  ASSERT_EQ(run("extract -o plain.obj").status, 0);
  expect_usage_error("resample plain.obj -o g.obj", "texture coordinate");
}

// `--disks auto` on a closed sphere: cut at its middle plane into two disks, both
// parameterized and packed into one OBJ with a vt per v inside the unit square; the report
// lists the charts and the cut; `--picture` draws the packed domain (where the pictures are
// built).
TEST_F(CliTest, FlattenDisksAutoCutsASphereIntoTwoCharts) {
  const Result r = run("flatten synthetic:sphere:24 --disks auto -o c.obj --report c.json" +
                       std::string(ISOPARAM_WITH_VIZ ? " --picture c.png" : ""));
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(read_text(path("c.json")));
  ASSERT_EQ(j["charts"].size(), 2u);
  std::uint64_t vertices = 0;
  for (const auto& c : j["charts"]) {
    EXPECT_EQ(c["boundary_loops"], 1);
    EXPECT_EQ(c["euler"], 1);
    EXPECT_TRUE(c["solve"]["converged"].get<bool>());
    EXPECT_EQ(c["quality"]["flipped"], 0);
    EXPECT_EQ(c["quality"]["degenerate_uv"], 0);
    EXPECT_DOUBLE_EQ(c["boundary_share"].get<double>(),
                     c["boundary_vertices"].get<double>() / c["vertices"].get<double>());
    EXPECT_EQ(c["splits"], 0);
    vertices += c["vertices"].get<std::uint64_t>();
  }
  EXPECT_EQ(j["totals"]["charts"], 2);
  EXPECT_EQ(j["totals"]["degenerate_uv"], 0);
  EXPECT_EQ(j["totals"]["unconverged"], 0);
  EXPECT_GT(j["totals"]["max_boundary_share"].get<double>(), 0.0);
  bool cut = false;
  for (const auto& s : j["steps"]) cut |= s["action"] == "auto_cut";
  EXPECT_TRUE(cut);
  const MeshWithUv m = read_mesh(path("c.obj").string());
  EXPECT_EQ(m.mesh.num_vertices(), vertices);
  ASSERT_EQ(m.uv.size(), m.mesh.num_vertices());
  for (const Vec2& uv : m.uv) {
    EXPECT_GE(uv[0], 0.0);
    EXPECT_LE(uv[0], 1.0);
    EXPECT_GE(uv[1], 0.0);
    EXPECT_LE(uv[1], 1.0);
  }
#if ISOPARAM_WITH_VIZ
  const Picture pic = read_png(path("c.png"));
  ASSERT_GE(pic.width, 64u) << "not a PNG";
  EXPECT_GE(pic.colours(), 3u);
  // The same chain as SVG.
  ASSERT_EQ(run("flatten synthetic:sphere:24 --disks auto -o c2.obj --picture c.svg").status, 0);
  const std::string svg = read_text(path("c.svg"));
  EXPECT_NE(svg.find("<svg"), std::string::npos);
  EXPECT_EQ(read_text(path("c2.obj")), read_text(path("c.obj")));
#endif
  expect_usage_error("flatten synthetic:sphere:24 --disks manual -o c.obj", "--disks");
  expect_usage_error("flatten synthetic:sphere:24 --disks auto -o c.obj --chart-vertices 10",
                     "--chart-vertices");
}

// A chart whose solve stops short of its tolerance fails the run (exit 1), as a single disk's
// does, after writing the mesh and the report: the summary names the charts and the report
// counts them. (Before, --disks exited 0 with those charts' uv in the file.)
TEST_F(CliTest, FlattenDisksExitsOneWhenAChartDidNotConverge) {
  const std::string args =
      "flatten synthetic:sphere:48 --disks auto --solver multigrid -o u.obj --report u.json";
  const Result r = run(args + " --max-iterations 1");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.out.find("2 of 2 charts did not reach the tolerance"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(read_text(path("u.json")));
  EXPECT_EQ(j["totals"]["unconverged"], 2);
  for (const auto& c : j["charts"]) EXPECT_FALSE(c["solve"]["converged"].get<bool>());
  EXPECT_EQ(read_mesh(path("u.obj").string()).mesh.num_vertices(),
            j["totals"]["vertices"].get<std::size_t>());
  // The same run with the default caps converges and exits 0.
  const Result ok = run(args);
  EXPECT_EQ(ok.status, 0) << ok.err;
  EXPECT_EQ(nlohmann::json::parse(read_text(path("u.json")))["totals"]["unconverged"], 0);
}

// --close-handles: a torus with a narrow hole has its handle closed in the volume before
// extraction (the chain then cuts a sphere in two); the report says what changed; it does
// not go with --close-tunnels.
TEST_F(CliTest, FlattenDisksClosesAHandleInTheVolume) {
  const Result r =
      run("flatten synthetic:torus:32:7:4.5 --disks auto --close-handles --handles-radius 3 "
          "--handles-budget 0.2 --handles-max-set 0 -o t.obj --report t.json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(read_text(path("t.json")));
  ASSERT_FALSE(j["steps"].empty());
  const auto& s = j["steps"][0];
  EXPECT_EQ(s["action"], "close_handles");
  EXPECT_EQ(s["handles_closed"], 1);
  EXPECT_GT(s["filled_voxels"].get<double>(), 0.0);
  EXPECT_EQ(s["carved_voxels"], 0);
  EXPECT_EQ(s["changed_voxels"], s["filled_voxels"]);
  EXPECT_EQ(j["topology"]["largest_components"][0]["genus"], 0);
  EXPECT_EQ(j["charts"].size(), 2u);
  EXPECT_GE(j["timings"]["close_handles"].get<double>(), 0.0);
  expect_usage_error(
      "flatten synthetic:torus:32 --disks auto --close-handles --close-tunnels -o t.obj",
      "--close-handles");
}

}  // namespace
}  // namespace isoparam

namespace isoparam {
namespace {

#if ISOPARAM_WITH_VIZ
// The domain picture options: --svg, --png and --pdf draw the same picture in three files
// (the SVG's viewBox and the PNG's size are the default 1024 pixels; the PDF is one page);
// --picture draws the packed charts of --disks auto by its extension; a picture path with
// the wrong extension is a usage error before anything runs.
TEST_F(CliTest, FlattenDrawsTheDomainAsSvgPngAndPdf) {
  const Result r = run("flatten -o e.obj --svg d.svg --png d.png --pdf d.pdf");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string svg = read_text(path("d.svg"));
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_NE(svg.find("viewBox=\"0 0 1024 1024\""), std::string::npos);
  std::size_t paths = 0;  // the triangulation, then a path per network line
  for (std::size_t p = svg.find("<path "); p != std::string::npos; p = svg.find("<path ", p + 1))
    ++paths;
  EXPECT_GT(paths, 30u);
  const std::string png = read_text(path("d.png"));
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  // IHDR: width and height, big-endian, at bytes 16 and 20.
  auto be32 = [&](std::size_t o) {
    return (std::uint32_t{static_cast<unsigned char>(png[o])} << 24) |
           (std::uint32_t{static_cast<unsigned char>(png[o + 1])} << 16) |
           (std::uint32_t{static_cast<unsigned char>(png[o + 2])} << 8) |
           std::uint32_t{static_cast<unsigned char>(png[o + 3])};
  };
  EXPECT_EQ(be32(16), 1024u);
  EXPECT_EQ(be32(20), 1024u);
  const std::string pdf = read_text(path("d.pdf"));
  EXPECT_EQ(pdf.rfind("%PDF-", 0), 0u);
  EXPECT_NE(pdf.find("/MediaBox [ 0 0 1024 1024 ]"), std::string::npos);
  EXPECT_NE(r.out.find("d.pdf"), std::string::npos);
  expect_usage_error("flatten -o e.obj --pdf d.png", "--pdf");

  const Result c = run("flatten synthetic:sphere:24 --disks auto -o c.obj --picture c.pdf");
  ASSERT_EQ(c.status, 0) << c.err;
  EXPECT_EQ(read_text(path("c.pdf")).rfind("%PDF-", 0), 0u);
  expect_usage_error("flatten synthetic:sphere:24 --disks auto -o c.obj --pdf c.pdf", "--picture");
}
#else
// Built without the pictures (ISOPARAM_BUILD_VIZ=OFF): every picture option is refused with
// exit status 3 and one line naming the option and the build setting, before anything is
// read or written (not even the mesh of -o).
TEST_F(CliTest, PictureOptionsSayThePicturesWereNotBuilt) {
  ASSERT_EQ(run("flatten -o e.obj").status, 0);
  const std::pair<std::string, std::string> runs[] = {
      {"flatten -o x.obj --svg d.svg", "--svg"},
      {"flatten -o x.obj --png d.png", "--png"},
      {"flatten -o x.obj --pdf d.pdf", "--pdf"},
      {"flatten synthetic:sphere:24 --disks auto -o x.obj --picture c.png", "--picture"},
      {"resample e.obj -o x.obj --render s.png", "--render"},
      {"resample e.obj -o x.obj --render-grid gs.png", "--render-grid"},
      {"resample e.obj -o x.obj --domain-picture dp.png", "--domain-picture"}};
  for (const auto& [args, flag] : runs) {
    const Result r = run(args);
    EXPECT_EQ(r.status, 3) << args << "\nstderr: " << r.err;
    EXPECT_TRUE(r.out.empty()) << args << "\nstdout: " << r.out;
    EXPECT_EQ(r.err.rfind("isoparam: error: ", 0), 0u) << args << "\nstderr: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args;
    EXPECT_NE(r.err.find(flag + " "), std::string::npos) << flag << "\nstderr: " << r.err;
    EXPECT_NE(r.err.find("-DISOPARAM_BUILD_VIZ=ON"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(path("x.obj"))) << args;
  }
}
#endif

}  // namespace
}  // namespace isoparam
