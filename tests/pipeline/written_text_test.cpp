// The OBJ and ASCII PLY of a flattened disk, byte for byte the text of a plain serial
// writer that formats every number with std::to_chars (what the writers did before their
// own number formatting), at 1, 2 and 3 threads.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <charconv>
#include <string>

#include "isoparam/flatten.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/synthetic.hpp"
#include "temp_files.hpp"

namespace isoparam {
namespace {

template <class T>
void put(std::string& s, T x) {
  char b[64];
  s.append(b, std::to_chars(b, b + sizeof b, x).ptr);
}

std::string reference_obj(const TriMesh& m, const std::vector<Vec2>& uv) {
  std::string s = "# isoparam mesh: ";
  put(s, m.num_vertices());
  s += " vertices, ";
  put(s, m.num_triangles());
  s += " triangles\n";
  for (const Vec3& p : m.positions) {
    s += 'v';
    for (int a = 0; a < 3; ++a) {
      s += ' ';
      put(s, p[a]);
    }
    s += '\n';
  }
  for (const Vec2& t : uv) {
    s += "vt";
    for (int a = 0; a < 2; ++a) {
      s += ' ';
      put(s, t[a]);
    }
    s += '\n';
  }
  for (const Triangle& t : m.triangles) {
    s += 'f';
    for (int c = 0; c < 3; ++c) {
      s += ' ';
      put(s, std::uint64_t{t[c]} + 1);
      s += '/';
      put(s, std::uint64_t{t[c]} + 1);
    }
    s += '\n';
  }
  return s;
}

std::string reference_ascii_ply(const TriMesh& m, const std::vector<Vec2>& uv,
                                const MeshArray<VertexTag>& tags) {
  std::string s = ply_header(m.num_vertices(), m.num_triangles(), true, true, false);
  for (std::size_t v = 0; v < m.num_vertices(); ++v) {
    for (int a = 0; a < 3; ++a) {
      if (a) s += ' ';
      put(s, m.positions[v][a]);
    }
    for (const std::int32_t x : {tags[v].i(), tags[v].j(), tags[v].k(),
                                 static_cast<std::int32_t>(tags[v].kind())}) {
      s += ' ';
      put(s, x);
    }
    for (int a = 0; a < 2; ++a) {
      s += ' ';
      put(s, uv[v][a]);
    }
    s += '\n';
  }
  for (const Triangle& t : m.triangles) {
    s += '3';
    for (int c = 0; c < 3; ++c) {
      s += ' ';
      put(s, t[c]);
    }
    s += '\n';
  }
  return s;
}

TEST(WrittenText, FlattenedDiskIsTheToCharsTextForAnyThreads) {
  // Example 1 on a 120^3 lattice: ~28,000 vertices and 56,000 triangles, so each writer
  // splits its items into several parallel pieces.
  FlattenOptions o;
  o.iso = synthetic::example1_iso;
  const auto field = synthetic::example1(120);
  const FlattenResult r = flatten(*field, o);
  const TriMesh& m = r.surface.mesh;
  ASSERT_GT(m.num_vertices(), 3u * 8192u);
  MeshWriteOptions w;
  w.uv = r.uv;
  w.tags = r.surface.tags;
  w.binary = false;
  const std::string want_obj = reference_obj(m, r.uv);
  const std::string want_ply = reference_ascii_ply(m, r.uv, r.surface.tags);
  const auto dir = testing::fresh_dir("written_text");
  for (const int threads : {1, 2, 3}) {
    const std::string obj = (dir / "disk.obj").string(), ply = (dir / "disk.ply").string();
    tbb::task_arena(threads).execute([&] {
      write_obj(m, obj, w);
      write_ply(m, ply, w);
    });
    EXPECT_TRUE(testing::read_text(obj) == want_obj) << threads << " threads: the OBJ differs";
    EXPECT_TRUE(testing::read_text(ply) == want_ply) << threads << " threads: the PLY differs";
  }
}

}  // namespace
}  // namespace isoparam
