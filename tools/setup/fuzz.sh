#!/usr/bin/env bash
# Fuzzes every parser and the C API's scene path: builds the libFuzzer
# targets (cmake --preset fuzz: clang, ASan + UBSan, build/fuzz) and runs each
# for DFP_FUZZ_SECONDS (default 35), DFP_JOBS (default 2) at a time, from the committed seeds in tests/fuzz/corpus/<target>/ (and
# what earlier runs found, in build/fuzz/corpus/<target>/, where new inputs
# go: never into the source tree).
#
# Fails if any target crashes, trips a sanitizer, leaks, exceeds the memory
# limits (-rss_limit_mb for the process, -malloc_limit_mb for one allocation:
# the readers' budget is 16 MiB, so a memory bomb is a failure) or hangs on
# one input (-timeout). The input is left in
# build/fuzz/findings/<target>/ (crash-*, leak-*, oom-*, timeout-*): fix the
# bug, copy the input into tests/fuzz/regressions/<target>/ (the replay test
# in tests/reliability/ runs it in every build) and say so in the commit.
#
#   DFP_FUZZ_SECONDS=600 DFP_FUZZ_TARGETS="pth npz_scene" tools/setup/fuzz.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
secs=${DFP_FUZZ_SECONDS:-35}
read -r -a targets <<<"${DFP_FUZZ_TARGETS:-model_file pth safetensors args_json npz_scene c_scene fp_config}"
jobs=${DFP_JOBS:-2}
rss_mb=${DFP_FUZZ_RSS_MB:-1024}      # the process, ASan's shadow and quarantine included
malloc_mb=${DFP_FUZZ_MALLOC_MB:-128}  # one allocation

# The fuzz build configures the whole project with clang, whose OpenMP
# runtime is libomp (the fuzzers themselves use no OpenMP).
if ! dpkg-query -W -f='${Status}' libomp-dev 2>/dev/null | grep -q "install ok installed"; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends libomp-dev
fi

cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j"$jobs"
B=build/fuzz/tests/fuzz

# One target: fuzz it, write its row of the table to build/fuzz/result_<t>.
fuzz_one() {
  local t=$1 max_len work findings log start rc execs cov corp result
  max_len=$("$B/dfp-fuzz-seeds" --max-len "$t")
  work=build/fuzz/corpus/$t
  findings=build/fuzz/findings/$t
  log=build/fuzz/fuzz_$t.log
  rm -rf "$findings"  # only this run's inputs: a failure lists them
  mkdir -p "$work" "$findings"
  # The regressions are not fuzzed from (some are deliberately slow bombs):
  # the replay test runs them in the gcc and asan-ubsan builds.
  local dirs=("$work" "tests/fuzz/corpus/$t")
  start=$SECONDS
  rc=0
  "$B/fuzz_$t" -max_total_time="$secs" -max_len="$max_len" -rss_limit_mb="$rss_mb" -malloc_limit_mb="$malloc_mb" \
    -timeout=25 -print_final_stats=1 -artifact_prefix="$findings/" "${dirs[@]}" >"$log" 2>&1 || rc=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2 || true)
  corp=$(find "$work" -type f | wc -l)
  if [ "$rc" -eq 0 ]; then
    result=ok
  else
    result="FAILED (exit $rc): $(ls "$findings" | sed -n 1,3p | tr '\n' ' ')"
  fi
  printf '%-12s %8s %10s %6s %6s  %s\n' "$t" $((SECONDS - start)) "${execs:-?}" "${cov:-?}" "$corp" "$result" \
    >"build/fuzz/result_$t"
}

# libFuzzer runs one thread: DFP_JOBS targets at a time, each on a core for
# its whole DFP_FUZZ_SECONDS (the same executions as one after the other on
# an otherwise idle machine, in less wall time).
running=0
for t in "${targets[@]}"; do
  rm -f "build/fuzz/result_$t"
  if ((running >= jobs)); then
    wait -n || true
    running=$((running - 1))
  fi
  fuzz_one "$t" &
  running=$((running + 1))
done
wait || true

failed=()
printf '%-12s %8s %10s %6s %6s  %s\n' target seconds executions cov corpus result
for t in "${targets[@]}"; do
  if [ -f "build/fuzz/result_$t" ]; then
    cat "build/fuzz/result_$t"
    grep -q ' ok$' "build/fuzz/result_$t" || failed+=("$t")
  else
    printf '%-12s %s\n' "$t" "FAILED: no result (the script itself failed)"
    failed+=("$t")
  fi
done

if ((${#failed[@]})); then
  for t in "${failed[@]}"; do
    echo "---- fuzz_$t (build/fuzz/fuzz_$t.log, inputs in build/fuzz/findings/$t/)"
    grep -E -A25 '^==[0-9]+==ERROR|runtime error|deadly signal|Timeout|out-of-memory|terminate called' \
      "build/fuzz/fuzz_$t.log" 2>&1 | sed -n 1,60p || true  # sed, not head: no SIGPIPE under pipefail
  done
  echo "fuzz: ${#failed[@]} target(s) failed: ${failed[*]}"
  exit 1
fi
echo "fuzz: every target ran ${secs} s without a crash"
