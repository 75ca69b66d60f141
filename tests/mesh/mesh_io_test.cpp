#include "isoparam/mesh_io.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <tbb/task_arena.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "isoparam/error.hpp"
#include "temp_files.hpp"

namespace isoparam {
namespace {

namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) {
  fs::create_directories(ISOPARAM_TEST_TMP);
  return (fs::path(ISOPARAM_TEST_TMP) / ("mesh_io_" + name)).string();
}

using testing::read_text;

void spit(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

// Doubles that stress round trips: subnormals, extremes, negative zero, thirds.
TriMesh tricky_mesh() {
  TriMesh m;
  m.positions = {
      {0.1, -0.0, 1.0 / 3.0},
      {std::numeric_limits<double>::denorm_min(), 1e300, -2.5e-308},
      {std::numeric_limits<double>::max(), -std::numeric_limits<double>::min(), 123456789.125},
      {std::nextafter(1.0, 2.0), 5e-324, -7.0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

std::vector<Vec2> tricky_uv() {
  return {{0.0, 1.0},
          {1.0 / 7.0, std::nextafter(0.5, 0.0)},
          {1e-300, 0.999999999999},
          {-0.0, 2.0 / 3.0}};
}

MeshArray<VertexTag> tags4() {
  // The ends of the range a tag holds (0 and kMaxTagIndex on each axis) and every kind.
  return {{1, 2, 3, VertexKind::XEdge},
          {0, 5, kMaxTagIndex, VertexKind::YEdge},
          {7, kMaxTagIndex, 0, VertexKind::ZEdge},
          {kMaxTagIndex, 11, 12, VertexKind::Cell}};
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same(const TriMesh& a, const TriMesh& b) {
  ASSERT_EQ(a.positions.size(), b.positions.size());
  for (std::size_t v = 0; v < a.positions.size(); ++v)
    for (int c = 0; c < 3; ++c)
      EXPECT_TRUE(same_bits(a.positions[v][c], b.positions[v][c]))
          << "vertex " << v << " coord " << c << ": " << a.positions[v][c] << " vs "
          << b.positions[v][c];
  EXPECT_EQ(a.triangles, b.triangles);
}

void expect_same_uv(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t v = 0; v < a.size(); ++v)
    for (int c = 0; c < 2; ++c) EXPECT_TRUE(same_bits(a[v][c], b[v][c])) << "uv " << v << "," << c;
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "(no InvalidInput)";
}

TEST(MeshIo, FormatDoubleIsShortestRoundTrip) {
  EXPECT_EQ(format_double(0.1), "0.1");
  EXPECT_EQ(format_double(1.0), "1");
  EXPECT_EQ(format_double(-0.0), "-0");
  EXPECT_EQ(format_double(1e300), "1e+300");
  EXPECT_EQ(format_double(1.0 / 3.0), "0.3333333333333333");
  for (const double x : {5e-324, 1.7976931348623157e308, 0.30000000000000004, -123.456}) {
    const std::string s = format_double(x);
    EXPECT_TRUE(same_bits(std::strtod(s.c_str(), nullptr), x)) << s;
  }
}

TEST(MeshIo, ObjRoundTripIsBitExact) {
  const TriMesh m = tricky_mesh();
  const auto uv = tricky_uv();
  const std::string p = tmp_path("rt.obj");
  MeshWriteOptions o;
  o.uv = uv;
  write_mesh(m, p, o);
  const std::string text = read_text(p);
  EXPECT_NE(text.find("\nv 0.1 -0 0.3333333333333333\n"), std::string::npos) << text;
  EXPECT_NE(text.find("\nf 1/1 2/2 3/3\n"), std::string::npos) << text;
  const MeshWithUv r = read_mesh(p);
  expect_same(m, r.mesh);
  expect_same_uv(uv, r.uv);
  EXPECT_TRUE(r.tags.empty());

  write_obj(m, p);  // without uv
  EXPECT_NE(read_text(p).find("\nf 1 2 3\n"), std::string::npos);
  const MeshWithUv r2 = read_mesh(p);
  expect_same(m, r2.mesh);
  EXPECT_TRUE(r2.uv.empty());
}

TEST(MeshIo, PlyBinaryRoundTripIsBitExactWithTags) {
  const TriMesh m = tricky_mesh();
  const auto uv = tricky_uv();
  const auto tags = tags4();
  const std::string p = tmp_path("rt.ply");
  MeshWriteOptions o;
  o.uv = uv;
  o.tags = tags;
  write_mesh(m, p, o);
  const std::string text = read_text(p);
  const std::string header = text.substr(0, text.find("end_header\n") + 11);
  EXPECT_EQ(header,
            "ply\nformat binary_little_endian 1.0\ncomment written by isoparam\n"
            "element vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
            "property int i\nproperty int j\nproperty int k\nproperty uchar kind\n"
            "property double u\nproperty double v\nelement face 2\n"
            "property list uchar uint vertex_indices\nend_header\n");
  EXPECT_EQ(text.size(), header.size() + 4 * (24 + 13 + 16) + 2 * 13);
  const MeshWithUv r = read_mesh(p);
  expect_same(m, r.mesh);
  expect_same_uv(uv, r.uv);
  EXPECT_EQ(r.tags, tags);
}

TEST(MeshIo, PlyAsciiRoundTripIsBitExact) {
  const TriMesh m = tricky_mesh();
  const auto uv = tricky_uv();
  const auto tags = tags4();
  const std::string p = tmp_path("rt_ascii.ply");
  MeshWriteOptions o;
  o.binary = false;
  o.uv = uv;
  o.tags = tags;
  write_ply(m, p, o);
  const std::string text = read_text(p);
  EXPECT_NE(text.find("format ascii 1.0\n"), std::string::npos);
  EXPECT_NE(text.find("end_header\n0.1 -0 0.3333333333333333 1 2 3 0 0 1\n"), std::string::npos)
      << text;
  EXPECT_NE(text.find("\n3 0 1 2\n3 0 2 3\n"), std::string::npos);
  const MeshWithUv r = read_mesh(p);
  expect_same(m, r.mesh);
  expect_same_uv(uv, r.uv);
  EXPECT_EQ(r.tags, tags);
  // Without extras: only x, y, z.
  write_ply(m, p, MeshWriteOptions{false, {}, {}});
  EXPECT_EQ(read_text(p).find("property int i"), std::string::npos);
  const MeshWithUv r2 = read_mesh(p);
  expect_same(m, r2.mesh);
  EXPECT_TRUE(r2.uv.empty());
  EXPECT_TRUE(r2.tags.empty());
}

TEST(MeshIo, ReadsPlyBigEndianFloatAndPolygons) {
  // binary_big_endian, float x y z, s t texture, an extra per-vertex list, a quad face with
  // an int count and int indices, and an extra element that is skipped.
  std::string d =
      "ply\r\nformat binary_big_endian 1.0\r\ncomment hand made\r\nelement vertex 4\r\n"
      "property float x\r\nproperty float y\r\nproperty float z\r\nproperty float s\r\n"
      "property float t\r\nelement face 1\r\nproperty list int int vertex_index\r\n"
      "element extra 2\r\nproperty list uchar short values\r\nend_header\r\n";
  auto be32 = [&](std::uint32_t x) {
    for (int s = 24; s >= 0; s -= 8) d.push_back(static_cast<char>((x >> s) & 0xff));
  };
  auto bef = [&](float f) {
    std::uint32_t x;
    std::memcpy(&x, &f, 4);
    be32(x);
  };
  const float pos[4][5] = {{0, 0, 0, 0, 0}, {1, 0, 0, 1, 0}, {1, 1, 0, 1, 1}, {0, 1, 0.5f, 0, 1}};
  for (const auto& v : pos)
    for (const float f : v) bef(f);
  be32(4);
  for (std::uint32_t i : {0u, 1u, 2u, 3u}) be32(i);
  d.push_back(1);  // extra 0: one short
  d.append("\x01\x02", 2);
  d.push_back(0);  // extra 1: empty list
  const std::string p = tmp_path("be.ply");
  spit(p, d);
  const MeshWithUv r = read_mesh(p);
  ASSERT_EQ(r.mesh.num_vertices(), 4u);
  EXPECT_EQ(r.mesh.positions[3], (Vec3{0, 1, 0.5}));
  EXPECT_EQ(r.mesh.triangles, (MeshArray<Triangle>{{0, 1, 2}, {0, 2, 3}}));
  ASSERT_EQ(r.uv.size(), 4u);
  EXPECT_EQ(r.uv[2], (Vec2{1, 1}));
}

TEST(MeshIo, ReadsObjForms) {
  const std::string p = tmp_path("forms.obj");
  spit(p,
       "# comment\n"
       "mtllib x.mtl\no thing\n"
       "v 0 0 0\nv 1 0 0\nv 1 1 0 1.0\nv 0 1 0 0.5 0.5 0.5\n"
       "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
       "vn 0 0 1\n"
       "g part\ns off\nusemtl m\n"
       "f 1/1/1 2/2/1 3/3/1\n"
       "f -4/-4 -2/-2 -1/-1\r\n"
       "l 1 2\n");
  const MeshWithUv r = read_mesh(p);
  ASSERT_EQ(r.mesh.num_vertices(), 4u);
  EXPECT_EQ(r.mesh.positions[2], (Vec3{1, 1, 0}));
  EXPECT_EQ(r.mesh.triangles, (MeshArray<Triangle>{{0, 1, 2}, {0, 2, 3}}));
  ASSERT_EQ(r.uv.size(), 4u);  // vt index == v index everywhere
  EXPECT_EQ(r.uv[3], (Vec2{0, 1}));

  // a//c and polygons: a pentagon becomes a fan of three triangles; no uv.
  spit(p, "v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1//1 2//1 3//1 4//1 5//1\n");
  const MeshWithUv r2 = read_mesh(p);
  EXPECT_EQ(r2.mesh.triangles, (MeshArray<Triangle>{{0, 1, 2}, {0, 2, 3}, {0, 3, 4}}));
  EXPECT_TRUE(r2.uv.empty());

  // One vt per v, faces without vt: uv[k] = vt[k].
  spit(p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.25 0.5\nvt 0.75 0.5\nvt 0.5 1\nf 1 2 3\n");
  const MeshWithUv r3 = read_mesh(p);
  ASSERT_EQ(r3.uv.size(), 3u);
  EXPECT_EQ(r3.uv[1], (Vec2{0.75, 0.5}));

  // A consistent permutation of vt: still one uv per vertex.
  spit(p, "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 9 9\nvt 0.5 1\nvt 0 0\nvt 1 0\nf 1/3 2/4 3/2\n");
  const MeshWithUv r4 = read_mesh(p);
  ASSERT_EQ(r4.uv.size(), 3u);
  EXPECT_EQ(r4.uv[0], (Vec2{0, 0}));
  EXPECT_EQ(r4.uv[2], (Vec2{0.5, 1}));

  // Seams (a vertex with two vt): no per-vertex uv.
  spit(p,
       "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\nvt 5 5\n"
       "f 1/1 2/2 3/3\nf 2/5 4/4 3/3\n");
  const MeshWithUv r5 = read_mesh(p);
  EXPECT_EQ(r5.mesh.num_triangles(), 2u);
  EXPECT_TRUE(r5.uv.empty());
}

TEST(MeshIo, RejectsMalformedObj) {
  const std::string p = tmp_path("bad.obj");
  auto bad = [&](const std::string& text, const std::string& want) {
    spit(p, text);
    const std::string msg = error_of([&] { read_mesh(p); });
    EXPECT_NE(msg.find(p), std::string::npos) << msg;
    EXPECT_NE(msg.find(want), std::string::npos) << "want '" << want << "' in: " << msg;
  };
  bad("v 0 0 0\nv 1 x 0\n", ":2: cannot parse vertex coordinate 'x'");
  bad("v 0 0\n", ":1: missing vertex coordinate");
  bad("v 0 0 nan\n", ":1: vertex coordinate is not finite");
  bad("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", ":4: vertex index 0 is invalid");
  bad("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", ":4: face has 2 vertices");
  bad("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 2 7\n",
      ":5: face refers to vertex 7 but the file has 3 vertices");
  bad("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", ":4: relative vertex index -4");
  bad("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3x\n", ":4: cannot parse face corner");
  bad("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n",
      ":5: face refers to texture coordinate 2 but the file has 1");
  EXPECT_THROW(read_mesh(tmp_path("does_not_exist.obj")), IoError);
}

TEST(MeshIo, RejectsMalformedPly) {
  const std::string p = tmp_path("bad.ply");
  auto bad = [&](const std::string& text, const std::string& want) {
    spit(p, text);
    const std::string msg = error_of([&] { read_mesh(p); });
    EXPECT_NE(msg.find(p), std::string::npos) << msg;
    EXPECT_NE(msg.find(want), std::string::npos) << "want '" << want << "' in: " << msg;
  };
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
      "property double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  bad("plx\n", "not a PLY file");
  bad("ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\n", "no end_header");
  bad("ply\nformat foo 1.0\nend_header\n", ":2: unknown PLY format 'foo'");
  bad("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n",
      ":4: unknown property type 'quad'");
  bad("ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nend_header\n1\n",
      "lacks an x, y or z");
  bad(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n",
      ":13: face 0 refers to vertex 3 but there are 3 vertices");
  bad(head + "0 0 0\n1 zz 0\n0 1 0\n3 0 1 2\n", ":11: cannot parse number 'zz'");
  bad(head + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n", ":13: face 0 has 2 vertices");
  bad(head + "0 0 0\n1 0 inf\n0 1 0\n3 0 1 2\n", "vertex 1 has a non-finite coordinate");
  bad(head + "0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "the file ends inside element 'face'");
  // Vertex tags hold lattice indices 0..kMaxTagIndex (20 bits per axis); kind 0..3.
  const std::string tagged =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double y\n"
      "property double z\nproperty int i\nproperty int j\nproperty int k\nproperty uchar kind\n"
      "end_header\n";
  bad(tagged + "0 0 0 1 -1 2 0\n", "vertex 0: lattice index -1");
  bad(tagged + "0 0 0 1048576 0 2 0\n", "is outside 0..1048575, the range a vertex tag holds");
  bad(tagged + "0 0 0 1 2 3 4\n", "vertex 0: kind 4");
  {
    spit(p, tagged + "0 0 0 1048575 0 7 3\n");
    const MeshWithUv r = read_mesh(p);
    ASSERT_EQ(r.tags.size(), 1u);
    EXPECT_EQ(r.tags[0], (VertexTag{kMaxTagIndex, 0, 7, VertexKind::Cell}));
  }
  // Binary, truncated in the middle of the vertices.
  std::string bin =
      "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n"
      "property double y\nproperty double z\nend_header\n";
  bin.append(30, '\0');
  bad(bin, "byte offset");
  bad(bin, "only 30 bytes follow");
  std::string bin2 =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int "
      "vertex_indices\nend_header\n";
  bin2.append(12, '\0');
  bin2.push_back(3);
  bin2.append(8, '\0');
  bad(bin2, "the file ends inside element 'face' (item 0)");
  EXPECT_THROW(read_mesh(tmp_path("nope.ply")), IoError);
}

TEST(MeshIo, RejectsBadWriteArguments) {
  const TriMesh m = tricky_mesh();
  const std::string p = tmp_path("args.ply");
  fs::remove(p);
  const std::vector<Vec2> short_uv(2);
  MeshWriteOptions o;
  o.uv = short_uv;
  EXPECT_NE(error_of([&] { write_mesh(m, p, o); }).find("2 uv pairs for 4 vertices"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(p));
  TriMesh broken = m;
  broken.triangles.push_back({0, 1, 9});
  EXPECT_NE(error_of([&] { write_mesh(broken, p); }).find("triangle 2"), std::string::npos);
  TriMesh nan = m;
  nan.positions[1][2] = std::nan("");
  EXPECT_NE(error_of([&] { write_mesh(nan, p); }).find("vertex 1 has a non-finite position"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(p));
  const std::string stl = error_of([&] { write_mesh(m, tmp_path("x.stl")); });
  EXPECT_NE(stl.find("'.stl'"), std::string::npos) << stl;
  EXPECT_NE(stl.find(".ply"), std::string::npos) << stl;
  EXPECT_NE(stl.find(".obj"), std::string::npos) << stl;
  EXPECT_THROW(read_mesh(tmp_path("x.stl")), InvalidInput);
}

TEST(MeshIo, UnwritablePathThrowsIoErrorNamingIt) {
  const std::string p = tmp_path("no_such_folder/out.obj");
  try {
    write_mesh(tricky_mesh(), p);
    FAIL() << "no exception";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(p));
  EXPECT_THROW(write_mesh(tricky_mesh(), ISOPARAM_TEST_TMP), InvalidInput);  // no extension
  EXPECT_THROW(write_ply(tricky_mesh(), ISOPARAM_TEST_TMP), IoError);        // a folder
}

TEST(MeshIo, FailureMidWriteRemovesThePartialFile) {
  // Limit the file size of this process so the write fails part way (EFBIG).
  struct rlimit old {};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  const auto old_handler = std::signal(SIGXFSZ, SIG_IGN);
  struct rlimit lim = old;
  lim.rlim_cur = 1 << 20;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &lim), 0);
  TriMesh big;
  for (int i = 0; i < 200000; ++i) big.positions.push_back({i * 0.1, i * 0.2, i * 0.3});
  const std::string p = tmp_path("too_big.obj");
  std::string msg;
  try {
    write_mesh(big, p);
  } catch (const IoError& e) {
    msg = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(msg.find(p), std::string::npos) << msg;
  EXPECT_NE(msg.find("removed"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(p));
}

TEST(MeshIo, TextOutputIsIndependentOfThreads) {
  // Enough items for several parallel pieces.
  TriMesh m;
  std::vector<Vec2> uv;
  for (int i = 0; i < 20000; ++i) {
    m.positions.push_back({std::sin(i * 0.37), i / 3.0, -i * 1e-7});
    uv.push_back({i / 20000.0, std::cos(i * 0.1)});
  }
  for (std::uint32_t i = 0; i + 2 < 20000; ++i) m.triangles.push_back({i, i + 1, i + 2});
  MeshWriteOptions o;
  o.uv = uv;
  o.binary = false;
  for (const char* name : {"threads.obj", "threads.ply"}) {
    const std::string p = tmp_path(name);
    tbb::task_arena(1).execute([&] { write_mesh(m, p, o); });
    const std::string one = read_text(p);
    write_mesh(m, p, o);
    EXPECT_EQ(one, read_text(p)) << name;
    const MeshWithUv r = read_mesh(p);
    expect_same(m, r.mesh);
    expect_same_uv(uv, r.uv);
    fs::remove(p);
  }
}

TEST(MeshIo, BinaryPlyIsTheSerialEncodingForAnyThreads) {
  // Enough vertices and triangles for several parallel pieces of write_items.
  TriMesh m;
  std::vector<Vec2> uv;
  std::vector<VertexTag> tags;
  const std::uint32_t n = 40000;
  for (std::uint32_t i = 0; i < n; ++i) {
    m.positions.push_back({std::sin(i * 0.37), i / 3.0, -i * 1e-7});
    uv.push_back({i / double(n), std::cos(i * 0.1)});
    tags.push_back(VertexTag{static_cast<std::int32_t>(i), (std::int64_t{i} * 7919) % (kMaxTagIndex + 1),
                             kMaxTagIndex - i % 5, static_cast<VertexKind>(i % 4)});
  }
  for (std::uint32_t i = 0; i + 2 < n; ++i) m.triangles.push_back({i, i + 1, i + 2});
  MeshWriteOptions o;
  o.uv = uv;
  o.tags = tags;
  const std::string p = tmp_path("threads_binary.ply");
  tbb::task_arena(1).execute([&] { write_mesh(m, p, o); });
  const std::string one = read_text(p);
  tbb::task_arena(3).execute([&] { write_mesh(m, p, o); });
  EXPECT_EQ(one, read_text(p));
  // The body after the header, encoded here record by record (little endian).
  std::string body;
  auto put = [&](const auto& x) {
    char b[sizeof x];
    std::memcpy(b, &x, sizeof x);
    body.append(b, sizeof x);
  };
  for (std::uint32_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) put(m.positions[i][a]);
    put(tags[i].i());
    put(tags[i].j());
    put(tags[i].k());
    body.push_back(static_cast<char>(tags[i].kind()));
    put(uv[i][0]);
    put(uv[i][1]);
  }
  for (const Triangle& t : m.triangles) {
    body.push_back(3);
    for (int c = 0; c < 3; ++c) put(t[c]);
  }
  const std::size_t header = one.find("end_header\n");
  ASSERT_NE(header, std::string::npos);
  EXPECT_EQ(one.substr(header + 11), body);
  fs::remove(p);
}

// Throughput of the writers on a million vertices (with uv) and two million triangles
// (printed, not asserted); the binary file is read back, timed and checked.
TEST(MeshIo, WriteSpeedOneMillionVertices) {
  TriMesh m;
  const std::uint32_t n = 1000;
  m.positions.reserve(n * n);
  std::vector<Vec2> uv;
  uv.reserve(n * n);
  for (std::uint32_t j = 0; j < n; ++j)
    for (std::uint32_t i = 0; i < n; ++i) {
      m.positions.push_back({i * 0.731 + 0.1 * std::sin(j), j * 1.37, std::cos(i * 0.01) * 3.3});
      uv.push_back({i / 999.0, j / 999.0});
    }
  for (std::uint32_t j = 0; j + 1 < n; ++j)
    for (std::uint32_t i = 0; i + 1 < n; ++i) {
      const std::uint32_t a = j * n + i;
      m.triangles.push_back({a, a + 1, a + n + 1});
      m.triangles.push_back({a, a + n + 1, a + n});
    }
  MeshWriteOptions o;
  o.uv = uv;
  // (ascii PLY goes through the same text path as OBJ.)
  for (const char* name : {"speed.ply", "speed.obj"}) {
    const std::string p = tmp_path(name);
    const bool binary = std::string(name) == "speed.ply";
    o.binary = binary;
    const auto t0 = std::chrono::steady_clock::now();
    write_mesh(m, p, o);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double mb = static_cast<double>(fs::file_size(p)) / 1e6;
    std::printf("write %-16s %7.1f MB in %6.3f s: %6.1f MB/s\n", name, mb, s, mb / s);
    if (binary) {
      const auto t1 = std::chrono::steady_clock::now();
      const MeshWithUv r = read_mesh(p);
      const double rs =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      std::printf("read  %-16s %7.1f MB in %6.3f s: %6.1f MB/s\n", name, mb, rs, mb / rs);
      ASSERT_EQ(r.mesh.num_vertices(), m.num_vertices());
      EXPECT_EQ(r.mesh.triangles, m.triangles);
      EXPECT_TRUE(same_bits(r.mesh.positions[123457][0], m.positions[123457][0]));
      EXPECT_TRUE(same_bits(r.uv[999999][1], uv[999999][1]));
    }
    fs::remove(p);
  }
}

}  // namespace
}  // namespace isoparam
