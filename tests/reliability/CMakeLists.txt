# Hostile inputs: scene validation, the fuzzers' regressions and seeds
# replayed through their entry points (tests/fuzz/), memory locking.
dfp_add_test(test_reliability
  SOURCES test_scene_validation.cpp test_fuzz_regressions.cpp test_model_values.cpp test_planner_sizes.cpp test_class_inputs.cpp test_plan_inputs.cpp test_sampling.cpp
          "${PROJECT_SOURCE_DIR}/tests/fuzz/entry_points.cpp" "${PROJECT_SOURCE_DIR}/tests/fuzz/entry_c_scene.cpp"
  LIBS dfp dfp_fp_config)
target_compile_definitions(test_reliability PRIVATE DFP_FUZZ_DIR="${PROJECT_SOURCE_DIR}/tests/fuzz")
# Its own executable: it forks, and the child of a process without threads may allocate.
dfp_add_test(test_realtime SOURCES test_realtime.cpp LIBS dfp)
# Its own executable: it forks, and limits the child's address space.
dfp_add_test(test_out_of_memory SOURCES test_out_of_memory.cpp LIBS dfp_io)
