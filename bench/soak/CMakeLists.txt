# dfp-soak: continuous planning; fails on resident-memory growth or p99 drift.
add_executable(dfp-soak soak.cpp)
target_link_libraries(dfp-soak PRIVATE dfp dfp_stats nlohmann_json::nlohmann_json)
