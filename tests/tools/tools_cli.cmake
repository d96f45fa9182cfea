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
if(NOT rows EQUAL 9 OR NOT header MATCHES "^scene,phase,samples,min_ms,p50_ms")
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
