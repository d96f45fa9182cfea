# dfp-batch: many scenes, one JSON Lines record each; sharding and jobs.
# batch_lib holds the scene list, the shard, the records and the workers so
# tests/tools can call them.
add_library(dfp_batch_lib STATIC batch_lib.cpp)
target_include_directories(dfp_batch_lib PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(dfp_batch_lib PUBLIC dfp dfp_plan_json nlohmann_json::nlohmann_json Threads::Threads)

add_executable(dfp-batch main.cpp)
target_link_libraries(dfp-batch PRIVATE dfp_batch_lib)
