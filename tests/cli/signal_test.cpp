// SIGINT / SIGTERM stop a run through the progress hook: exit 130 / 143 with one line on
// stderr, the older output left intact and no temporary beside it; a SIGKILL leaves the
// older output intact too.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "temp_files.hpp"

namespace fs = std::filesystem;

namespace isoparam {
namespace {

using testing::read_text;

class CliSignalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* bin_dir = std::getenv("ISOPARAM_BIN_DIR");
    if (bin_dir == nullptr) GTEST_SKIP() << "ISOPARAM_BIN_DIR is not set (run through ctest)";
    bin_ = fs::path(bin_dir) / "tools" / "isoparam";
    ASSERT_TRUE(fs::exists(bin_)) << bin_;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = testing::fresh_dir(std::string("cli_signal_") + info->name());
  }

  // Starts `isoparam args...` in dir_, stderr to stderr.txt; returns its pid.
  pid_t start(const std::vector<std::string>& args) const {
    const std::string err = (dir_ / "stderr.txt").string();
    const pid_t pid = ::fork();
    if (pid == 0) {
      if (::chdir(dir_.c_str()) != 0) ::_exit(127);
      const int fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 2);
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 1);
      std::vector<char*> argv;
      std::string bin = bin_.string();
      argv.push_back(bin.data());
      std::vector<std::string> copy = args;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(bin.c_str(), argv.data());
      ::_exit(127);
    }
    return pid;
  }

  // Whether `pid` catches `sig` (SigCgt in /proc/PID/status) within a few seconds.
  static bool wait_for_handler(pid_t pid, int sig) {
    for (int i = 0; i < 1000; ++i) {
      std::ifstream f("/proc/" + std::to_string(pid) + "/status");
      for (std::string line; std::getline(f, line);)
        if (line.rfind("SigCgt:", 0) == 0) {
          const unsigned long long mask = std::stoull(line.substr(7), nullptr, 16);
          if ((mask >> (sig - 1)) & 1ull) return true;
        }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

  // Writes a good out.obj with a small run, then starts a long run onto the same path,
  // sends `sig` after `delay`, and checks what the signal leaves.
  void interrupt(int sig, int expected_status) {
    const std::vector<std::string> small = {"flatten", "synthetic:example1:32", "-o", "out.obj"};
    const pid_t first = start(small);
    int raw = 0;
    ASSERT_EQ(::waitpid(first, &raw, 0), first);
    ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 0) << read_text(dir_ / "stderr.txt");
    const std::string before = read_text(dir_ / "out.obj");
    ASSERT_FALSE(before.empty());

    // Large enough to take seconds (extraction, topology and the solve all check the hook).
    const pid_t pid = start({"flatten", "synthetic:example1:224", "-o", "out.obj"});
    ASSERT_GT(pid, 0) << "fork failed";
    // Signal it once it handles the signal (SIGKILL: once it runs), and while it still runs.
    if (sig != SIGKILL) {
      ASSERT_TRUE(wait_for_handler(pid, sig)) << "the run never installed its signal handler";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    ASSERT_EQ(::waitpid(pid, &raw, WNOHANG), 0)
        << "the run ended before it was signalled: " << read_text(dir_ / "stderr.txt");
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_EQ(::kill(pid, sig), 0);
    ASSERT_EQ(::waitpid(pid, &raw, 0), pid);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string err = read_text(dir_ / "stderr.txt");
    if (sig == SIGKILL) {
      EXPECT_TRUE(WIFSIGNALED(raw));
    } else {
      ASSERT_TRUE(WIFEXITED(raw)) << err;
      EXPECT_EQ(WEXITSTATUS(raw), expected_status) << err;
      EXPECT_EQ(err.rfind("isoparam: interrupted by " +
                              std::string(sig == SIGINT ? "SIGINT" : "SIGTERM"),
                          0),
                0u)
          << err;
      EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
      // Generous for a loaded machine; the library's own bound is tested in flatten_tests.
      EXPECT_LT(seconds, 5.0);
      EXPECT_TRUE(testing::leftover_temporaries(dir_ / "out.obj").empty());
    }
    // The older output is intact (compared as a bool: a diff of two meshes is huge).
    EXPECT_TRUE(read_text(dir_ / "out.obj") == before);
  }

  fs::path bin_, dir_;
};

TEST_F(CliSignalTest, SigintStopsTheRunAndKeepsTheOlderOutput) { interrupt(SIGINT, 130); }
TEST_F(CliSignalTest, SigtermStopsTheRunAndKeepsTheOlderOutput) { interrupt(SIGTERM, 143); }
TEST_F(CliSignalTest, SigkillLeavesTheOlderOutputIntact) { interrupt(SIGKILL, 0); }

}  // namespace
}  // namespace isoparam
