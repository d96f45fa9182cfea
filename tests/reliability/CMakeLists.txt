# Hostile inputs: scene validation, the fuzzers' regressions and seeds
# replayed through their entry points (tests/fuzz/), memory locking.
dfp_add_test(test_reliability
  SOURCES test_scene_validation.cpp test_fuzz_regressions.cpp test_model_values.cpp test_planner_sizes.cpp test_class_inputs.cpp test_plan_inputs.cpp test_sampling.cpp
          "${PROJECT_SOURCE_DIR}/tests/fuzz/entry_points.cpp" "${PROJECT_SOURCE_DIR}/tests/fuzz/entry_c_scene.cpp"
  LIBS dfp dfp_fp_config)
target_compile_definitions(test_reliability PRIVATE DFP_FUZZ_DIR="${PROJECT_SOURCE_DIR}/tests/fuzz")
# Its own executable: it forks, and the child of a process without threads may allocate.
# One CTest entry per case, so a case that cannot run here (its child could not
# set itself up; every case under ASan) is reported skipped on its own; each
# must have run its one case and an assertion.
dfp_add_test(test_realtime NO_CTEST SOURCES test_realtime.cpp LIBS dfp)
foreach(entry "eperm=lock_memory without permission*" "enomem=lock_memory over the limit*"
              "locks=lock_memory locks where*")
  string(REGEX MATCH "^([a-z]+)=(.*)$" _ "${entry}")
  add_test(NAME test_realtime_${CMAKE_MATCH_1} COMMAND test_realtime "--test-case=${CMAKE_MATCH_2}")
  set_tests_properties(test_realtime_${CMAKE_MATCH_1} PROPERTIES SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE}
    PASS_REGULAR_EXPRESSION "test cases: +1 \\| +1 passed \\| +0 failed.*assertions: +[1-9][0-9]* \\| +[0-9]+ passed \\| +0 failed")
endforeach()
# Its own executable: it forks, and limits the child's address space.
dfp_add_test(test_out_of_memory SOURCES test_out_of_memory.cpp LIBS dfp_io)
