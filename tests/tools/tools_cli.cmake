# cmake -DBENCH=dfp-bench -DPLAN=dfp-plan -DMODEL=tiny.dfp -DWORK=dir -P tools_cli.cmake
# Runs the tools as a user would and checks exit codes and outputs.
include("${CMAKE_CURRENT_LIST_DIR}/cli.cmake")  # run(), expect_in()

set(P "${WORK}/pictures")
file(MAKE_DIRECTORY "${P}")

# A run: table on stdout, JSON, CSV, SVG; no progress bar (stderr is not a terminal).
run(0 "${BENCH}" --model "${MODEL}" --runs 6 --warmup 1 --threads 1 --deadline-ms 10000
      --json "${WORK}/run.json" --csv "${WORK}/run.csv" --svg "${P}/latency.svg")
foreach(s "scene worst-case: 6 plans after 1 warm-up" "denoiser_sum" "0 misses" "commit ")
  expect_in("${out}" "${s}")
endforeach()
if(err MATCHES "\\] +[0-9]+% [0-9]+/[0-9]+")
  message(FATAL_ERROR "stderr is not a terminal, yet dfp-bench drew a progress bar on it:\n${err}")
endif()
file(READ "${WORK}/run.json" json)
string(JSON schema GET "${json}" schema)
string(JSON n GET "${json}" phases plan samples)
string(JSON calls GET "${json}" phases denoiser samples)
string(JSON sig GET "${json}" meta signature)
if(NOT schema STREQUAL "dfp-bench/1" OR NOT n EQUAL 6 OR NOT calls EQUAL 66 OR NOT sig MATCHES "^dfp-D64-H2-E1-L1-")
  message(FATAL_ERROR "run.json: schema ${schema}, ${n} plan samples, ${calls} denoiser calls, signature ${sig}")
endif()
file(STRINGS "${WORK}/run.csv" csv)
list(LENGTH csv rows)
list(GET csv 0 header)
if(NOT rows EQUAL 10 OR NOT header MATCHES "^scene,phase,samples,min_ms,p50_ms")
  message(FATAL_ERROR "run.csv: ${rows} lines, header ${header}")
endif()

# The gate against itself passes, and stored reports compare without a model.
run(0 "${BENCH}" --report "${WORK}/run.json" --compare "${WORK}/run.json" --threshold 5%
      --svg "${P}/latency-compare.svg")
expect_in("${out}" "no regression beyond the threshold")

# A baseline that ran 2 denoiser calls per plan against a head that runs 11:
# denoiser_sum is several times slower, a regression: exit 1.
run(0 "${BENCH}" --model "${MODEL}" --runs 8 --warmup 1 --threads 1 --steps 1 --json "${WORK}/few-steps.json" --quiet)
run(1 "${BENCH}" --model "${MODEL}" --runs 8 --warmup 1 --threads 1 --steps 10 --quiet
      --compare "${WORK}/few-steps.json" --threshold 5%)
expect_in("${out}" "REGRESSION")

# Usage errors: exit 2.
run(2 "${BENCH}" --model "${MODEL}" --runs 0)
run(2 "${BENCH}" --model "${MODEL}" --bogus 1)
run(2 "${BENCH}" --report "${WORK}/missing.json" --compare "${WORK}/run.json")
run(2 "${BENCH}" --model "${MODEL}" --runs 2 --threshold five)

# dfp-plan's picture, with both CFG branches; the old options still work.
run(0 "${PLAN}" --model "${MODEL}" --worst-case --threads 1 --quiet --svg "${P}/plan.svg" --branches
      --json "${WORK}/plan.json")
run(0 "${PLAN}" --model "${MODEL}" --worst-case --threads 1 --quiet --svg "${P}/plan-single.svg")
run(2 "${PLAN}" --model "${MODEL}" --worst-case --branches)
file(READ "${WORK}/plan.json" pj)
string(JSON npoints LENGTH "${pj}" trajectory)
if(NOT npoints EQUAL 80)
  message(FATAL_ERROR "plan.json: ${npoints} trajectory points")
endif()

# dfp-plan plans one scene: a second --scene is an error that points to dfp-batch.
run(2 "${PLAN}" --model "${MODEL}" --scene a.npz --scene b.npz)
expect_in("${err}" "dfp-batch plans many")
run(0 "${PLAN}" --model "${MODEL}" --worst-case --threads 1 --quiet --repeat 5)
expect_in("${out}" "latency over 5 plans")

# The gate's command line: thresholds with their % sign, finite; named errors
# for bad reports; different models refused unless asked for.
run(2 "${BENCH}" --report "${WORK}/run.json" --compare "${WORK}/run.json" --threshold 0.05)
expect_in("${err}" "write the threshold as a percentage with its % sign")
foreach(bad inf% nan% -5%)
  run(2 "${BENCH}" --report "${WORK}/run.json" --compare "${WORK}/run.json" --threshold ${bad})
  expect_in("${err}" "expects a number in 0 .. 1000")
endforeach()
run(2 "${BENCH}" --report "${WORK}/run.json" --compare "${WORK}/run.json" --gate plan:p101)
expect_in("${err}" "unknown statistic 'p101'")
string(JSON empty SET "${json}" phases plan samples_ms "[]")
file(WRITE "${WORK}/empty.json" "${empty}")
run(2 "${BENCH}" --report "${WORK}/run.json" --compare "${WORK}/empty.json")
expect_in("${err}" "empty.json: scene 'worst-case': phase 'plan': 'samples_ms' is empty")
string(JSON negative SET "${json}" phases encoder samples_ms 0 "-1")
file(WRITE "${WORK}/negative.json" "${negative}")
run(2 "${BENCH}" --report "${WORK}/run.json" --compare "${WORK}/negative.json")
expect_in("${err}" "samples_ms[0] = -1: expected a finite time >= 0 ms")
string(JSON other SET "${json}" meta signature "\"dfp-other\"")
file(WRITE "${WORK}/other.json" "${other}")
run(2 "${BENCH}" --report "${WORK}/run.json" --compare "${WORK}/other.json")
expect_in("${err}" "not comparable: different models: base dfp-other, head dfp-D64")
run(0 "${BENCH}" --report "${WORK}/run.json" --compare "${WORK}/other.json" --allow-mismatch --threshold 900%
      --tail-threshold 900%)

# Interleaved A/A: both sides children of this dfp-bench, blocks recorded and
# paired, the verdict as JSON and Markdown. The gate is set wide: this checks
# the plumbing, not the machine's noise.
run(0 "${BENCH}" --ab --model "${MODEL}" --runs 20 --block-runs 5 --warmup 1 --threads 1 --deadline-ms 10000
      --json "${WORK}/ab-head.json" --base-json "${WORK}/ab-base.json" --verdict-json "${WORK}/ab-verdict.json"
      --markdown "${WORK}/ab.md" --svg "${P}/latency-ab.svg" --gate plan:p50=900% --quiet)
expect_in("${out}" "paired block bootstrap")
file(READ "${WORK}/ab-head.json" abh)
file(READ "${WORK}/ab-base.json" abb)
string(JSON side GET "${abh}" meta interleave side)
string(JSON hid GET "${abh}" meta interleave id)
string(JSON bid GET "${abb}" meta interleave id)
string(JSON nblocks LENGTH "${abh}" blocks)
string(JSON nplans GET "${abb}" phases plan samples)
if(NOT side STREQUAL "head" OR NOT hid STREQUAL bid OR NOT nblocks EQUAL 4 OR NOT nplans EQUAL 20)
  message(FATAL_ERROR "--ab reports: side ${side}, ids ${hid} / ${bid}, ${nblocks} blocks, ${nplans} base plans")
endif()
file(READ "${WORK}/ab-verdict.json" verdict)
string(JSON schema GET "${verdict}" schema)
string(JSON v GET "${verdict}" verdict)
string(JSON paired GET "${verdict}" paired)
if(NOT schema STREQUAL "dfp-bench-verdict/1" OR NOT v STREQUAL "pass" OR NOT paired)
  message(FATAL_ERROR "ab-verdict.json: ${schema} ${v} paired=${paired}")
endif()
file(READ "${WORK}/ab.md" md)
expect_in("${md}" "### dfp-bench latency gate: pass")
expect_in("${md}" "| worst-case | plan | p50 |")
run(2 "${BENCH}" --ab --model "${MODEL}" --runs 4 --block-runs 2 --threads 1 --base-bin "${WORK}/no-such-dfp-bench")
expect_in("${err}" "base (${WORK}/no-such-dfp-bench): cannot run")
run(2 "${BENCH}" --ab --model "${MODEL}" --runs 5 --block-runs 2)
expect_in("${err}" "must be a multiple of --block-runs")
run(2 "${BENCH}" --model "${MODEL}" --base-model "${MODEL}")
expect_in("${err}" "--base-model needs --ab")

# --guide and --candidates: the guidance phase is recorded; each timed plan is
# plan_candidates(K), its denoiser calls one plan's, each covering the candidates.
run(0 "${BENCH}" --model "${MODEL}" --runs 3 --warmup 1 --threads 1 --guide centerline:weight=1 --candidates 2
      --json "${WORK}/guided-run.json" --quiet)
file(READ "${WORK}/guided-run.json" gjson)
string(JSON gn GET "${gjson}" phases guidance samples)
string(JSON gp GET "${gjson}" phases guidance p50_ms)
string(JSON gcalls GET "${gjson}" phases denoiser samples)
if(NOT gn EQUAL 3 OR NOT gp GREATER 0 OR NOT gcalls EQUAL 33)
  message(FATAL_ERROR "dfp-bench --guide --candidates: ${gn} guidance samples, p50 ${gp} ms, ${gcalls} denoiser samples")
endif()
run(2 "${BENCH}" --model "${MODEL}" --runs 3 --guide stop)
expect_in("${err}" "option --guide: guidance 'stop': missing parameter 'decel'")
