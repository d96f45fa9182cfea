#!/usr/bin/env bash
# The main job on a fresh Debian machine: install, build, plan a held-out
# scene with the trained demo model (examples/models/dfp_demo: synthetic
# scenes, a demo, not a driving model), print its trajectory and draw it;
# then make the default-size model (random weights unless DFP_ARGS and
# DFP_WEIGHTS name a checkpoint), plan the bundled example scene, print the
# trajectory and a latency summary, then the benchmark of the full plan.
set -euo pipefail
cd "$(dirname "$0")/../.."
bash tools/setup/deps.sh
demo=examples/models/dfp_demo
# Only what this job runs (build/main, beside the test suite's build/release):
# no tests, no benchmarks, and generated kernel sets for the two sizes it
# plans, the demo model's and the default DFP size, on the ISA paths this
# target builds (DFP_KERNEL_MODELS names a checkpoint's args.json too).
kernel_models="args=$PWD/$demo/args.json;sizes=arch=dfp"
if [ -n "${DFP_ARGS:-}" ]; then kernel_models="$kernel_models;args=$(realpath "$DFP_ARGS")"; fi
cmake -S . -B build/main -G Ninja -DCMAKE_BUILD_TYPE=Release -DDFP_BUILD_TESTS=OFF -DDFP_BUILD_BENCH=OFF \
  -DDFP_KERNEL_DEFAULT_SIZES=OFF -DDFP_KERNEL_TEST_SIZES=OFF -DDFP_KERNEL_BF16=OFF "-DDFP_KERNEL_MODELS=$kernel_models"
cmake --build build/main -j"${DFP_JOBS:-2}" --target dfp-export dfp-inspect dfp-plan dfp-bench
B=build/main/tools
echo "== demo model: a small DFP trained on synthetic lane-following scenes (not a driving model; $demo/README.md)"
$B/dfp-export --args $demo/args.json --weights $demo/model.safetensors -o build/main/dfp_demo.dfp
echo "== held-out scene $demo/scene_1.npz (left curve, traffic), the reference's noise tape"
echo "   (it follows the route lane with ~0.5 m jitter; ADE 4.7 m, FDE 10.2 m against the scene's future: metrics.json)"
$B/dfp-plan --model build/main/dfp_demo.dfp --scene $demo/scene_1.npz --noise $demo/noise.npz \
  --svg build/main/demo_plan.svg --branches
echo "wrote build/main/demo_plan.svg (the scene, the plan and both CFG branches; docs/demo_plan.svg is this picture)"
model=build/main/default.dfp
if [ -n "${DFP_ARGS:-}" ] && [ -n "${DFP_WEIGHTS:-}" ]; then
  $B/dfp-export --args "$DFP_ARGS" --weights "$DFP_WEIGHTS" -o "$model"
else
  echo "== default-size model (random weights: the plan is nonsense, the timing is real)"
  $B/dfp-export --random --arch dfp --seed 1 -o "$model"
fi
# sed, not head: head would close the pipe early and, with pipefail, the
# SIGPIPE dfp-inspect gets would end the job.
$B/dfp-inspect "$model" | sed -n "1,12p"
echo "== example scene (every slot valid: the worst case)"
$B/dfp-plan --model "$model" --worst-case --repeat 100
echo "== benchmark: latency per phase over 200 plans (worst case)"
build/main/tools/dfp-bench/dfp-bench --model "$model" --runs 200 --warmup 10
