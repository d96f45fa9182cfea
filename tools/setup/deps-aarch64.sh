#!/usr/bin/env bash
# The aarch64 cross build's packages (cmake --preset aarch64; the cross step
# of tools/setup/test.sh): Debian's cross compiler, qemu-user to run what it
# builds, and through multiarch the arm64 development packages of the
# libraries the build links (libxsimd-dev is header-only but its CMake package
# is per architecture). Run after tools/setup/deps.sh, which brings the
# architecture-independent ones (doctest, nlohmann-json) and the host's flatc.
# libyaml-cpp-dev:arm64 cannot be installed beside the native one (it is
# not Multi-Arch: same): apt replaces it, so the native builds that need it
# (the fuzz preset, a reconfigure of build/release) run before this script,
# and deps.sh reinstalls the native one the next time it runs.
# Idempotent; runs dpkg and apt-get only when something is missing.
set -euo pipefail
pkgs=(g++-aarch64-linux-gnu qemu-user
      libxsimd-dev:arm64 libflatbuffers-dev:arm64 libbenchmark-dev:arm64 libzip-dev:arm64 libyaml-cpp-dev:arm64)
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
if ! dpkg --print-foreign-architectures | grep -qx arm64; then
  $SUDO dpkg --add-architecture arm64  # the :arm64 packages below are then missing: apt-get update runs
fi
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
