#!/usr/bin/env bash
# The distributed job (.ci/run calls it after the Release build's tests, with BUILD_DIR=build:
# that tree is reconfigured with the option, so only what MPI changes is rebuilt):
# a build tree with -DISOPARAM_MPI=ON (Open MPI and hypre from Debian: tools/install-deps.sh
# installs libopenmpi-dev, openmpi-bin and libhypre-dev), where only the library, the CLI
# and the distributed tests are built, and the distributed tests are run: the extraction
# and the flatten under mpiexec with 1, 2, 3 and 4 ranks (oversubscribed), and
# `mpiexec -n 2|3 isoparam flatten` against the one-process flatten (ctest label
# "distributed"; tests/distributed/CMakeLists.txt sets the Open MPI variables for root and
# containers).
# Usage: tools/ci/mpi.sh; JOBS=N parallel jobs (2); BUILD_DIR (build-mpi).
# Measured on the 2-core VM (loaded by other builds): 60 s with a warm ccache (20 s of it the
# tests); without ccache the build reached 23 of its 85 steps in 4 minutes (stopped there:
# about 15 minutes in all).
set -euo pipefail
cd "$(dirname "$0")/../.."
jobs="${JOBS:-2}"
dir="${BUILD_DIR:-build-mpi}"
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
start=$(date +%s)
cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release -DISOPARAM_WERROR=ON \
  -DISOPARAM_MPI=ON -DISOPARAM_BUILD_BENCH=OFF -DISOPARAM_BUILD_PYTHON=OFF "${launcher[@]}"
cmake --build "$dir" -j"$jobs" --target isoparam_cli distributed_tests mpirun_signal_tests
ctest --test-dir "$dir" -j"$jobs" --output-on-failure -L distributed
echo "mpi: configure, build and the distributed tests took $(( $(date +%s) - start )) s"
