#pragma once
// Files of the tests: what the atomic writers (isoparam/atomic_file.hpp) may leave beside an
// output (their temporaries are named "<file>.partial-XXXXXX"; a test lists them to show none
// is left), a file's whole contents, and a fresh scratch folder.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace isoparam::testing {

/// Names of the temporaries of `path` in its folder ("<name>.partial-*").
inline std::vector<std::string> leftover_temporaries(const std::filesystem::path& path) {
  std::vector<std::string> out;
  const std::string prefix = path.filename().string() + ".partial";
  std::error_code ec;
  const auto dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  for (const auto& e : std::filesystem::directory_iterator(dir, ec))
    if (e.path().filename().string().rfind(prefix, 0) == 0)
      out.push_back(e.path().filename().string());
  return out;
}

/// The file's bytes (empty if it cannot be read).
inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream f(path, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

/// ISOPARAM_TEST_TMP/<name>, emptied.
inline std::filesystem::path fresh_dir(const std::string& name) {
  const std::filesystem::path d = std::filesystem::path(ISOPARAM_TEST_TMP) / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

}  // namespace isoparam::testing
