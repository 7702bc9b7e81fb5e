#!/usr/bin/env bash
# Installs every Debian 12 package tomsweep needs to build, test and run.
# Idempotent: packages already present are skipped; apt-get update runs only
# when something is missing. This is the project's only install step.
set -euo pipefail

PACKAGES=(
  build-essential cmake pkg-config git
  libeigen3-dev libspdlog-dev libfmt-dev libcli11-dev libtomlplusplus-dev
  nlohmann-json3-dev libsqlite3-dev sqlite3 libboost-math-dev
  libgtest-dev googletest libgmock-dev libbenchmark-dev
  libtorch-dev libopenblas0-openmp libopenblas-dev
  cyclonedds-dev cyclonedds-tools
  python3-torch
  iproute2 openssl nftables
  chromium libcpp-httplib-dev
  clang-format
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} package(s): ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# LibTorch's linear algebra goes through whichever libblas.so.3 is selected;
# the reference BLAS is several times slower, so prefer OpenBLAS (OpenMP build).
arch_dir=$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)
for alt in libblas.so.3 liblapack.so.3; do
  cand=$(update-alternatives --list "${alt}-${arch_dir}" 2>/dev/null | grep openblas-openmp | head -n1 || true)
  if [ -n "$cand" ]; then
    $SUDO update-alternatives --set "${alt}-${arch_dir}" "$cand" >/dev/null
  fi
done
echo "setup: all dependencies present"
