# One doctest executable per area, each registered with CTest. Test data
# lives in tests/data/ (a lean copy of ../shared/golden/, never edited).
add_library(dfp_test_main OBJECT test_main.cpp)
target_link_libraries(dfp_test_main PUBLIC doctest::doctest)
set(DFP_TEST_DATA "${CMAKE_CURRENT_SOURCE_DIR}/data")

# A test that cannot run here, or a path the build left out, exits with this
# code (tests/common/skip.h) and CTest reports it "Skipped", not passed.
set(DFP_TEST_SKIP_RETURN_CODE 77)

# dfp_add_test(name [NO_CTEST] SOURCES ... LIBS ...): NO_CTEST builds the
# executable only (its caller registers its own CTest entries).
function(dfp_add_test name)
  cmake_parse_arguments(T "NO_CTEST" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES} $<TARGET_OBJECTS:dfp_test_main>)
  target_link_libraries(${name} PRIVATE doctest::doctest ${T_LIBS})
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}")
  target_compile_definitions(${name} PRIVATE DFP_TEST_DATA="${DFP_TEST_DATA}"
                                             DFP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT T_NO_CTEST)
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE})
  endif()
endfunction()

# dfp_test_gen_paths(target): DFP_TEST_GEN_PATHS, the names of the ISA paths
# this build generates kernel sets for, comma-separated (tests/common/gen_paths.h);
# empty without generated kernels.
function(dfp_test_gen_paths target)
  get_property(gen_dir GLOBAL PROPERTY DFP_GENERATED_DIR)
  get_property(gen_isas GLOBAL PROPERTY DFP_KERNEL_GEN_ISAS)
  set(names)
  if(gen_dir)
    foreach(isa IN LISTS gen_isas)
      get_property(n GLOBAL PROPERTY DFP_KERNEL_ISA_NAME_${isa})
      list(APPEND names "${n}")
    endforeach()
  endif()
  list(JOIN names "," names)
  target_compile_definitions(${target} PRIVATE DFP_TEST_GEN_PATHS="${names}")
endfunction()

foreach(area kernels io model runtime tools c reliability codegen)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt")
    add_subdirectory(${area})
  endif()
endforeach()
