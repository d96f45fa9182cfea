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
