#!/usr/bin/env bash
# Latency regression check of HEAD_REV against BASE_REV, as a CI job runs it:
# builds dfp-bench of both revisions in git worktrees, then runs the two
# builds interleaved in blocks in the same minutes (dfp-bench --ab) on the
# same model, and lets the gate decide.
#
#   tools/dfp-bench/regress.sh BASE_REV [HEAD_REV]     (HEAD_REV defaults to HEAD)
#   DFP_AA=1 tools/dfp-bench/regress.sh HEAD            (A/A: HEAD against itself, the noise floor)
#
# Both revisions must contain tools/dfp-bench. Environment:
#   DFP_MODEL       model file to time (default: a random default-size DFP model, seed 1,
#                   written by the base revision's dfp-export)
#   DFP_BENCH_ARGS  more dfp-bench options for both sides (default "--runs 200 --warmup 20";
#                   with --ab, --runs is per side and a multiple of --block-runs, default 10)
#   DFP_THRESHOLD   allowed slow-down of a median (default 5%)
#   DFP_COMPARE_ARGS more options for the gate (e.g. "--gate plan:p50,p99 --deadline-ms 50")
#   DFP_AB          1 (default): interleaved; 0: base then head, compared afterwards (also
#                   used when the base's dfp-bench has no --ab)
#   DFP_REGRESS_DIR work directory (default build/regress): the worktrees and builds
#                   stay there and are reused, so the next run builds incrementally
#   DFP_JOBS        build parallelism (default 2)
# Writes base.json, head.json, verdict.json, verdict.md (a summary to post) and
# compare.svg into the work directory, and prints the steps as they go.
# Exit status: dfp-bench's: 0 no regression, 1 regression, 2 error, 3 inconclusive.
set -euo pipefail
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//' >&2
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
ab=${DFP_AB:-1}
aa=${DFP_AA:-0}
start=$SECONDS

say() { echo "== [$((SECONDS - start)) s] $*" >&2; }

# The build's progress on one line of a terminal; every 10 % of it otherwise.
progress() {
  local side=$1 line last=-1 pct
  while IFS= read -r line; do
    if [[ $line =~ ^\[([0-9]+)/([0-9]+)\] ]]; then
      pct=$((100 * BASH_REMATCH[1] / BASH_REMATCH[2]))
      if [ -t 2 ]; then
        printf '\r   building %s: %3d%% (%s/%s)' "$side" "$pct" "${BASH_REMATCH[1]}" "${BASH_REMATCH[2]}" >&2
      elif [ $((pct / 10)) -ne $((last / 10)) ]; then
        echo "   building $side: $pct % (${BASH_REMATCH[1]}/${BASH_REMATCH[2]})" >&2
      fi
      last=$pct
    fi
  done
  if [ -t 2 ]; then printf '\r%60s\r' '' >&2; fi
}

# build SIDE REV: a worktree at REV in $work/SIDE-src, built in $work/SIDE-build.
build() {
  local side=$1 rev=$2 sha wt bd log
  sha=$(git -C "$repo" rev-parse --verify "$rev^{commit}") || { echo "regress.sh: unknown revision $rev" >&2; exit 2; }
  wt=$work/$side-src
  bd=$work/$side-build
  log=$work/$side-build.log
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
  say "$side: $rev = $(git -C "$wt" log -1 --format='%h %s' | cut -c1-100); configuring and building in $bd (log: $log)"
  if ! { cmake -S "$wt" -B "$bd" -G Ninja -DCMAKE_BUILD_TYPE=Release -DDFP_BUILD_TESTS=OFF -DDFP_BUILD_BENCH=OFF &&
         cmake --build "$bd" -j"$jobs" --target dfp-bench dfp-export; } >> "$log" 2>&1 < /dev/null; then
    echo "regress.sh: building $side failed; the end of $log:" >&2
    tail -30 "$log" >&2
    exit 2
  fi
}

# Runs the build in the background, following its log for the progress line.
build_with_progress() {
  local side=$1 rev=$2 log=$work/$1-build.log
  : > "$log"
  build "$side" "$rev" &
  local pid=$!
  tail -n +1 -f "$log" --pid "$pid" 2>/dev/null | progress "$side"
  wait "$pid"
}

if [ "$aa" = 1 ]; then
  build_with_progress head "${2:-$1}"
  base_bench=$work/head-build/tools/dfp-bench/dfp-bench
  base_export=$work/head-build/tools/dfp-export
else
  build_with_progress base "$1"
  build_with_progress head "${2:-HEAD}"
  base_bench=$work/base-build/tools/dfp-bench/dfp-bench
  base_export=$work/base-build/tools/dfp-export
fi
head_bench=$work/head-build/tools/dfp-bench/dfp-bench

model=${DFP_MODEL:-}
if [ -z "$model" ]; then
  model=$work/model.dfp
  say "writing a random default-size DFP model: $model"
  "$base_export" --random --arch dfp --seed 1 -o "$model" >/dev/null
fi

outputs=(--verdict-json "$work/verdict.json" --markdown "$work/verdict.md" --svg "$work/compare.svg")
set +e
if [ "$ab" = 1 ] && "$base_bench" --help 2>/dev/null | grep -q -- '--ab '; then
  say "base and head interleaved in blocks (dfp-bench --ab $args); a progress bar follows on a terminal"
  # shellcheck disable=SC2086  # DFP_BENCH_ARGS and DFP_COMPARE_ARGS are lists of options
  "$head_bench" --ab --base-bin "$base_bench" --model "$model" $args --json "$work/head.json" \
    --base-json "$work/base.json" --quiet --threshold "$threshold" "${outputs[@]}" $compare_args
  status=$?
else
  [ "$ab" = 1 ] && say "the base's dfp-bench has no --ab: running base, then head (drift between the runs is not seen)"
  say "base run"
  # shellcheck disable=SC2086
  "$base_bench" --model "$model" $args --json "$work/base.json" --quiet
  status=$?
  if [ $status -eq 0 ]; then
    say "head run and comparison"
    # shellcheck disable=SC2086
    "$head_bench" --model "$model" $args --json "$work/head.json" --quiet --compare "$work/base.json" \
      --threshold "$threshold" "${outputs[@]}" $compare_args
    status=$?
  fi
fi
set -e
say "done, exit status $status (reports: $work/base.json $work/head.json; verdict: $work/verdict.json," \
    "$work/verdict.md; picture: $work/compare.svg)"
exit $status
