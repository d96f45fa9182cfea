# Google Benchmark binaries. Speed is shown here, never in unit tests.
foreach(area kernels runtime soak codegen load)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt")
    add_subdirectory(${area})
  endif()
endforeach()
