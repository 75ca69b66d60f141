#pragma once
// What the atomic writers (isoparam/atomic_file.hpp) may leave beside an output: their
// temporaries are named "<file>.partial-XXXXXX". A test lists them to show none is left.
#include <filesystem>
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

}  // namespace isoparam::testing
