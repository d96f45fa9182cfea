# bench_load: the cost of loading a model file and of its integrity checks.
add_executable(bench_load bench_load.cpp)
target_link_libraries(bench_load PRIVATE dfp)
