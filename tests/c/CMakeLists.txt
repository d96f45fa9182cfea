# The public header is C: compile a C program against it and run it.
add_executable(test_c_api test_c_api.c)
set_target_properties(test_c_api PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON LINKER_LANGUAGE CXX)
target_include_directories(test_c_api PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(test_c_api PRIVATE dfp m)
set(_dfp_small "${PROJECT_SOURCE_DIR}/tests/data/dfp_small")
add_custom_command(OUTPUT "${CMAKE_CURRENT_BINARY_DIR}/dfp_small.dfp"
  COMMAND dfp-export --args "${_dfp_small}/args.json" --weights "${_dfp_small}/model.safetensors"
          -o "${CMAKE_CURRENT_BINARY_DIR}/dfp_small.dfp"
  DEPENDS dfp-export "${_dfp_small}/args.json" "${_dfp_small}/model.safetensors")
add_custom_target(test_c_api_model ALL DEPENDS "${CMAKE_CURRENT_BINARY_DIR}/dfp_small.dfp")
add_test(NAME test_c_api COMMAND test_c_api "${CMAKE_CURRENT_BINARY_DIR}/dfp_small.dfp" "${_dfp_small}/scene_0.npz")
