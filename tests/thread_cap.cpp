// Linked into every test executable. ISOPARAM_TEST_MAX_THREADS=N caps TBB at N threads for
// the whole test process. The ThreadSanitizer job (tools/ci/sanitizers.sh) sets 1: Debian's
// libtbb is not instrumented, so TSan cannot see the synchronization inside TBB's scheduler
// and reports every hand-off between a TBB worker and the calling thread (a parallel_pipeline's
// tokens, a parallel_for's results read after the join) as a race. With one thread per
// caller what TSan checks is what a server risks: the callers' own threads against each other
// through shared state.
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdlib>
#include <optional>

namespace {

std::optional<tbb::global_control> cap_from_environment() {
  std::optional<tbb::global_control> c;
  if (const char* s = std::getenv("ISOPARAM_TEST_MAX_THREADS"))
    c.emplace(tbb::global_control::max_allowed_parallelism,
              static_cast<std::size_t>(std::max(1, std::atoi(s))));
  return c;
}

const std::optional<tbb::global_control> cap = cap_from_environment();

}  // namespace
