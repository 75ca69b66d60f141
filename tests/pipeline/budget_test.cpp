// FlattenOptions::max_bytes: a call whose stages would need more is refused with
// ResourceError (estimate, budget and option in the message) before it allocates, and its
// peak resident memory stays near the budget, where the same call without a budget goes
// far beyond it. The direct solver (which cannot be interrupted) is refused before it
// starts when its estimate exceeds the budgets.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <set>
#include <string>

#include "isoparam/charts.hpp"
#include "isoparam/error.hpp"
#include "isoparam/flatten.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

long current_rss_kb() {
  std::ifstream f("/proc/self/status");
  for (std::string line; std::getline(f, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

struct ChildRun {
  int outcome = -1;  // 0 done, 1 ResourceError, 2 other exception
  long baseline_kb = 0, peak_kb = 0;
  std::string message;
};

// Runs flatten() on Example 1 (n) in a child process, so that its peak resident memory is
// its own.
ChildRun run_in_child(std::int64_t n, std::uint64_t max_bytes) {
  int fds[2];
  EXPECT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    ChildRun r;
    const auto field = synthetic::example1(n);
    r.baseline_kb = current_rss_kb();
    FlattenOptions o;
    o.iso = synthetic::example1_iso;
    o.max_bytes = max_bytes;
    try {
      flatten(*field, o);
      r.outcome = 0;
    } catch (const ResourceError& e) {
      r.outcome = 1;
      r.message = e.what();
    } catch (const std::exception& e) {
      r.outcome = 2;
      r.message = e.what();
    }
    rusage u{};
    ::getrusage(RUSAGE_SELF, &u);
    r.peak_kb = u.ru_maxrss;
    const std::string out = std::to_string(r.outcome) + " " + std::to_string(r.baseline_kb) + " " +
                            std::to_string(r.peak_kb) + " " + r.message;
    [[maybe_unused]] auto w = ::write(fds[1], out.data(), out.size());
    ::close(fds[1]);
    ::_exit(0);
  }
  ::close(fds[1]);
  std::string text;
  char buf[4096];
  for (ssize_t k; (k = ::read(fds[0], buf, sizeof buf)) > 0;)
    text.append(buf, static_cast<std::size_t>(k));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ChildRun r;
  char msg[4096] = {0};
  std::sscanf(text.c_str(), "%d %ld %ld %4095[^\n]", &r.outcome, &r.baseline_kb, &r.peak_kb, msg);
  r.message = msg;
  return r;
}

TEST(FlattenBudget, ARefusedCallStaysNearTheBudget) {
  // Example 1 at 296 (about 1.7e5 vertices): the unbudgeted call's peak is well above 1.5x
  // the budget (at 200 it had come down to 59 MiB once the multigrid held (6) once; at 240,
  // 59.5-59.6 MiB once a VertexTag was 8 bytes or the multigrid's restrictions, sweep rows
  // and BiCGSTAB's right side shrank; at 272, 57.6 MiB once the solver's share fell under
  // 400 B per vertex at 1e6).
  constexpr std::int64_t kN = 296;
  constexpr std::uint64_t kBudget = 40ull << 20;
  const ChildRun refused = run_in_child(kN, kBudget);
  ASSERT_EQ(refused.outcome, 1) << refused.message;
  EXPECT_NE(refused.message.find("FlattenOptions::max_bytes"), std::string::npos)
      << refused.message;
  EXPECT_NE(refused.message.find("MiB"), std::string::npos) << refused.message;
  const double used_mib = static_cast<double>(refused.peak_kb - refused.baseline_kb) / 1024.0;
  EXPECT_LT(used_mib, 40.0 * 1.1 + 8.0) << refused.message;
  // Without the budget the same call needs far more: the budget is what held it back.
  const ChildRun full = run_in_child(kN, 0);
  ASSERT_EQ(full.outcome, 0) << full.message;
  EXPECT_GT(static_cast<double>(full.peak_kb - full.baseline_kb) / 1024.0, 1.5 * 40.0);
}

TEST(FlattenBudget, EveryStageIsChecked) {
  // Budgets from tiny to ample: the refusal moves from the extraction to the later stages,
  // and a large enough budget lets the call through with the same result as none.
  const auto field = synthetic::example1(48);
  FlattenOptions o;
  o.iso = synthetic::example1_iso;
  const FlattenResult free_run = flatten(*field, o);
  std::string last_stage;
  int refusals = 0;
  for (std::uint64_t b = 4096; b < (1ull << 32); b *= 2) {
    o.max_bytes = b;
    try {
      const FlattenResult r = flatten(*field, o);
      EXPECT_EQ(r.uv, free_run.uv);
      break;
    } catch (const ResourceError& e) {
      ++refusals;
      const std::string m = e.what();
      EXPECT_NE(m.find("FlattenOptions::max_bytes"), std::string::npos) << m;
      last_stage = m.substr(0, m.find(": needs"));
    }
  }
  EXPECT_GE(refusals, 3);
  EXPECT_NE(last_stage.find("solver"), std::string::npos) << last_stage;
}

TEST(FlattenBudget, TheDirectSolverIsRefusedBeforeItStarts) {
  const auto field = synthetic::example1(48);
  FlattenOptions o;
  o.iso = synthetic::example1_iso;
  o.param.solver = SolverKind::Direct;
  EXPECT_EQ(flatten(*field, o).solve.solver, "direct");
  // Memory: a budget below the LU's estimate refuses it.
  o.max_bytes = 1;
  EXPECT_THROW(flatten(*field, o), ResourceError);
  // Time: an estimate above max_seconds refuses it too (it could not be stopped).
  o.max_bytes = 0;
  o.param.max_seconds = 1e-9;
  try {
    flatten(*field, o);
    ADD_FAILURE() << "the LU ran past max_seconds";
  } catch (const ResourceError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot be interrupted"), std::string::npos) << e.what();
  }
}

TEST(DisksBudget, TheChainIsRefusedAtEachStageAndAmpleIsTheSame) {
  // DisksOptions::max_bytes: from tiny to ample the refusal moves from the extraction to
  // the charts' parameterization; an ample budget gives the result of none.
  const auto field = synthetic::sphere(32, 11.0);
  DisksOptions o;
  const DisksResult free_run = flatten_disks(*field, synthetic::sphere_iso, o);
  std::set<std::string> stages;
  bool passed = false;
  for (std::uint64_t b = 4096; b < (1ull << 32); b *= 2) {
    o.max_bytes = b;
    try {
      const DisksResult r = flatten_disks(*field, synthetic::sphere_iso, o);
      ASSERT_EQ(r.charts.size(), free_run.charts.size());
      for (std::size_t c = 0; c < r.charts.size(); ++c)
        EXPECT_EQ(r.charts[c].uv, free_run.charts[c].uv) << c;
      passed = true;
      break;
    } catch (const ResourceError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("DisksOptions::max_bytes"), std::string::npos) << m;
      EXPECT_EQ(m.find("ParamOptions::"), std::string::npos) << m;
      stages.insert(m.substr(0, m.find(':')));
    }
  }
  EXPECT_TRUE(passed);
  EXPECT_TRUE(stages.count("extract")) << testing::PrintToString(stages);
  EXPECT_TRUE(stages.count("parameterize") || stages.count("solver"))
      << testing::PrintToString(stages);
}

}  // namespace
}  // namespace isoparam
