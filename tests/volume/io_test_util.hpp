#pragma once
// Scratch files for the volume reader tests (one folder per test, under the build tree)
// and the message of an expected InvalidInput.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "isoparam/error.hpp"

namespace isoparam::testing {

/// ISOPARAM_TEST_TMP/<group>/<suite>.<test>/<name>, the folder created.
inline std::string io_tmp_path(const std::string& group, const std::string& name) {
  namespace fs = std::filesystem;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(ISOPARAM_TEST_TMP) / group /
                       (std::string(info->test_suite_name()) + "." + info->name());
  fs::create_directories(dir);
  return (dir / name).string();
}

/// Writes `bytes` to `path` (truncating), failing the test if the write fails.
inline void write_test_bytes(const std::string& path, std::string_view bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(f.good()) << path;
}

/// The message of the InvalidInput that f throws (fails the test if it throws nothing or
/// something else).
template <class F>
std::string invalid_input(F&& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected InvalidInput, got another exception: " << e.what();
    return {};
  }
  ADD_FAILURE() << "expected InvalidInput, nothing thrown";
  return {};
}

}  // namespace isoparam::testing
