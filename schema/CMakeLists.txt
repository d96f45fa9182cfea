# flatc generates the schema header into the build tree at build time.
#
# The Sizes table's fields come from include/dfp/sizes.inc (one line per size):
# this writes them into a copy of dfp_model.fbs in the build tree, which
# flatc compiles.
set(DFP_SCHEMA_IN "${CMAKE_CURRENT_SOURCE_DIR}/dfp_model.fbs")
set(DFP_SIZES_INC "${PROJECT_SOURCE_DIR}/include/dfp/sizes.inc")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${DFP_SCHEMA_IN}" "${DFP_SIZES_INC}")
file(STRINGS "${DFP_SIZES_INC}" size_lines REGEX "^DFP_SIZE\\(")
set(DFP_SIZES_FIELDS "")
foreach(line IN LISTS size_lines)
  # DFP_SIZE(name, default, min, max, arch, sig, sig_add)
  if(NOT line MATCHES "^DFP_SIZE\\( *([a-z_0-9]+), *(-?[0-9]+), *(-?[0-9]+), *(-?[0-9]+), *([a-z_]+),")
    message(FATAL_ERROR "include/dfp/sizes.inc: cannot read '${line}'")
  endif()
  string(APPEND DFP_SIZES_FIELDS
         "  ${CMAKE_MATCH_1}: int = ${CMAKE_MATCH_2};  // ${CMAKE_MATCH_3} .. ${CMAKE_MATCH_4}, ${CMAKE_MATCH_5}\n")
endforeach()
string(REGEX REPLACE "\n$" "" DFP_SIZES_FIELDS "${DFP_SIZES_FIELDS}")
set(DFP_SCHEMA "${CMAKE_CURRENT_BINARY_DIR}/dfp_model.fbs")
configure_file("${DFP_SCHEMA_IN}" "${DFP_SCHEMA}" @ONLY)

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
