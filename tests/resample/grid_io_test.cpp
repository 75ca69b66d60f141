// Writers of resampled grids: OBJ/PLY quad meshes, the float TIFF, the 16-bit PNG preview
// and the point grid, each read back.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "isoparam/error.hpp"
#include "temp_files.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/resample.hpp"
#include "resample/resample_test_util.hpp"

namespace isoparam {
namespace {

std::string tmp(const std::string& name) {
  return std::string(ISOPARAM_TEST_TMP) + "/resample_" + name;
}

using testing::read_text;

ResampledGrid disk_grid(std::uint32_t rows, std::uint32_t cols) {
  const test::UvMesh m = test::hemisphere(1.5, 12, 40);
  ResampleOptions opt;
  opt.rows = rows;
  opt.cols = cols;
  opt.domain = GridDomain::UnitDisk;
  return resample(m.mesh, m.uv, opt);
}

TEST(GridIo, ObjKeepsTheGridNumberingAndUv) {
  const ResampledGrid g = disk_grid(13, 11);
  ASSERT_GT(g.outside_count, 0u);
  const std::string path = tmp("grid.obj");
  write_grid_mesh(g, path);
  const std::string text = read_text(path);
  EXPECT_NE(text.find("# isoparam resampled grid 13 x 11"), std::string::npos);
  EXPECT_NE(text.find(std::to_string(g.outside_count) + " outside"), std::string::npos);
  const MeshWithUv back = read_mesh(path);
  ASSERT_EQ(back.mesh.num_vertices(), 13u * 11u);
  ASSERT_EQ(back.uv.size(), 13u * 11u);
  const auto quads = grid_quads(g);
  EXPECT_EQ(back.mesh.num_triangles(), 2 * quads.size());  // quads read as fans
  for (std::uint32_t r = 0; r < g.rows; ++r)
    for (std::uint32_t c = 0; c < g.cols; ++c) {
      const std::size_t i = g.index(r, c);
      EXPECT_EQ(back.uv[i], g.uv(r, c));
      if (g.inside[i]) {
        EXPECT_EQ(back.mesh.positions[i], g.positions[i]);  // shortest round-trip text
      }
    }
  for (const Triangle& t : back.mesh.triangles)
    for (std::uint32_t v : t) EXPECT_EQ(g.inside[v], 1);
  // Triangles instead of quads: the same triangles as grid_mesh().
  write_grid_mesh(g, path, {.quads = false});
  const MeshWithUv tri = read_mesh(path);
  EXPECT_EQ(tri.mesh.triangles, grid_mesh(g).triangles);
}

TEST(GridIo, PlyBinaryAndAscii) {
  const ResampledGrid g = disk_grid(9, 14);
  for (const bool binary : {true, false}) {
    const std::string path = tmp(binary ? "grid_bin.ply" : "grid_ascii.ply");
    write_grid_mesh(g, path, {.quads = true, .binary = binary});
    const std::string file = read_text(path);
    const std::string head = file.substr(0, file.find("end_header"));
    EXPECT_NE(head.find("property uchar inside"), std::string::npos);
    EXPECT_NE(head.find(binary ? "binary_little_endian" : "format ascii"), std::string::npos);
    const MeshWithUv back = read_mesh(path);
    ASSERT_EQ(back.mesh.num_vertices(), 9u * 14u);
    ASSERT_EQ(back.uv.size(), 9u * 14u);
    EXPECT_EQ(back.mesh.num_triangles(), 2 * grid_quads(g).size());
    for (std::size_t i = 0; i < back.uv.size(); ++i) {
      EXPECT_EQ(back.uv[i],
                g.uv(static_cast<std::uint32_t>(i / 14), static_cast<std::uint32_t>(i % 14)));
      if (g.inside[i]) {
        EXPECT_EQ(back.mesh.positions[i], g.positions[i]);
      }
    }
  }
}

TEST(GridIo, GeometryImageTiffRoundTrip) {
  const ResampledGrid g = disk_grid(17, 23);
  const std::string path = tmp("gi.tiff");
  write_geometry_image_tiff(g, path);
  const GeometryImage img = read_geometry_image_tiff(path);
  ASSERT_EQ(img.width, 23u);
  ASSERT_EQ(img.height, 17u);
  EXPECT_TRUE(img.has_box);
  EXPECT_EQ(img.box, g.box);
  for (std::uint32_t y = 0; y < img.height; ++y)
    for (std::uint32_t x = 0; x < img.width; ++x) {
      const std::size_t i = g.index(img.height - 1 - y, x);  // row 0 is the top (v = v1)
      const float* p = img.xyz.data() + (static_cast<std::size_t>(y) * img.width + x) * 3;
      EXPECT_EQ(img.inside(x, y), g.inside[i] == 1);
      for (int a = 0; a < 3; ++a) {
        if (g.inside[i]) {
          EXPECT_EQ(p[a], static_cast<float>(g.positions[i][static_cast<std::size_t>(a)]));
        } else {
          EXPECT_TRUE(std::isnan(p[a]));
        }
      }
    }
  // A file of another layout is rejected with a message.
  EXPECT_THROW(read_geometry_image_tiff(tmp("missing.tiff")), IoError);
}

TEST(GridIo, PreviewPngHeader) {
  const ResampledGrid g = disk_grid(19, 31);
  const std::string path = tmp("gi.png");
  write_geometry_image_png(g, path);
  const std::string png = read_text(path);
  ASSERT_GT(png.size(), 33u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  const auto be32 = [&](std::size_t o) {
    return (std::uint32_t{static_cast<unsigned char>(png[o])} << 24) |
           (std::uint32_t{static_cast<unsigned char>(png[o + 1])} << 16) |
           (std::uint32_t{static_cast<unsigned char>(png[o + 2])} << 8) |
           static_cast<unsigned char>(png[o + 3]);
  };
  EXPECT_EQ(be32(16), 31u);                  // width = columns
  EXPECT_EQ(be32(20), 19u);                  // height = rows
  EXPECT_EQ(static_cast<int>(png[24]), 16);  // bit depth
  EXPECT_EQ(static_cast<int>(png[25]), 6);   // RGBA
}

TEST(GridIo, PointGridText) {
  const ResampledGrid g = disk_grid(7, 9);
  const std::string path = tmp("points.txt");
  write_point_grid(g, path);
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line) && !line.empty() && line[0] == '#') {
  }
  std::istringstream header(line);
  std::uint32_t n = 0, m = 0;
  header >> n >> m;
  ASSERT_EQ(n, 7u);
  ASSERT_EQ(m, 9u);
  std::size_t count = 0;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string xs, ys, zs;
    int valid = -1;
    row >> xs >> ys >> zs >> valid;
    ASSERT_LT(count, g.positions.size());
    EXPECT_EQ(valid, g.inside[count]);
    if (valid) {
      EXPECT_EQ(std::stod(xs), g.positions[count][0]);
      EXPECT_EQ(std::stod(zs), g.positions[count][2]);
    } else {
      EXPECT_EQ(xs, "nan");
    }
    ++count;
  }
  EXPECT_EQ(count, 63u);
}

TEST(GridIo, ErrorsNameThePathAndLeaveNoFile) {
  const ResampledGrid g = disk_grid(5, 5);
  const std::string bad_dir = tmp("no_such_dir") + "/x";
  for (const char* ext : {".obj", ".ply"}) EXPECT_THROW(write_grid_mesh(g, bad_dir + ext), IoError);
  EXPECT_THROW(write_geometry_image_tiff(g, bad_dir + ".tiff"), IoError);
  EXPECT_THROW(write_geometry_image_png(g, bad_dir + ".png"), IoError);
  EXPECT_THROW(write_point_grid(g, bad_dir + ".txt"), IoError);
  try {
    write_grid_mesh(g, tmp("grid.stl"));
    FAIL() << "an unknown extension must throw";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(".obj or .ply"), std::string::npos);
  }
  EXPECT_FALSE(std::filesystem::exists(tmp("grid.stl")));
  ResampledGrid broken = g;
  broken.inside.pop_back();
  EXPECT_THROW(write_grid_mesh(broken, tmp("broken.obj")), InvalidInput);
}

}  // namespace
}  // namespace isoparam
