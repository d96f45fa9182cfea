# One small folder per command.
add_executable(dfp-export dfp-export/main.cpp)
target_link_libraries(dfp-export PRIVATE dfp_model dfp_fp_config)
add_executable(dfp-inspect dfp-inspect/main.cpp)
target_link_libraries(dfp-inspect PRIVATE dfp)
add_executable(dfp-plan dfp-plan/main.cpp)
target_link_libraries(dfp-plan PRIVATE dfp)
# The SVG writer of the pictures (dfp-plan --svg, dfp-bench --svg).
add_library(dfp_svg STATIC common/svg.cpp)
target_include_directories(dfp_svg PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(dfp-plan PRIVATE dfp_svg)
# The one percentile of every tool (dfp-bench, dfp-plan --repeat, dfp-soak,
# dfp-batch), and the plan as JSON (dfp-plan --json, dfp-batch's records).
add_library(dfp_stats STATIC common/stats.cpp)
target_include_directories(dfp_stats PUBLIC "${PROJECT_SOURCE_DIR}")
add_library(dfp_plan_json STATIC common/plan_json.cpp)
target_link_libraries(dfp_plan_json PUBLIC dfp nlohmann_json::nlohmann_json)
target_link_libraries(dfp-plan PRIVATE dfp_stats dfp_plan_json)
add_subdirectory(dfp-bench)
add_subdirectory(dfp-batch)
# A reduced-precision model's plans against its fp32 reference's (docs/precision.md).
add_executable(dfp-accuracy dfp-accuracy/main.cpp)
target_link_libraries(dfp-accuracy PRIVATE dfp dfp_stats dfp_svg nlohmann_json::nlohmann_json)
