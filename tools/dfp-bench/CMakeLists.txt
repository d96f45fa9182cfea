# dfp-bench: latency distributions per phase, reports, the regression gate.
# bench_lib holds the statistics and formats so tests/tools can call them.

# The commit, baked in at configure time ("+dirty" when tracked files differ
# from it, "unknown" outside a git checkout). Re-run cmake to refresh it.
find_package(Git QUIET)
set(DFP_BENCH_COMMIT "unknown")
if(GIT_FOUND)
  execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${PROJECT_SOURCE_DIR}" rev-parse --short=12 HEAD
                  OUTPUT_VARIABLE _dfp_commit OUTPUT_STRIP_TRAILING_WHITESPACE
                  RESULT_VARIABLE _dfp_rc ERROR_QUIET)
  if(_dfp_rc EQUAL 0 AND _dfp_commit)
    set(DFP_BENCH_COMMIT "${_dfp_commit}")
    execute_process(COMMAND "${GIT_EXECUTABLE}" -C "${PROJECT_SOURCE_DIR}" status --porcelain --untracked-files=no
                    OUTPUT_VARIABLE _dfp_dirty OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE _dfp_rc ERROR_QUIET)
    if(_dfp_rc EQUAL 0 AND _dfp_dirty)
      string(APPEND DFP_BENCH_COMMIT "+dirty")
    endif()
  endif()
endif()
# configure_file rewrites the header only when its content changes.
configure_file(version.h.in "${CMAKE_CURRENT_BINARY_DIR}/gen/tools/dfp-bench/version.h" @ONLY)

add_library(dfp_bench_lib STATIC bench_lib.cpp gate.cpp runner.cpp)
target_include_directories(dfp_bench_lib PUBLIC "${PROJECT_SOURCE_DIR}"
                                         PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/gen")
target_link_libraries(dfp_bench_lib PUBLIC dfp dfp_svg dfp_stats nlohmann_json::nlohmann_json)
dfp_add_fma_peak_probes(dfp_bench_lib)  # meta.fma_peak_gflops (kernels/CMakeLists.txt)

add_executable(dfp-bench main.cpp)
target_link_libraries(dfp-bench PRIVATE dfp_bench_lib)
