# libFuzzer targets, one per parser (entry_points.h), and dfp-fuzz-seeds, the
# generator of the committed corpus. Built only with DFP_BUILD_FUZZERS=ON by
# clang with the fuzz preset's flags (CMakePresets.json):
#   cmake --preset fuzz && cmake --build --preset fuzz      (tools/setup/fuzz.sh runs them)
# The targets link the dfp library: c_scene plans through the C API (the
# fuzz preset builds it without generated kernels, DFP_KERNEL_MODELS="").
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DFP_BUILD_FUZZERS needs clang (libFuzzer): cmake --preset fuzz")
endif()
if(NOT CMAKE_CXX_FLAGS MATCHES "fuzzer-no-link")
  message(FATAL_ERROR "DFP_BUILD_FUZZERS needs the libraries instrumented: configure with cmake --preset fuzz "
                      "(CMAKE_CXX_FLAGS with -fsanitize=fuzzer-no-link,address,undefined)")
endif()

add_library(dfp_fuzz_entry STATIC entry_points.cpp entry_c_scene.cpp)
target_include_directories(dfp_fuzz_entry PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(dfp_fuzz_entry PUBLIC dfp dfp_fp_config)

set(DFP_FUZZ_TARGETS model_file pth safetensors args_json npz_scene c_scene fp_config)
foreach(t ${DFP_FUZZ_TARGETS})
  add_executable(fuzz_${t} fuzz_${t}.cpp)
  target_link_libraries(fuzz_${t} PRIVATE dfp_fuzz_entry)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  list(APPEND fuzz_exes fuzz_${t})
endforeach()

add_executable(dfp-fuzz-seeds make_seeds.cpp)
target_link_libraries(dfp-fuzz-seeds PRIVATE dfp_fuzz_entry)
target_compile_definitions(dfp-fuzz-seeds PRIVATE DFP_TEST_DATA="${PROJECT_SOURCE_DIR}/tests/data")

add_custom_target(fuzzers DEPENDS ${fuzz_exes} dfp-fuzz-seeds)
