#!/usr/bin/env bash
# The whole test suite on a fresh Debian machine: installs what it needs,
# builds (Release, -Wall -Wextra, warnings are errors), runs every test.
set -euo pipefail
cd "$(dirname "$0")/../.."
bash tools/setup/deps.sh
jobs=${DFP_JOBS:-2}

echo "== build (Release)"
cmake -S . -B build/release -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_COMPILE_WARNING_AS_ERROR=ON
cmake --build build/release -j"$jobs"
echo "== unit, golden and tool tests"
ctest --test-dir build/release --output-on-failure -j1
