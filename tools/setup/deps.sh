#!/usr/bin/env bash
# Installs the Debian packages the build, the tests and the tools need.
# Idempotent; runs apt-get only when something is missing.
set -euo pipefail
pkgs=(cmake ninja-build g++ pkg-config git
      libxsimd-dev libflatbuffers-dev flatbuffers-compiler doctest-dev libbenchmark-dev
      libzip-dev nlohmann-json3-dev libxxhash-dev "libyaml-cpp-dev:$(dpkg --print-architecture)"
      clang libclang-rt-14-dev)
# libyaml-cpp-dev is not Multi-Arch: same; naming the native architecture
# makes this script put it back if an :arm64 one replaced it (deps-aarch64.sh
# no longer installs that one: it unpacks it into build/aarch64-deps).
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
