# One small folder per command.
add_executable(dfp-export dfp-export/main.cpp)
target_link_libraries(dfp-export PRIVATE dfp)
add_executable(dfp-inspect dfp-inspect/main.cpp)
target_link_libraries(dfp-inspect PRIVATE dfp)
add_executable(dfp-plan dfp-plan/main.cpp)
target_link_libraries(dfp-plan PRIVATE dfp)
# The SVG writer of the pictures (dfp-plan --svg, dfp-bench --svg).
add_library(dfp_svg STATIC common/svg.cpp)
target_include_directories(dfp_svg PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(dfp-plan PRIVATE dfp_svg)
add_subdirectory(dfp-bench)
