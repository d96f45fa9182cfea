# dfp-bench's library, the SVG writer, the tools' command lines and the
# installed package (find_package(dfp) from another project).
dfp_add_test(test_tools_bench SOURCES test_bench.cpp LIBS dfp_bench_lib dfp_plan_json)
# The gate end to end on planted reports needs the tool itself.
add_dependencies(test_tools_bench dfp-bench)
target_compile_definitions(test_tools_bench PRIVATE DFP_BENCH_EXE="$<TARGET_FILE:dfp-bench>")
dfp_add_test(test_tools_svg SOURCES test_svg.cpp LIBS dfp_bench_lib dfp_svg)
dfp_add_test(test_tools_batch SOURCES test_batch.cpp LIBS dfp_batch_lib)

# A tiny random model for the command-line tests.
set(DFP_TOOLS_TEST_DIR "${CMAKE_CURRENT_BINARY_DIR}/work")
file(MAKE_DIRECTORY "${DFP_TOOLS_TEST_DIR}")
add_test(NAME tools_tiny_model
         COMMAND dfp-export --random --arch dfp --hidden_dim 64 --num_heads 2 --encoder_depth 1 --decoder_depth 1
                 --agent_num 4 --lane_num 6 --route_num 2 --seed 3 -o "${DFP_TOOLS_TEST_DIR}/tiny.dfp")
set_tests_properties(tools_tiny_model PROPERTIES FIXTURES_SETUP dfp_tiny_model)

# dfp-bench and dfp-plan --svg end to end; leaves the pictures that
# test_tools_svg checks for well-formedness and element counts.
add_test(NAME tools_cli
         COMMAND "${CMAKE_COMMAND}" -DBENCH=$<TARGET_FILE:dfp-bench> -DPLAN=$<TARGET_FILE:dfp-plan>
                 -DMODEL=${DFP_TOOLS_TEST_DIR}/tiny.dfp -DWORK=${DFP_TOOLS_TEST_DIR}
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/tools_cli.cmake")
set_tests_properties(tools_cli PROPERTIES FIXTURES_REQUIRED dfp_tiny_model FIXTURES_SETUP dfp_tool_pictures
                                          TIMEOUT 120)
set_tests_properties(test_tools_svg PROPERTIES FIXTURES_REQUIRED dfp_tool_pictures)
target_compile_definitions(test_tools_svg PRIVATE DFP_TOOLS_TEST_DIR="${DFP_TOOLS_TEST_DIR}")

# cmake --install into a temporary prefix, then build and run a C program
# with pkg-config and examples/embed as C++17 and C++20 with find_package(dfp)
# against it: what an embedder does.
add_test(NAME tools_install_embed
         COMMAND "${CMAKE_COMMAND}" -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install-embed "-DGENERATOR=${CMAKE_GENERATOR}"
                 -DCC=${CMAKE_C_COMPILER} -DCXX=${CMAKE_CXX_COMPILER} -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
                 -DVERSION=${PROJECT_VERSION} -DHAVE_SOAK=$<TARGET_EXISTS:dfp-soak>
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/install_embed.cmake")
set_tests_properties(tools_install_embed PROPERTIES TIMEOUT 300)

# Strict number parsing of every tool's flags (tools/common/cli.h): the helper,
# then each tool given a value that wraps or has trailing characters.
dfp_add_test(test_tools_cli SOURCES test_cli.cpp)
set(soak)
if(DFP_BUILD_BENCH)  # dfp-soak is a bench tool
  set(soak -DSOAK=$<TARGET_FILE:dfp-soak>)
endif()
add_test(NAME tools_flags
         COMMAND "${CMAKE_COMMAND}" -DBENCH=$<TARGET_FILE:dfp-bench> -DPLAN=$<TARGET_FILE:dfp-plan>
                 -DEXPORT=$<TARGET_FILE:dfp-export> ${soak}
                 -DCODEGEN=$<TARGET_FILE:dfp-codegen> -DSIZES=${PROJECT_SOURCE_DIR}/include/dfp/sizes.inc
                 -DMODEL=${DFP_TOOLS_TEST_DIR}/tiny.dfp -DNOISE=${DFP_TEST_DATA}/dfp_small/noise.npz
                 -DWORK=${DFP_TOOLS_TEST_DIR} -P "${CMAKE_CURRENT_SOURCE_DIR}/tools_flags.cmake")
set_tests_properties(tools_flags PROPERTIES FIXTURES_REQUIRED dfp_tiny_model TIMEOUT 60)

# dfp-plan's output formats, warnings and errors, and the README's picture example.
add_test(NAME tools_plan_cli
         COMMAND "${CMAKE_COMMAND}" -DPLAN=$<TARGET_FILE:dfp-plan> -DEXPORT=$<TARGET_FILE:dfp-export>
                 -DMODEL=${DFP_TOOLS_TEST_DIR}/tiny.dfp -DDATA=${DFP_TEST_DATA} -DWORK=${DFP_TOOLS_TEST_DIR}
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/plan_cli.cmake")
set_tests_properties(tools_plan_cli PROPERTIES FIXTURES_REQUIRED dfp_tiny_model TIMEOUT 120)

# dfp-inspect's graph: each op with the tensors it reads.
add_test(NAME tools_inspect_cli
         COMMAND "${CMAKE_COMMAND}" -DINSPECT=$<TARGET_FILE:dfp-inspect> -DMODEL=${DFP_TOOLS_TEST_DIR}/tiny.dfp
                 -P "${CMAKE_CURRENT_SOURCE_DIR}/inspect_cli.cmake")
set_tests_properties(tools_inspect_cli PROPERTIES FIXTURES_REQUIRED dfp_tiny_model TIMEOUT 60)

# dfp-batch end to end: a failing scene in the middle, shards over a list.
add_test(NAME tools_batch_cli
         COMMAND "${CMAKE_COMMAND}" -DBATCH=$<TARGET_FILE:dfp-batch> -DEXPORT=$<TARGET_FILE:dfp-export>
                 -DDATA=${DFP_TEST_DATA} -DWORK=${DFP_TOOLS_TEST_DIR} -P "${CMAKE_CURRENT_SOURCE_DIR}/batch_cli.cmake")
set_tests_properties(tools_batch_cli PROPERTIES TIMEOUT 120)

# dfp-export --precision, dfp-inspect's precision, dfp-accuracy's report and gate (docs/precision.md).
# BF16_SETS: the build generated the avx512bf16 sets (codegen/CMakeLists.txt), which
# dfp-inspect lists for a bf16 model.
get_property(bf16_sets GLOBAL PROPERTY DFP_KERNEL_BF16_SETS)
if(NOT bf16_sets)
  set(bf16_sets OFF)
endif()
add_test(NAME tools_accuracy_cli
         COMMAND "${CMAKE_COMMAND}" -DBF16_SETS=${bf16_sets} -DACCURACY=$<TARGET_FILE:dfp-accuracy> -DEXPORT=$<TARGET_FILE:dfp-export>
                 -DINSPECT=$<TARGET_FILE:dfp-inspect> -DDEMO=${PROJECT_SOURCE_DIR}/examples/models/dfp_demo
                 -DWORK=${DFP_TOOLS_TEST_DIR} -P "${CMAKE_CURRENT_SOURCE_DIR}/accuracy_cli.cmake")
set_tests_properties(tools_accuracy_cli PROPERTIES ENVIRONMENT "DFP_BF16=emulate;DFP_FP16=emulate" TIMEOUT 120)
