# cmake -DACCURACY=dfp-accuracy -DEXPORT=dfp-export -DINSPECT=dfp-inspect -DDEMO=examples/models/dfp_demo -DWORK=dir -P accuracy_cli.cmake
# The demo model in fp32 and bf16 (dfp-export --precision), dfp-inspect's
# precision line, and dfp-accuracy's report and gate: the bf16 plans of the
# four held-out scenes with the reference's tape are 0.054 .. 0.093 m ADE
# from the fp32 ones here (docs/precision.md), so --max-ade 0.5 passes
# (exit 0) and --max-ade 0.001 fails (exit 1). DFP_BF16=emulate (set by
# CTest): the emulated path where the CPU has no AVX512-BF16.
include("${CMAKE_CURRENT_LIST_DIR}/cli.cmake")

file(MAKE_DIRECTORY "${WORK}/accuracy_scenes")
file(GLOB scenes "${DEMO}/scene_*.npz")
file(COPY ${scenes} DESTINATION "${WORK}/accuracy_scenes")
run(0 "${EXPORT}" --args "${DEMO}/args.json" --weights "${DEMO}/model.safetensors" -o "${WORK}/demo_fp32.dfp")
expect_in("${out}" "precision fp32")
run(0 "${EXPORT}" --args "${DEMO}/args.json" --weights "${DEMO}/model.safetensors" --precision bf16 -o "${WORK}/demo_bf16.dfp")
expect_in("${out}" "precision bf16")
run(0 "${EXPORT}" --args "${DEMO}/args.json" --weights "${DEMO}/model.safetensors" --precision fp16 -o "${WORK}/demo_fp16.dfp")
expect_in("${out}" "precision fp16")
run(2 "${EXPORT}" --random --precision fp8 -o "${WORK}/never.dfp")
expect_in("${err}" "--precision 'fp8': cannot read 'fp8'")
run(0 "${INSPECT}" "${WORK}/demo_bf16.dfp")
if(BF16_SETS)  # the demo model has the golden dfp_small sizes, which have sets
  set(kernels "kernels         generated (dfp-codegen 3 (avx512bf16)) for avx512bf16;")
else()
  set(kernels "kernels         generic (no generated kernels for this signature and precision in this build)")
endif()
expect_in("${out}" "schema version  2" "precision       bf16 (encoder bf16, decoder bf16;" "${kernels}"
          "decoder.decoder.dit.blocks.0.mlp.fc1.weight" "bf16")
run(0 "${INSPECT}" "${WORK}/demo_fp32.dfp")
expect_in("${out}" "schema version  1" "precision       fp32\n")

set(common --model "${WORK}/demo_bf16.dfp" --reference "${WORK}/demo_fp32.dfp" --scenes "${WORK}/accuracy_scenes"
           --noise "${DEMO}/noise.npz")
run(0 "${ACCURACY}" ${common} --max-ade 0.5 --json "${WORK}/accuracy.json" --svg "${WORK}/accuracy.svg")
expect_in("${out}" "SQNR dB per block, lowest over the scenes" "encoder.agents" "encoder.fusion.0" "denoiser.block.0"
          "denoiser.final_layer")
file(READ "${WORK}/accuracy.svg" svg)
expect_in("${svg}" "<svg" "encoder.lanes" "denoiser.final_layer" "ADE of each plan" "</svg>")
expect_in("${out}" "model ${WORK}/demo_bf16.dfp (bf16, bf16 GEMMs " ", fp16 GEMMs none)" "4 plans" "scene_3.npz" "ade_m        p50" "SQNR dB: C, r, first call, last x0"
          "pass: largest ADE")
file(READ "${WORK}/accuracy.json" json)
string(JSON schema GET "${json}" schema)
string(JSON n LENGTH "${json}" plans)
string(JSON worst GET "${json}" summary ade_m max)
string(JSON pass GET "${json}" pass)
string(JSON sqnr GET "${json}" plans 0 sqnr_db first_call)
if(NOT sqnr GREATER 30 OR NOT sqnr LESS 80)
  message(FATAL_ERROR "accuracy.json: the first call's SQNR ${sqnr} dB, expected 30 .. 80 (measured 52-56)")
endif()
# Per block: the encoder's first and the first call's final layer, finite and in the format's range.
string(JSON nb LENGTH "${json}" plans 0 blocks)
string(JSON b0 GET "${json}" plans 0 blocks 0 name)
math(EXPR last "${nb} - 1")
string(JSON bl GET "${json}" plans 0 blocks ${last} name)
string(JSON bdb GET "${json}" plans 0 blocks ${last} sqnr_db)
if(NOT b0 STREQUAL "encoder.agents" OR NOT bl STREQUAL "denoiser.final_layer" OR NOT bdb GREATER 20 OR NOT bdb LESS 90)
  message(FATAL_ERROR "accuracy.json: ${nb} blocks, first ${b0}, last ${bl} at ${bdb} dB")
endif()
if(NOT schema STREQUAL "dfp-accuracy/1" OR NOT n EQUAL 4 OR NOT pass OR worst GREATER 0.5 OR NOT worst GREATER 0)
  message(FATAL_ERROR "accuracy.json: schema ${schema}, ${n} plans, largest ADE ${worst}, pass ${pass}")
endif()
run(1 "${ACCURACY}" ${common} --max-ade 0.001)
expect_in("${out}" "FAIL: largest ADE")
run(2 "${ACCURACY}" --model "${WORK}/demo_bf16.dfp")
expect_in("${err}" "need --model and --reference")

# fp16 (DFP_FP16=emulate, set by CTest: the emulated path where the CPU has
# no FEAT_FHM, e.g. every x86 CPU): schema version 3, the same report.
run(0 "${INSPECT}" "${WORK}/demo_fp16.dfp")
expect_in("${out}" "schema version  3" "precision       fp16 (encoder fp16, decoder fp16;" "fp16 GEMMs      "
          "kernels         generic (no generated kernels for this signature and precision in this build)" "decoder.decoder.dit.blocks.0.mlp.fc1.weight" "f16")
run(0 "${ACCURACY}" --model "${WORK}/demo_fp16.dfp" --reference "${WORK}/demo_fp32.dfp" --scenes "${WORK}/accuracy_scenes"
    --noise "${DEMO}/noise.npz" --max-ade 0.5 --json "${WORK}/accuracy_fp16.json")
expect_in("${out}" "model ${WORK}/demo_fp16.dfp (fp16, bf16 GEMMs none, fp16 GEMMs " "4 plans" "pass: largest ADE")
file(READ "${WORK}/accuracy_fp16.json" json)
string(JSON worst16 GET "${json}" summary ade_m max)
string(JSON path16 GET "${json}" fp16_path)
if(NOT worst16 GREATER 0 OR NOT worst16 LESS worst)
  message(FATAL_ERROR "accuracy_fp16.json: largest ADE ${worst16} m, expected above 0 and below bf16's ${worst} m")
endif()
if(NOT path16 MATCHES "^(emulated|fmlal)$")
  message(FATAL_ERROR "accuracy_fp16.json: fp16_path ${path16}")
endif()
