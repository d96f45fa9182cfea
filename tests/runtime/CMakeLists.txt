dfp_add_test(test_loader SOURCES test_loader.cpp LIBS dfp)
dfp_add_test(test_team SOURCES test_team.cpp LIBS dfp)
dfp_add_test(test_golden SOURCES test_golden.cpp test_determinism.cpp LIBS dfp)
dfp_test_gen_paths(test_golden)
dfp_add_test(test_zero_alloc SOURCES test_zero_alloc.cpp LIBS dfp dfp_fp_config ${CMAKE_DL_LIBS})
dfp_add_test(test_planner_isa SOURCES test_planner_isa.cpp LIBS dfp)
dfp_add_test(test_embed_api SOURCES test_embed_api.cpp LIBS dfp)
# The emulated runs (ctest --preset aarch64, under qemu-user) take two parts
# of test_golden: the golden cases (every scene on the default path, NEON with
# its generated sets; scene 0 on each path, forced before its planner is built,
# so a whole scalar plan too), and the 1-vs-2-thread determinism case.
# Each must report its own number of cases run and passed, so a renamed case
# cannot leave the filter matching nothing.
if(CMAKE_CROSSCOMPILING)
  add_test(NAME test_golden_cases COMMAND test_golden
           "--test-case=dfp_small: every scene matches*,dp_small: every scene matches*,*: scene 0 on every ISA path*")
  add_test(NAME test_golden_threads COMMAND test_golden "--test-case=seeded plans are bit-reproducible*")
  set_tests_properties(test_golden_cases PROPERTIES PASS_REGULAR_EXPRESSION "test cases: +4 \\| +4 passed \\| +0 failed")
  set_tests_properties(test_golden_threads PROPERTIES PASS_REGULAR_EXPRESSION "test cases: +1 \\| +1 passed \\| +0 failed")
endif()
# The demo model (examples/models/dfp_demo) against its reference ADE/FDE
# (metrics.json), every scene on every path; also emulated on aarch64.
dfp_add_test(test_demo SOURCES test_demo.cpp LIBS dfp nlohmann_json::nlohmann_json)
target_compile_definitions(test_demo PRIVATE DFP_DEMO_DIR="${PROJECT_SOURCE_DIR}/examples/models/dfp_demo")
# Guidance: the interface on every architecture, the built-ins on the demo model.
dfp_add_test(test_guidance SOURCES test_guidance.cpp LIBS dfp dfp_fp_config)
target_compile_definitions(test_guidance PRIVATE DFP_DEMO_DIR="${PROJECT_SOURCE_DIR}/examples/models/dfp_demo")
# K candidates from one encoding.
dfp_add_test(test_candidates SOURCES test_candidates.cpp LIBS dfp dfp_fp_config)
dfp_test_gen_paths(test_candidates)
# Flow Planner against its golden case (tests/data/fp_small).
dfp_add_test(test_fp_golden SOURCES test_fp_golden.cpp LIBS dfp dfp_fp_config)
dfp_test_gen_paths(test_fp_golden)
# plan_flops against the kernels' counted multiply-adds.
dfp_add_test(test_flops SOURCES test_flops.cpp LIBS dfp dfp_fp_config)

# bf16 model files and plans (docs/precision.md); the avx512bf16 plans in an
# entry of their own, skipped (CTest) on a CPU without AVX512-BF16.
dfp_add_test(test_precision NO_CTEST SOURCES test_precision.cpp LIBS dfp dfp_fp_config)
add_test(NAME test_precision COMMAND test_precision "--test-case-exclude=avx512bf16 plans*,fmlal plans*,bfdot plans*")
get_property(bf16_sets GLOBAL PROPERTY DFP_KERNEL_BF16_SETS)
if(bf16_sets)
  set(bf16_sets 1)
else()
  set(bf16_sets 0)
endif()
# DFP_TEST_BF16_SETS: the build generated the avx512bf16 sets (codegen/CMakeLists.txt).
target_compile_definitions(test_precision PRIVATE DFP_DEMO_DIR="${PROJECT_SOURCE_DIR}/examples/models/dfp_demo"
                                                  DFP_TEST_BF16_SETS=${bf16_sets})
add_test(NAME test_precision_avx512bf16 COMMAND test_precision "--test-case=avx512bf16 plans*")
set_tests_properties(test_precision_avx512bf16 PROPERTIES SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE}
                     FAIL_REGULAR_EXPRESSION "test cases: +0 \\|")
# The aarch64 native fp16 (FMLAL) and bf16 (BFDOT) plans against the
# emulating reference path, skipped (CTest) on a CPU without FEAT_FHM /
# FEAT_BF16. Under qemu (CI) the first scene of each golden case and the demo
# model (DFP_TEST_ARM_SCENES=1): the whole set takes several minutes emulated.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  add_test(NAME test_precision_fmlal COMMAND test_precision "--test-case=fmlal plans*")
  add_test(NAME test_precision_bfdot COMMAND test_precision "--test-case=bfdot plans*")
  set_tests_properties(test_precision_fmlal test_precision_bfdot PROPERTIES
                       SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE} FAIL_REGULAR_EXPRESSION "test cases: +0 \\|")
  if(CMAKE_CROSSCOMPILING)
    set_tests_properties(test_precision_fmlal test_precision_bfdot PROPERTIES ENVIRONMENT "DFP_TEST_ARM_SCENES=1")
  endif()
endif()
