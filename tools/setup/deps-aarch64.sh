#!/usr/bin/env bash
# The aarch64 cross build's packages (cmake --preset aarch64; the cross step
# of tools/setup/test.sh): Debian's cross compiler, qemu-user to run what it
# builds, and through multiarch the arm64 development packages of the
# libraries the build links (libxsimd-dev is header-only but its CMake package
# is per architecture). Run after tools/setup/deps.sh, which brings the
# architecture-independent ones (doctest, nlohmann-json) and the host's flatc.
#
# libyaml-cpp-dev:arm64 is not Multi-Arch: same: installing it would make apt
# remove the native libyaml-cpp-dev, and every native build on the machine
# would then fail to configure. So it is not installed: its files are
# unpacked into build/aarch64-deps (dpkg-deb -x), its library comes from
# libyaml-cpp0.7:arm64 (Multi-Arch: same, installed), and the toolchain file
# (cmake/toolchains/aarch64-linux-gnu.cmake) points find_package there.
# Idempotent; runs dpkg and apt-get only when something is missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
pkgs=(g++-aarch64-linux-gnu qemu-user
      libxsimd-dev:arm64 libflatbuffers-dev:arm64 libbenchmark-dev:arm64 libzip-dev:arm64 libyaml-cpp0.7:arm64)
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
# An earlier version of this script installed libyaml-cpp-dev:arm64; put the
# native one back if it did.
native="libyaml-cpp-dev:$(dpkg --print-architecture)"
if ! dpkg-query -W -f='${Status}' "$native" 2>/dev/null | grep -q "install ok installed"; then
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "$native"
fi
deps=build/aarch64-deps
config="$deps/usr/lib/aarch64-linux-gnu/cmake/yaml-cpp/yaml-cpp-config.cmake"
if [ ! -f "$config" ]; then
  tmp=$(mktemp -d)
  # (a machine whose arm64 package lists are missing or stale needs an update first)
  (cd "$tmp" && { apt-get download -qq libyaml-cpp-dev:arm64 2>/dev/null ||
                  { $SUDO apt-get update -qq && apt-get download -qq libyaml-cpp-dev:arm64; }; })
  mkdir -p "$deps"
  dpkg-deb -x "$tmp"/libyaml-cpp-dev_*_arm64.deb "$deps"
  rm -rf "$tmp"
  # The unpacked CMake package names its library beside itself; the library
  # is the installed libyaml-cpp0.7:arm64's.
  lib=$(dpkg -L libyaml-cpp0.7:arm64 | grep -E '/libyaml-cpp\.so\.[0-9.]+$' | sort | tail -1)
  ln -sf "$lib" "$deps/usr/lib/aarch64-linux-gnu/$(basename "$lib")"
  [ -f "$config" ] || { echo "deps-aarch64.sh: $config missing after unpacking libyaml-cpp-dev:arm64" >&2; exit 1; }
fi
