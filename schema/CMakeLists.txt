# flatc generates the schema header into the build tree at build time.
set(DFP_SCHEMA "${CMAKE_CURRENT_SOURCE_DIR}/dfp_model.fbs")
set(DFP_SCHEMA_HEADER "${CMAKE_CURRENT_BINARY_DIR}/schema/dfp_model_generated.h")
add_custom_command(
  OUTPUT "${DFP_SCHEMA_HEADER}"
  COMMAND flatbuffers::flatc --cpp --scoped-enums --gen-mutable -o "${CMAKE_CURRENT_BINARY_DIR}/schema" "${DFP_SCHEMA}"
  DEPENDS "${DFP_SCHEMA}" flatbuffers::flatc
  COMMENT "flatc: generating dfp_model_generated.h")
add_custom_target(dfp_schema_gen DEPENDS "${DFP_SCHEMA_HEADER}")
add_library(dfp_schema INTERFACE)
add_dependencies(dfp_schema dfp_schema_gen)
target_include_directories(dfp_schema INTERFACE "${CMAKE_CURRENT_BINARY_DIR}")
target_link_libraries(dfp_schema INTERFACE flatbuffers::flatbuffers)
# The weights are aligned to 64 bytes (force_align: 64). FlatBuffers asserts
# any alignment above FLATBUFFERS_MAX_ALIGNMENT (32 by default) although it
# handles it, so a build with assertions on (Debug) would abort writing or
# reading a model file. Every user of the schema gets the cap the file needs.
target_compile_definitions(dfp_schema INTERFACE FLATBUFFERS_MAX_ALIGNMENT=64)
