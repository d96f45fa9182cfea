#!/usr/bin/env bash
# Latency regression check of HEAD_REV against BASE_REV, as a CI job runs it:
# builds dfp-bench of both revisions in git worktrees, benchmarks the same
# model with each, and lets dfp-bench --compare decide.
#
#   tools/dfp-bench/regress.sh BASE_REV [HEAD_REV]     (HEAD_REV defaults to HEAD)
#
# Both revisions must contain tools/dfp-bench. Environment:
#   DFP_MODEL       model file to time (default: a random default-size DFP model, seed 1,
#                   written by the base revision's dfp-export)
#   DFP_BENCH_ARGS  more dfp-bench options for both runs (default "--runs 200 --warmup 20";
#                   e.g. "--runs 500 --scene typical.npz --threads 2")
#   DFP_THRESHOLD   allowed slow-down per phase (default 5%)
#   DFP_COMPARE_ARGS more options for the comparison only (e.g. "--gate plan --min-delta-ms 0.01")
#   DFP_REGRESS_DIR work directory (default build/regress): the worktrees and builds
#                   stay there and are reused, so the next run builds incrementally
#   DFP_JOBS        build parallelism (default 2)
# Writes base.json, head.json and compare.svg into the work directory.
# Exit status: dfp-bench's: 0 no regression, 1 regression, 2 error.
set -euo pipefail
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
repo=$(git rev-parse --show-toplevel)
work=${DFP_REGRESS_DIR:-$repo/build/regress}
mkdir -p "$work"
work=$(cd "$work" && pwd)
jobs=${DFP_JOBS:-2}
args=${DFP_BENCH_ARGS:---runs 200 --warmup 20}
threshold=${DFP_THRESHOLD:-5%}
compare_args=${DFP_COMPARE_ARGS:-}

# build SIDE REV: a worktree at REV in $work/SIDE-src, built in $work/SIDE-build.
build() {
  local side=$1 rev=$2 sha wt bd
  sha=$(git -C "$repo" rev-parse --verify "$rev^{commit}") || { echo "regress.sh: unknown revision $rev" >&2; exit 2; }
  wt=$work/$side-src
  bd=$work/$side-build
  if git -C "$wt" rev-parse --git-dir >/dev/null 2>&1; then
    git -C "$wt" checkout -q --detach --force "$sha"
  else
    rm -rf "$wt"
    git -C "$repo" worktree prune
    git -C "$repo" worktree add -q --detach "$wt" "$sha"
  fi
  if [ ! -f "$wt/tools/dfp-bench/main.cpp" ]; then
    echo "regress.sh: $rev ($sha) has no tools/dfp-bench" >&2
    exit 2
  fi
  echo "== $side: $rev = $(git -C "$wt" log -1 --format='%h %s')" >&2
  cmake -S "$wt" -B "$bd" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDFP_BUILD_TESTS=OFF -DDFP_BUILD_BENCH=OFF >/dev/null
  cmake --build "$bd" -j"$jobs" --target dfp-bench dfp-export >/dev/null
}

build base "$1"
build head "${2:-HEAD}"

model=${DFP_MODEL:-}
if [ -z "$model" ]; then
  model=$work/model.dfp
  "$work/base-build/tools/dfp-export" --random --arch dfp --seed 1 -o "$model" >/dev/null
fi

echo "== base run" >&2
# shellcheck disable=SC2086  # DFP_BENCH_ARGS is a list of options
"$work/base-build/tools/dfp-bench/dfp-bench" --model "$model" $args --json "$work/base.json" --quiet
echo "== head run and comparison" >&2
set +e
# shellcheck disable=SC2086
"$work/head-build/tools/dfp-bench/dfp-bench" --model "$model" $args --json "$work/head.json" --quiet \
  --compare "$work/base.json" --threshold "$threshold" --svg "$work/compare.svg" $compare_args
status=$?
set -e
echo "(reports: $work/base.json $work/head.json; picture: $work/compare.svg)" >&2
exit $status
