# One doctest executable per area, each registered with CTest. Test data
# lives in tests/data/ (a lean copy of ../shared/golden/, never edited).
add_library(dfp_test_main OBJECT test_main.cpp)
target_link_libraries(dfp_test_main PUBLIC doctest::doctest)
set(DFP_TEST_DATA "${CMAKE_CURRENT_SOURCE_DIR}/data")

# dfp_add_test(name SOURCES ... LIBS ...)
function(dfp_add_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES} $<TARGET_OBJECTS:dfp_test_main>)
  target_link_libraries(${name} PRIVATE doctest::doctest ${T_LIBS})
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}")
  target_compile_definitions(${name} PRIVATE DFP_TEST_DATA="${DFP_TEST_DATA}"
                                             DFP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_test(NAME ${name} COMMAND ${name})
endfunction()

foreach(area kernels io model runtime tools c reliability codegen)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt")
    add_subdirectory(${area})
  endif()
endforeach()
