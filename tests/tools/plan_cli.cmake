# cmake -DPLAN=dfp-plan -DEXPORT=dfp-export -DMODEL=tiny.dfp -DDATA=tests/data -DWORK=dir -P plan_cli.cmake
# dfp-plan as a user meets it: JSON on stdout with units, sampler settings,
# signature and timing, shortest float forms, DP neighbours by agent slot,
# warnings for options that do not apply, files that are not model files,
# unknown scene keys, a DFP_ISA the CPU cannot run, and the README's
# picture example as written.
include("${CMAKE_CURRENT_LIST_DIR}/cli.cmake")
function(expect_not_in text what)
  string(FIND "${text}" "${what}" at)
  if(NOT at EQUAL -1)
    message(FATAL_ERROR "did not expect '${what}' in:\n${text}")
  endif()
endfunction()

# --json -: the document alone on stdout, the text on stderr.
run(0 "${PLAN}" --model "${MODEL}" --worst-case --threads 1 --seed 5 --steps 30 --json -)
expect_in("${err}" "dfp plan, 80 points")
string(JSON arch GET "${out}" architecture)
string(JSON sig GET "${out}" signature)
string(JSON steps GET "${out}" sampler steps)
string(JSON w GET "${out}" sampler cfg_weight)
string(JSON seed GET "${out}" sampler seed)
string(JSON noise GET "${out}" sampler noise)
string(JSON unit GET "${out}" units x)
string(JSON calls GET "${out}" timing_ms denoiser_calls)
string(JSON total GET "${out}" timing_ms total)
string(JSON n LENGTH "${out}" trajectory)
string(JSON t0 GET "${out}" trajectory 0 t)
if(NOT arch STREQUAL "dfp" OR NOT sig MATCHES "^dfp-D64-" OR NOT steps EQUAL 30 OR NOT seed EQUAL 5
   OR NOT noise STREQUAL "generator" OR NOT unit MATCHES "^m, ego frame" OR NOT calls EQUAL 31 OR NOT total GREATER 0
   OR NOT n EQUAL 80)
  message(FATAL_ERROR "dfp-plan --json -: ${arch} ${sig} steps ${steps} seed ${seed} noise ${noise} unit '${unit}' "
                      "calls ${calls} total ${total} points ${n}\n${out}")
endif()
# Shortest round-trip form: 0.1 s and w 0.2, not 0.10000000149011612.
expect_in("${out}" "\"t\": 0.1," "\"cfg_weight\": 0.2,")
expect_not_in("${out}" "0000000")
run(0 "${PLAN}" --model "${MODEL}" --worst-case --threads 1 --quiet --csv "${WORK}/plan.csv")
file(STRINGS "${WORK}/plan.csv" csv LIMIT_COUNT 2)
list(GET csv 1 first)
if(NOT first MATCHES "^0\\.1,-?[0-9.e-]+,-?[0-9.e-]+,-?[0-9.e-]+$")
  message(FATAL_ERROR "plan.csv: first row '${first}'")
endif()

# DP: neighbours by agent slot; --w and --beta do not apply (a warning).
run(0 "${EXPORT}" --random --arch dp --hidden_dim 32 --num_heads 2 --encoder_depth 1 --decoder_depth 1 --agent_num 4
    --lane_num 3 --route_num 1 --predicted_neighbor_num 3 -o "${WORK}/tiny-dp.dfp")
run(0 "${PLAN}" --model "${WORK}/tiny-dp.dfp" --worst-case --threads 1 --quiet --w 0.5 --beta 1 --json -
    --csv "${WORK}/plan-dp.csv")
expect_in("${err}" "dfp-plan: warning: --w does not apply to a DP model"
          "dfp-plan: warning: --beta does not apply to a DP model")
string(JSON nn LENGTH "${out}" neighbors)
string(JSON slot2 GET "${out}" neighbors 2 agent_slot)
string(JSON np LENGTH "${out}" neighbors 2 trajectory)
string(JSON has_w ERROR_VARIABLE no_w GET "${out}" sampler cfg_weight)
if(NOT nn EQUAL 3 OR NOT slot2 EQUAL 2 OR NOT np EQUAL 80 OR NOT no_w)
  message(FATAL_ERROR "DP JSON: ${nn} neighbours, slot ${slot2}, ${np} points, cfg_weight '${has_w}'\n${out}")
endif()
file(STRINGS "${WORK}/plan-dp.csv" dp_csv)
list(GET dp_csv 0 header)
list(GET dp_csv 1 ego_row)
list(GET dp_csv 81 neighbor_row)
if(NOT header STREQUAL "agent_slot,t,x,y,heading" OR NOT ego_row MATCHES "^-1,0\\.1," OR NOT neighbor_row MATCHES "^0,0\\.1,")
  message(FATAL_ERROR "plan-dp.csv: ${header} / ${ego_row} / ${neighbor_row}")
endif()

# More threads than CPUs: a warning, and the plan.
run(0 "${PLAN}" --model "${MODEL}" --worst-case --threads 64 --quiet)
expect_in("${err}" "dfp-plan: warning: --threads 64 is more than the ")

# Not a model file: say to run dfp-export.
foreach(f "dfp_small/model.safetensors" "dfp_small/args.json" "dfp_small/model.pth")
  run(1 "${PLAN}" --model "${DATA}/${f}" --worst-case)
  expect_in("${err}" "${DATA}/${f}: " "; it looks like " ": convert a checkpoint with `dfp-export --args args.json")
endforeach()

# A scene with a key no model reads (dfp-plan --dump's tensors) is an error naming it.
run(0 "${PLAN}" --model "${MODEL}" --worst-case --threads 1 --quiet --dump "${WORK}/dump.npz")
run(1 "${PLAN}" --model "${MODEL}" --scene "${WORK}/dump.npz")
expect_in("${err}" "${WORK}/dump.npz: unknown scene key 'C' (a dfp model reads ego_current_state, ")

# DFP_ISA naming no path: the Planner's error, exit 1 (not an abort).
run(1 "${CMAKE_COMMAND}" -E env DFP_ISA=bogus "${PLAN}" --model "${MODEL}" --worst-case --threads 2 --quiet)
expect_in("${err}" "dfp-plan: Planner: DFP_ISA=\"bogus\" names no ISA path")

# The README's picture example ("Latency regressions and pictures"), which is also the
# main job's demo (tools/setup/main.sh): the demo model on its held-out scene 1 with the
# reference's tape, as written, from the source tree (the outputs go to WORK). The
# caption names the tape (not a seed); the plan runs through the plot's top right, so
# the legend moves to the top left.
get_filename_component(source "${DATA}/../.." ABSOLUTE)
get_filename_component(tools "${PLAN}" DIRECTORY)
set(B "${tools}")
execute_process(COMMAND "${B}/dfp-export" --args examples/models/dfp_demo/args.json
                        --weights examples/models/dfp_demo/model.safetensors -o "${WORK}/dfp_demo.dfp"
                WORKING_DIRECTORY "${source}" RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE e)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "README example: dfp-export failed\n${e}")
endif()
execute_process(COMMAND "${B}/dfp-plan" --model "${WORK}/dfp_demo.dfp" --scene examples/models/dfp_demo/scene_1.npz
                        --noise examples/models/dfp_demo/noise.npz --svg "${WORK}/demo_plan.svg" --branches
                WORKING_DIRECTORY "${source}" RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e)
if(NOT rc EQUAL 0 OR NOT EXISTS "${WORK}/demo_plan.svg")
  message(FATAL_ERROR "README example: dfp-plan failed (${rc})\n${o}\n${e}")
endif()
expect_in("${o}" "dfp plan, 80 points")
file(READ "${WORK}/demo_plan.svg" svg)
expect_in("${svg}" "scene examples/models/dfp_demo/scene_1.npz, noise tape noise.npz<")
expect_not_in("${svg}" ", seed ")
expect_in("${svg}" "<g id=\"legend\">\n<rect x=\"18\" y=\"58\"")

# Flow Planner: dfp-plan --noise reads its x_init tape and checks it as a plan does
# (check_noise_tape took every non-DFP tape for DP's eps before).
run(0 "${EXPORT}" --config "${DATA}/fp_small/config.yaml" --weights "${DATA}/fp_small/model.pth"
    -o "${WORK}/fp_small.dfp")
run(0 "${PLAN}" --model "${WORK}/fp_small.dfp" --scene "${DATA}/fp_small/scene_0.npz" --threads 1 --quiet
    --noise "${DATA}/fp_small/noise.npz" --json -)
string(JSON fp_noise GET "${out}" sampler noise)
string(JSON fp_n LENGTH "${out}" trajectory)
if(NOT fp_noise STREQUAL "tape ${DATA}/fp_small/noise.npz" OR NOT fp_n EQUAL 80)
  message(FATAL_ERROR "Flow Planner --noise: noise '${fp_noise}', ${fp_n} points\n${out}")
endif()
run(1 "${PLAN}" --model "${WORK}/fp_small.dfp" --scene "${DATA}/fp_small/scene_0.npz" --threads 1 --quiet
    --noise "${DATA}/dfp_small/noise.npz")
expect_in("${err}" "${DATA}/dfp_small/noise.npz: missing noise key 'x_init'")

# --guide (docs/guidance.md): the demo model on scene 1 with stop and centerline; the
# JSON's "guidance" with each one's spec, the text lines, the picture with the plan
# without guidance under the guided one; bad specs exit 2 with the named error.
execute_process(COMMAND "${B}/dfp-plan" --model "${WORK}/dfp_demo.dfp" --scene examples/models/dfp_demo/scene_1.npz
                        --noise examples/models/dfp_demo/noise.npz --guide stop:decel=2.5 --guide centerline:weight=1
                        --svg "${WORK}/guided.svg" --json "${WORK}/guided.json" --quiet
                WORKING_DIRECTORY "${source}" RESULT_VARIABLE rc OUTPUT_VARIABLE o ERROR_VARIABLE e)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "dfp-plan --guide failed (${rc})\n${o}\n${e}")
endif()
expect_in("${o}" "guidance stop: triggered at 11 of 11 evaluations" "guidance centerline: triggered at 11 of 11 evaluations")
file(READ "${WORK}/guided.json" gj)
string(JSON g0 GET "${gj}" guidance 0 name)
string(JSON g0t GET "${gj}" guidance 0 triggered)
string(JSON g0c GET "${gj}" guidance 0 calls)
string(JSON g1s GET "${gj}" guidance 1 spec)
string(JSON gt GET "${gj}" timing_ms guidance)
string(JSON lx GET "${gj}" trajectory 79 x)
string(JSON ly GET "${gj}" trajectory 79 y)
if(NOT g0 STREQUAL "stop" OR NOT g0t STREQUAL "ON" OR NOT g0c EQUAL 11 OR NOT g1s STREQUAL "centerline:weight=1"
   OR NOT gt GREATER 0)
  message(FATAL_ERROR "dfp-plan --guide JSON: ${g0} ${g0t} ${g0c} ${g1s} guidance ${gt} ms\n${gj}")
endif()
if(lx GREATER 24.201)
  message(FATAL_ERROR "dfp-plan --guide: the guided plan ends at x = ${lx} m, past the 24.2 m stopping distance")
endif()
file(READ "${WORK}/guided.svg" gsvg)
expect_in("${gsvg}" "plan without guidance (w = 0.2)" "plan guided: stop:decel=2.5, centerline:weight=1")
run(2 "${PLAN}" --model "${MODEL}" --worst-case --guide stop:decel=0)
expect_in("${err}" "dfp-plan: option --guide: guidance 'stop': decel = 0: expected 0 < decel <= 20 (m/s^2)")
run(2 "${PLAN}" --model "${MODEL}" --worst-case --guide centre:weight=1)
expect_in("${err}" "dfp-plan: option --guide: guidance 'centre': unknown guidance (expected stop, centerline or start")
# Flow Planner: the .npz's ego_current_state gives stop the ego's speed.
run(0 "${PLAN}" --model "${WORK}/fp_small.dfp" --scene "${DATA}/fp_small/scene_0.npz" --threads 1 --quiet
    --guide stop:decel=2.5 --json -)
string(JSON fp_g GET "${out}" guidance 0 name)
if(NOT fp_g STREQUAL "stop")
  message(FATAL_ERROR "Flow Planner --guide: ${out}")
endif()

# --candidates K: K trajectories from one encoding in the JSON, candidate 0 the plan
# itself (seed S), the SVG's legend entry; not with --noise (exit 2).
run(0 "${PLAN}" --model "${MODEL}" --worst-case --threads 1 --seed 3 --candidates 3 --quiet --json -
    --svg "${WORK}/candidates.svg")
string(JSON nc LENGTH "${out}" candidates)
string(JSON c2s GET "${out}" candidates 2 seed)
string(JSON chosen GET "${out}" chosen)
string(JSON c0 GET "${out}" candidates 0 trajectory 79)
string(JSON p0 GET "${out}" trajectory 79)
string(JSON c1 GET "${out}" candidates 1 trajectory 79)
if(NOT nc EQUAL 3 OR NOT c2s EQUAL 5 OR NOT chosen EQUAL 0 OR NOT c0 STREQUAL p0 OR c1 STREQUAL p0)
  message(FATAL_ERROR "dfp-plan --candidates 3: ${nc} candidates, seed ${c2s}, chosen ${chosen}\n${out}")
endif()
file(READ "${WORK}/candidates.svg" csvg)
expect_in("${csvg}" "3 candidates (seeds 3 .. 5)")
run(2 "${PLAN}" --model "${MODEL}" --worst-case --candidates 2 --noise "${DATA}/dfp_small/noise.npz")
expect_in("${err}" "--candidates draws its K noises from the generator (seeds S .. S+K-1): not with --noise")
run(2 "${PLAN}" --model "${MODEL}" --worst-case --candidates 65)
expect_in("${err}" "option --candidates expects an integer in 1 .. 64, got '65'")
