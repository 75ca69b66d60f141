#!/usr/bin/env bash
# Installs the build and test dependencies of isoparam from Debian's packages.
# Idempotent: packages already present are left alone. Needs root (or sudo).
set -euo pipefail
pkgs=(
  build-essential cmake ninja-build pkg-config
  libtbb-dev libeigen3-dev libopenvdb-dev
  libniftiio-dev libznz-dev libnifti2-dev
  nlohmann-json3-dev libfmt-dev libcli11-dev libpng-dev libtiff-dev zlib1g-dev
  libcairo2-dev fonts-dejavu-core
  libbenchmark-dev libgtest-dev libgmock-dev
  libboost-iostreams-dev libblosc-dev
  libcgal-dev
  clang lld libclang-rt-14-dev
  pybind11-dev python3-dev python3-numpy python3-pytest
  libhypre-dev libopenmpi-dev openmpi-bin  # multigrid_bench's BoomerAMG peer (optional)
)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
