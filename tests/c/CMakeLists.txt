# The public header is C: a C99 program (-pedantic, warnings are errors)
# calls every function of the C API and runs.
add_executable(test_c_api test_c_api.c)
set_target_properties(test_c_api PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
                                            LINKER_LANGUAGE CXX)
target_compile_options(test_c_api PRIVATE -Wall -Wextra -pedantic -Werror)
target_compile_definitions(test_c_api PRIVATE DFP_EXPECTED_VERSION="${PROJECT_VERSION}")
target_include_directories(test_c_api PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(test_c_api PRIVATE dfp m)
set(_dfp_small "${PROJECT_SOURCE_DIR}/tests/data/dfp_small")
set(_c "${CMAKE_CURRENT_BINARY_DIR}")
add_custom_command(OUTPUT "${_c}/dfp_small.dfp"
  COMMAND dfp-export --args "${_dfp_small}/args.json" --weights "${_dfp_small}/model.safetensors"
          -o "${_c}/dfp_small.dfp"
  DEPENDS dfp-export "${_dfp_small}/args.json" "${_dfp_small}/model.safetensors")
# Sizes no build generates kernels for: the planner says so through the log callback.
add_custom_command(OUTPUT "${_c}/generic.dfp"
  COMMAND dfp-export --random --arch dfp --hidden_dim 48 --num_heads 2 --encoder_depth 1 --decoder_depth 1
          --agent_num 3 --lane_num 4 --route_num 2 --static_objects_num 1 --seed 4 -o "${_c}/generic.dfp"
  DEPENDS dfp-export)
add_custom_target(test_c_api_model ALL DEPENDS "${_c}/dfp_small.dfp" "${_c}/generic.dfp")
add_test(NAME test_c_api COMMAND test_c_api "${_c}/dfp_small.dfp" "${_dfp_small}/scene_0.npz" "${_c}/generic.dfp"
                                 "${_dfp_small}/args.json")
# DFP_ISA naming no path: dfp_planner_new's error, not a crash (its own process).
add_test(NAME test_c_api_bad_isa COMMAND test_c_api --bad-isa "${_c}/dfp_small.dfp")
set_tests_properties(test_c_api_bad_isa PROPERTIES ENVIRONMENT "DFP_ISA=bogus")
