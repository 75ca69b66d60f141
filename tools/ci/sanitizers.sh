#!/usr/bin/env bash
# The sanitizer jobs (.ci/run calls this after the Release build, its tests and the
# distributed job; times in docs/server.md):
#  1. AddressSanitizer + UndefinedBehaviorSanitizer: the whole test suite except the
#     install/server tests (label "install": they build their own trees against the
#     installed package, which is the Release job's business), the tests over the real
#     CT/MRI volumes (label "realdata": under ASan they would take most of CI's time) and
#     the peak-RSS test (label "rss": ASan's shadow memory is resident too). The Python
#     module is not built (an instrumented extension needs libasan preloaded into python).
#     LeakSanitizer ignores the caches of fontconfig/Cairo (tools/ci/lsan.supp) only.
#  2. ThreadSanitizer: the concurrency tests (8 flatten() calls at once from std::threads on
#     shared and own inputs) and the util tests (the progress hook from many threads). Debian's libtbb is not
#     instrumented, so TSan cannot see the synchronization inside TBB's scheduler; the run
#     limits TBB to one thread per caller (ISOPARAM_TEST_MAX_THREADS=1, tests/thread_cap.cpp:
#     in every test process), which leaves the
#     races that matter for a server, between the callers' threads through shared state.
# Usage: tools/ci/sanitizers.sh [asan|tsan|all] (default all); JOBS=N parallel jobs (2).
set -euo pipefail
cd "$(dirname "$0")/../.."
what="${1:-all}"
jobs="${JOBS:-2}"
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi

if [[ "$what" == asan || "$what" == all ]]; then
  start=$(date +%s)
  cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DISOPARAM_WERROR=ON \
    -DISOPARAM_SANITIZE=ON -DISOPARAM_BUILD_BENCH=OFF -DISOPARAM_BUILD_PYTHON=OFF \
    "${launcher[@]}"
  cmake --build build-asan -j"$jobs"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=1 \
  LSAN_OPTIONS="suppressions=$PWD/tools/ci/lsan.supp:print_suppressions=0" \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ISOPARAM_TEST_TIME_SCALE=20 \
    ctest --test-dir build-asan -j"$jobs" --output-on-failure -LE 'install|realdata|rss'
  echo "sanitizers: asan+ubsan took $(( $(date +%s) - start )) s"
fi

if [[ "$what" == tsan || "$what" == all ]]; then
  start=$(date +%s)
  cmake -S . -B build-tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DISOPARAM_WERROR=ON \
    -DISOPARAM_SANITIZE_THREAD=ON -DISOPARAM_BUILD_BENCH=OFF -DISOPARAM_BUILD_TOOLS=OFF \
    -DISOPARAM_BUILD_PYTHON=OFF "${launcher[@]}"
  cmake --build build-tsan -j"$jobs" --target concurrency_tests util_tests
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 ISOPARAM_TEST_MAX_THREADS=1 \
  ISOPARAM_TEST_TIME_SCALE=20 \
    ctest --test-dir build-tsan -j"$jobs" --output-on-failure -R '^(concurrency|util)\.' -LE realdata
  echo "sanitizers: tsan took $(( $(date +%s) - start )) s"
fi
