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

# --- Reliability (docs/reliability.md): sanitizers, fuzzing, soak. ---
timings=("deps + release build + tests: $SECONDS s")
step_name=""
step_start=$SECONDS
end_step() {
  if [ -n "$step_name" ]; then timings+=("$step_name: $((SECONDS - step_start)) s"); fi
  step_name=""
}
step() {  # step "header": ends the previous step's timing, prints the header
  end_step
  step_name=$1
  step_start=$SECONDS
  echo "== $1"
}
print_timings() {
  end_step
  echo "== step timings"
  printf '  %s\n' "${timings[@]}"
  echo "  total: $SECONDS s"
}
trap print_timings EXIT

step "build (asan-ubsan preset: gcc -fsanitize=address,undefined, -O1 -g1, build/asan)"
cmake --preset asan-ubsan >/dev/null
cmake --build --preset asan-ubsan -j"$jobs"
step "unit, golden and tool tests under ASan + UBSan"
ctest --preset asan-ubsan
step "build (tsan preset: gcc -fsanitize=thread, -O1 -g1, build/tsan; the tests that run 2 threads)"
cmake --preset tsan >/dev/null
cmake --build --preset tsan -j"$jobs"
step "thread team, golden/determinism, generated-block and dfp-batch tests under TSan"
ctest --preset tsan
step "fuzz every parser and the C API scene path (libFuzzer, ${DFP_FUZZ_SECONDS:-35} s each)"
bash tools/setup/fuzz.sh
step "soak (quick: tiny random model, ~25 s)"
soak_model=build/release/soak-tiny.dfp
build/release/tools/dfp-export --random --hidden_dim 16 --num_heads 2 --encoder_depth 1 --decoder_depth 1 \
  --agent_num 2 --lane_num 2 --route_num 1 --static_objects_num 1 -o "$soak_model"
build/release/bench/soak/dfp-soak --model "$soak_model" --quick
# --- aarch64 (README, "aarch64"): cross build, the NEON path under qemu-user. ---
step "aarch64: packages (cross compiler, qemu-user, :arm64 libraries) and cross build (aarch64 preset, build/aarch64)"
bash tools/setup/deps-aarch64.sh
# The golden and odd sizes' generated sets only (what the emulated tests run):
# the default sizes' NEON sets, for the board benchmarks, are the preset's
# default and outside the CI budget.
cmake --preset aarch64 -DDFP_KERNEL_DEFAULT_SIZES=OFF >/dev/null
cmake --build --preset aarch64 -j"$jobs"
step "aarch64 under qemu-user: kernel tests (NEON, scalar, BFDOT, FMLAL), golden cases, 1 vs 2 threads, bf16/fp16 plans, C API"
ctest --preset aarch64
