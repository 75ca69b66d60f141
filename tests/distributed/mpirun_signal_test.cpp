// SIGINT / SIGTERM stop a distributed flatten on every rank at the ranks' next agreed check
// (between phases and at every GMRES iteration): the older output stays as it was, no
// temporary is left, rank 0 says it once, and no rank hangs in a collective. One process
// (no MPI here) starts `mpiexec -n 2 isoparam flatten` on a solve that would not end
// (--tolerance 1e-20), waits until both ranks are in it, and signals.
#include <dirent.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "temp_files.hpp"

namespace fs = std::filesystem;

namespace isoparam {
namespace {

using testing::read_text;

// The processes whose parent is `parent`, with their OMPI_COMM_WORLD_RANK (-1 if none).
std::vector<std::pair<pid_t, int>> children(pid_t parent) {
  std::vector<std::pair<pid_t, int>> out;
  DIR* d = ::opendir("/proc");
  if (!d) return out;
  while (const dirent* e = ::readdir(d)) {
    const pid_t pid = static_cast<pid_t>(std::atoi(e->d_name));
    if (pid <= 0) continue;
    std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
    std::string line;
    std::getline(stat, line);
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    char state = 0;
    long ppid = 0;
    if (std::sscanf(line.c_str() + close + 1, " %c %ld", &state, &ppid) != 2 || ppid != parent)
      continue;
    std::ifstream env("/proc/" + std::to_string(pid) + "/environ", std::ios::binary);
    int rank = -1;
    for (std::string v; std::getline(env, v, '\0');)
      if (v.rfind("OMPI_COMM_WORLD_RANK=", 0) == 0) rank = std::atoi(v.c_str() + 21);
    out.push_back({pid, rank});
  }
  ::closedir(d);
  return out;
}

// Whether `pid` has been running for `cpu_seconds` of CPU time (user + system) with a
// handler for SIGTERM: past its start, its extraction and its AMG setup.
bool busy_with_handler(pid_t pid, double cpu_seconds) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  bool handler = false;
  for (std::string line; std::getline(status, line);)
    if (line.rfind("SigCgt:", 0) == 0)
      handler = (std::stoull(line.substr(7), nullptr, 16) >> (SIGTERM - 1)) & 1ull;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(stat, line);
  const auto close = line.rfind(')');
  if (!handler || close == std::string::npos) return false;
  std::istringstream rest(line.substr(close + 2));
  std::vector<std::string> f((std::istream_iterator<std::string>(rest)),
                             std::istream_iterator<std::string>());
  if (f.size() < 13) return false;
  const double ticks = std::stod(f[11]) + std::stod(f[12]);  // utime, stime
  return ticks / static_cast<double>(::sysconf(_SC_CLK_TCK)) >= cpu_seconds;
}

class MpirunSignalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const char* bin_dir = std::getenv("ISOPARAM_BIN_DIR");
    if (bin_dir == nullptr) GTEST_SKIP() << "ISOPARAM_BIN_DIR is not set (run through ctest)";
    bin_ = fs::path(bin_dir) / "tools" / "isoparam";
    ASSERT_TRUE(fs::exists(bin_)) << bin_;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = testing::fresh_dir(std::string("mpirun_signal_") + info->name());
  }

  pid_t start_mpiexec() const {
    const std::string err = (dir_ / "stderr.txt").string();
    const pid_t pid = ::fork();
    if (pid == 0) {
      if (::chdir(dir_.c_str()) != 0) ::_exit(127);
      const int fd = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(fd, 2);
      const int null = ::open("/dev/null", O_WRONLY);
      ::dup2(null, 1);
      std::vector<std::string> args = {ISOPARAM_MPIEXEC, "-n", "2", bin_.string(), "flatten",
                                       "synthetic:example1:96", "--brick", "8", "--threads",
                                       "1", "--tolerance", "1e-20", "-o", "out.ply",
                                       "--report", "out.json"};
      std::vector<char*> argv;
      for (std::string& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execvp(argv[0], argv.data());
      ::_exit(127);
    }
    return pid;
  }

  // Starts the run over an older out.ply, waits until both ranks are in the solve, signals
  // (`to_rank` >= 0: that rank alone, else mpiexec) and checks what is left.
  void interrupt(int sig, int to_rank, int expected_status) {
    const std::string older = "an older out.ply that must survive\n";
    std::ofstream(dir_ / "out.ply", std::ios::binary) << older;
    const pid_t mpiexec = start_mpiexec();
    ASSERT_GT(mpiexec, 0);
    std::vector<std::pair<pid_t, int>> ranks;
    bool ready = false;
    for (int i = 0; i < 3000 && !ready; ++i) {  // up to 60 s on a loaded machine
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      int raw = 0;
      ASSERT_EQ(::waitpid(mpiexec, &raw, WNOHANG), 0)
          << "mpiexec ended before it was signalled: " << read_text(dir_ / "stderr.txt");
      ranks = children(mpiexec);
      ranks.erase(std::remove_if(ranks.begin(), ranks.end(),
                                 [](const auto& r) { return r.second < 0; }),
                  ranks.end());
      // 1.5 s of CPU each: past the extraction and the AMG setup (well under 1 s each here).
      ready = ranks.size() == 2 && std::all_of(ranks.begin(), ranks.end(), [](const auto& r) {
                return busy_with_handler(r.first, 1.5);
              });
    }
    ASSERT_TRUE(ready) << "the ranks never reached the solve: " << read_text(dir_ / "stderr.txt");
    pid_t target = mpiexec;
    for (const auto& r : ranks)
      if (r.second == to_rank) target = r.first;
    const auto t0 = std::chrono::steady_clock::now();
    ASSERT_EQ(::kill(target, sig), 0);
    int raw = 0;
    ASSERT_EQ(::waitpid(mpiexec, &raw, 0), mpiexec);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string err = read_text(dir_ / "stderr.txt");
    ASSERT_TRUE(WIFEXITED(raw)) << err;
    EXPECT_EQ(WEXITSTATUS(raw), expected_status) << err;
    // Every rank stopped by itself (none killed: Open MPI SIGKILLs a rank 1 s after its
    // SIGTERM), and rank 0 said it once.
    EXPECT_NE(err.find("isoparam: interrupted by SIGTERM (cancelled during solve"),
              std::string::npos)
        << err;
    EXPECT_EQ(err.find("isoparam: interrupted", err.find("isoparam: interrupted") + 1),
              std::string::npos)
        << err;
    EXPECT_EQ(err.find("exited on signal"), std::string::npos) << err;
    EXPECT_LT(seconds, 10.0);
    EXPECT_EQ(read_text(dir_ / "out.ply"), older);
    EXPECT_TRUE(testing::leftover_temporaries(dir_ / "out.ply").empty());
    EXPECT_FALSE(fs::exists(dir_ / "out.json"));
  }

  fs::path bin_, dir_;
};

// Open MPI's mpirun turns a SIGINT or SIGTERM into SIGTERM to every rank, and exits 1
// itself, whatever the ranks' statuses.
TEST_F(MpirunSignalTest, SigintToMpirunStopsEveryRank) { interrupt(SIGINT, -1, 1); }
TEST_F(MpirunSignalTest, SigtermToMpirunStopsEveryRank) { interrupt(SIGTERM, -1, 1); }
// One rank's signal stops the other too (agreed at the next check), both exit 143, and
// mpirun passes that status on.
TEST_F(MpirunSignalTest, OneRanksSigtermStopsBothRanks) { interrupt(SIGTERM, 1, 143); }

}  // namespace
}  // namespace isoparam
