add_subdirectory(io)

# What a DFP, DP or Flow Planner network is (sizes, tensors, graph), the model file's writer
# (format.cpp) and its reader (model_file.cpp).
add_library(dfp_model STATIC config.cpp graph.cpp format.cpp model_file.cpp export.cpp precision.cpp values.cpp weights_hash.cpp)
target_include_directories(dfp_model PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(dfp_model PUBLIC dfp_io dfp_schema nlohmann_json::nlohmann_json)
# The weights checksum uses Debian's libxxhash-dev header-only (XXH_INLINE_ALL
# in weights_hash.cpp): no library to link or to ship.
find_path(DFP_XXHASH_INCLUDE_DIR xxhash.h REQUIRED DOC "xxhash.h (Debian: libxxhash-dev)")
target_include_directories(dfp_model PRIVATE "${DFP_XXHASH_INCLUDE_DIR}")

# Flow Planner's .hydra/config.yaml reader (libyaml-cpp): the exporter's and
# the generator's, not the runtime's (libdfp reads no YAML).
add_library(dfp_fp_config STATIC fp_config.cpp)
target_link_libraries(dfp_fp_config PUBLIC dfp_model PRIVATE yaml-cpp)
