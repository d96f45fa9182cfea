#!/usr/bin/env bash
# Interleaved comparison: official PyTorch Flow Planner (run.py) against the
# C++ runtime's dfp-bench, alternating PyTorch 1T, C++ 1T, PyTorch 2T, C++ 2T
# for R rounds, `uptime` before each round. Optional external baseline: not
# called by CMake, ctest or tools/setup.
#
#   bash compare.sh BIN_DIR OUT_DIR [ROUNDS] [PLANS]
#
# BIN_DIR holds dfp-export and dfp-bench (copies, so a rebuild cannot change
# them mid-run); FP_UPSTREAM (default /tmp/fp_upstream) the upstream checkouts.
# DFP_BENCH_ARGS adds dfp-bench options (e.g. --no-pin); the environment
# (e.g. OMP_WAIT_POLICY=PASSIVE) reaches run.py's torch unchanged.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="$1"; out="$2"; rounds="${3:-3}"; plans="${4:-10}"
up="${FP_UPSTREAM:-/tmp/fp_upstream}"
mkdir -p "$out"
[ -f "$out/fp.dfp" ] || "$bin/dfp-export" --random --arch fp --seed 1 -o "$out/fp.dfp"
{ lscpu; /usr/bin/python3 -c 'import torch; print("torch", torch.__version__)'
  echo "OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-} DFP_BENCH_ARGS=${DFP_BENCH_ARGS:-}"; } > "$out/machine.txt"
for r in $(seq 1 "$rounds"); do
  echo "round $r: $(uptime)" | tee -a "$out/uptime.txt"
  for t in 1 2; do
    # A pthread OpenBLAS (libopenblas0-pthread) does not follow torch's thread
    # count: its own is set to the same (unless OPENBLAS_NUM_THREADS is given).
    OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-$t}" \
    /usr/bin/python3 "$here/run.py" --upstream "$up" --threads "$t" --plans "$plans" --warmup 3 \
      --json "$out/torch-r$r-t$t.json" > /dev/null
    echo "  after torch ${t}T: $(uptime)" | tee -a "$out/uptime.txt"
    "$bin/dfp-bench" --model "$out/fp.dfp" --runs 20 --warmup 3 --threads "$t" --json "$out/cpp-r$r-t$t.json" --quiet \
      ${DFP_BENCH_ARGS:-}
    echo "  after C++ ${t}T: $(uptime)" | tee -a "$out/uptime.txt"
  done
done
/usr/bin/python3 - "$out" "$rounds" <<'EOF'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
rows = {}
for t in (1, 2):
    tm = [json.load(open(f"{out}/torch-r{r}-t{t}.json"))["threads"][str(t)] for r in range(1, rounds + 1)]
    cp = [json.load(open(f"{out}/cpp-r{r}-t{t}.json")) for r in range(1, rounds + 1)]
    rows[t] = {
        "torch_median_ms_per_round": [x["median_ms"] for x in tm],
        "torch_p90_ms_per_round": [x["p90_ms"] for x in tm],
        "torch_median_ms": statistics.median(x["median_ms"] for x in tm),
        "torch_p90_ms": statistics.median(x["p90_ms"] for x in tm),
        "cpp_p50_ms_per_round": [c["phases"]["plan"]["p50_ms"] for c in cp],
        "cpp_p90_ms_per_round": [c["phases"]["plan"]["p90_ms"] for c in cp],
        "cpp_p50_ms": statistics.median(c["phases"]["plan"]["p50_ms"] for c in cp),
        "cpp_p90_ms": statistics.median(c["phases"]["plan"]["p90_ms"] for c in cp),
        "cpp_fma_peak_gflops_per_round": [c["meta"]["fma_peak_gflops"] for c in cp],
        "cpp_pinning": cp[0]["meta"]["pinning"], "cpp_isa": cp[0]["meta"]["isa"],
        "cpp_kernels": cp[0]["meta"]["kernels"],
    }
best = min(rows[t]["torch_median_ms"] for t in (1, 2))
s = {"rounds": rounds, "threads": rows, "best_torch_median_ms": best,
     "best_torch_over_cpp_2t": best / rows[2]["cpp_p50_ms"]}
json.dump(s, open(f"{out}/summary.json", "w"), indent=1)
print(json.dumps(s, indent=1))
EOF
