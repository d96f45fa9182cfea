# `cmake --install`: the static libraries, the public headers, the tools and
# a CMake package, so that another project can
#
#   find_package(dfp REQUIRED)
#   target_link_libraries(app PRIVATE dfp::dfp)
#
# Layout under the prefix: lib/libdfp*.a, include/dfp/{runtime,model,kernels,schema}/...
# (consumers include "runtime/planner.h" as the tree does), bin/dfp-*,
# lib/cmake/dfp/dfpConfig.cmake.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(DFP_INSTALL_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}/dfp")
set(DFP_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/dfp")

# The libraries name the source and build trees as include directories;
# installed, they find their headers under include/dfp instead.
set(DFP_EXPORTED_LIBS dfp dfp_model dfp_io dfp_kernels dfp_schema)
foreach(lib IN LISTS DFP_EXPORTED_LIBS)
  get_target_property(_dirs ${lib} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _dirs)
    continue()
  endif()
  set(_wrapped "")
  foreach(d IN LISTS _dirs)
    if(d MATCHES "^\\$<")
      list(APPEND _wrapped "${d}")
    else()
      list(APPEND _wrapped "$<BUILD_INTERFACE:${d}>")
    endif()
  endforeach()
  list(APPEND _wrapped "$<INSTALL_INTERFACE:${DFP_INSTALL_INCLUDEDIR}>")
  list(REMOVE_DUPLICATES _wrapped)
  set_target_properties(${lib} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_wrapped}")
endforeach()

# The public headers need C++20 (std::span); consumers get it with the target.
target_compile_features(dfp INTERFACE cxx_std_20)

install(TARGETS ${DFP_EXPORTED_LIBS} EXPORT dfpTargets
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT dev)

# The public headers: the C++ and C APIs and what they include, the error
# type, the readers (Scene::from_npz's neighbours) and the ISA switch.
foreach(h runtime/planner.h runtime/scene.h runtime/dfp.h model/config.h
          model/io/error.h model/io/tensor.h model/io/readers.h kernels/kernels.h)
  get_filename_component(_dir "${h}" DIRECTORY)
  install(FILES "${PROJECT_SOURCE_DIR}/${h}" DESTINATION "${DFP_INSTALL_INCLUDEDIR}/${_dir}" COMPONENT dev)
endforeach()

# The tools that exist in this build.
foreach(tool dfp-export dfp-inspect dfp-plan dfp-bench dfp-codegen)
  if(TARGET ${tool})
    install(TARGETS ${tool} RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT tools)
  endif()
endforeach()
install(PROGRAMS "${PROJECT_SOURCE_DIR}/tools/dfp-bench/regress.sh" DESTINATION "${CMAKE_INSTALL_BINDIR}"
        RENAME dfp-bench-regress COMPONENT tools)

# The package. Static libraries carry their private link dependencies, so
# the config finds every imported target the export names.
set(DFP_CONFIG_NEEDS_XSIMD OFF)
if(TARGET xtl)
  set(DFP_CONFIG_NEEDS_XSIMD ON)  # dfp_kernels then links the xsimd target
endif()
install(EXPORT dfpTargets NAMESPACE dfp:: DESTINATION "${DFP_INSTALL_CMAKEDIR}" COMPONENT dev)
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/dfpConfig.cmake.in"
                              "${PROJECT_BINARY_DIR}/cmake/dfpConfig.cmake"
                              INSTALL_DESTINATION "${DFP_INSTALL_CMAKEDIR}")
write_basic_package_version_file("${PROJECT_BINARY_DIR}/cmake/dfpConfigVersion.cmake"
                                 VERSION "${PROJECT_VERSION}" COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/cmake/dfpConfig.cmake" "${PROJECT_BINARY_DIR}/cmake/dfpConfigVersion.cmake"
        DESTINATION "${DFP_INSTALL_CMAKEDIR}" COMPONENT dev)
