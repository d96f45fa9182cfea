# One small folder per command.
add_executable(dfp-export dfp-export/main.cpp)
target_link_libraries(dfp-export PRIVATE dfp)
add_executable(dfp-inspect dfp-inspect/main.cpp)
target_link_libraries(dfp-inspect PRIVATE dfp)
add_executable(dfp-plan dfp-plan/main.cpp)
target_link_libraries(dfp-plan PRIVATE dfp)
