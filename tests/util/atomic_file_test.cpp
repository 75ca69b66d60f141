// Outputs that lose nothing (atomic_file.hpp): an unfinished AtomicFile leaves the older
// file and no temporary; a committed one replaces it whole, with a plain create's mode.
#include "isoparam/atomic_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"
#include "temp_files.hpp"

namespace fs = std::filesystem;

namespace isoparam {
namespace {

using testing::fresh_dir;
using testing::read_text;

TEST(AtomicFile, UnfinishedLeavesTheOlderFileAndNoTemporary) {
  const fs::path dir = fresh_dir("atomic_unfinished");
  const fs::path p = dir / "out.txt";
  write_file_atomically(p.string(), "old contents\n");
  {
    AtomicFile f(p.string());
    f.write("new, but never finished");
    EXPECT_EQ(read_text(p), "old contents\n");  // nothing under the name until commit
    EXPECT_EQ(testing::leftover_temporaries(p).size(), 1u);
  }
  EXPECT_EQ(read_text(p), "old contents\n");
  EXPECT_TRUE(testing::leftover_temporaries(p).empty());
  // An exception unwinding past a writer is the same case.
  EXPECT_THROW(
      {
        AtomicFile f(p.string());
        f.write("half");
        throw std::runtime_error("stopped");
      },
      std::runtime_error);
  EXPECT_EQ(read_text(p), "old contents\n");
  EXPECT_TRUE(testing::leftover_temporaries(p).empty());
}

TEST(AtomicFile, CommitReplacesTheFileWithAPlainCreatesMode) {
  const fs::path dir = fresh_dir("atomic_commit");
  const fs::path p = dir / "out.txt", plain = dir / "plain.txt";
  std::ofstream(plain) << "x";
  write_file_atomically(p.string(), "one");
  write_file_atomically(p.string(), "two");
  EXPECT_EQ(read_text(p), "two");
  struct stat a {}, b {};
  ASSERT_EQ(::stat(p.c_str(), &a), 0);
  ASSERT_EQ(::stat(plain.c_str(), &b), 0);
  EXPECT_EQ(a.st_mode & 0777, b.st_mode & 0777);  // not mkstemp's 0600
  EXPECT_TRUE(testing::leftover_temporaries(p).empty());
  EXPECT_THROW(write_file_atomically((dir / "no" / "such" / "x").string(), "y"), IoError);
}

TEST(AtomicFile, ACancelledMeshWriteKeepsTheOlderFile) {
  // A mesh large enough that the writer flushes (and reports) several times.
  TriMesh m;
  const std::uint32_t n = 400;
  for (std::uint32_t j = 0; j < n; ++j)
    for (std::uint32_t i = 0; i < n; ++i) m.positions.push_back({i * 0.1, j * 0.1, 0.0});
  for (std::uint32_t j = 0; j + 1 < n; ++j)
    for (std::uint32_t i = 0; i + 1 < n; ++i) {
      const std::uint32_t v = j * n + i;
      m.triangles.push_back({v, v + 1, v + n});
      m.triangles.push_back({v + 1, v + n + 1, v + n});
    }
  const fs::path dir = fresh_dir("atomic_cancel");
  for (const char* name : {"m.obj", "m.ply"}) {
    const fs::path p = dir / name;
    write_file_atomically(p.string(), "older");
    MeshWriteOptions o;
    int calls = 0;
    o.progress_hook = [&](std::string_view stage, double) {
      EXPECT_EQ(stage, "write");
      ++calls;
      return false;  // at the first flush of the output buffer
    };
    EXPECT_THROW(write_mesh(m, p.string(), o), Cancelled) << name;
    EXPECT_EQ(calls, 1) << name;
    EXPECT_EQ(read_text(p), "older") << name;
    EXPECT_TRUE(testing::leftover_temporaries(p).empty()) << name;
    o.progress_hook = {};
    write_mesh(m, p.string(), o);
    EXPECT_EQ(read_mesh(p.string()).mesh.num_triangles(), m.num_triangles()) << name;
  }
}

}  // namespace
}  // namespace isoparam
