# The installed package: `cmake --install build/release --prefix /opt/dfp` gives
#
#   lib/libdfp.so.0.2 (SONAME; libdfp.so -> it)  the shared library: the C and C++ API
#   lib/libdfp.a                                 the same code as one static archive
#   lib/pkgconfig/dfp.pc                         cc app.c $(pkg-config --cflags --libs dfp)
#   lib/cmake/dfp/                               find_package(dfp): dfp::dfp (shared), dfp::dfp_static
#   include/dfp/{dfp.h,planner.h,guidance.h,scene.h,config.h,error.h,realtime.h,export.h,sizes.inc,phases.inc}
#   bin/dfp-*                                    the tools
#   share/doc/dfp/scene.md                       the scene format
#
# The headers are the public API only (an opaque Model, Planner, Scene, Plan,
# options, errors; the C API), C++17 and C99; consumers include
# <dfp/planner.h> or <dfp/dfp.h>. Both libraries hold every object of
# the runtime (dfp, dfp_model, dfp_io, dfp_kernels): a consumer links one
# library, and needs nothing else to find (the shared one carries its own
# dependencies; the static one names libzip, libstdc++, libm and threads).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(DFP_INSTALL_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}")
set(DFP_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/dfp")
# ABI: a 0.x minor version may change it, so the SONAME carries major.minor.
set(DFP_SOVERSION "${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}")

set(DFP_RUNTIME_LIBS dfp dfp_model dfp_io dfp_kernels)
# The objects of both libraries are compiled with hidden visibility: what
# libdfp.so exports is what the public headers mark DFP_EXPORT
# (include/dfp/export.h; tests/tools/install_embed.cmake checks nm -D). The
# tests and tools link the static targets and are not affected.
set_target_properties(${DFP_RUNTIME_LIBS} PROPERTIES CXX_VISIBILITY_PRESET hidden C_VISIBILITY_PRESET hidden
                                                     VISIBILITY_INLINES_HIDDEN ON)
set(_objects "")
foreach(lib IN LISTS DFP_RUNTIME_LIBS)
  list(APPEND _objects "$<TARGET_OBJECTS:${lib}>")
endforeach()

# The shared library exports the public API only: its objects are compiled
# with hidden visibility and the API says DFP_EXPORT (include/dfp/export.h);
# the version script keeps what other libraries' templates instantiate local
# (FlatBuffers, nlohmann_json, libstdc++). It links its own dependencies.
add_library(dfp_shared SHARED ${_objects})
target_link_libraries(dfp_shared PRIVATE libzip::zip Threads::Threads m)
set_target_properties(dfp_shared PROPERTIES OUTPUT_NAME dfp LINKER_LANGUAGE CXX VERSION "${PROJECT_VERSION}" SOVERSION "${DFP_SOVERSION}"
                                            EXPORT_NAME dfp LINK_DEPENDS "${PROJECT_SOURCE_DIR}/cmake/dfp.map")
target_link_options(dfp_shared PRIVATE "LINKER:--version-script=${PROJECT_SOURCE_DIR}/cmake/dfp.map"
                    "LINKER:--no-undefined")

add_library(dfp_static STATIC ${_objects})
set_target_properties(dfp_static PROPERTIES OUTPUT_NAME dfp LINKER_LANGUAGE CXX EXPORT_NAME dfp_static)
# Plain library names: the exported target then needs no imported target of
# the consumer's (a static archive's dependencies are the consumer's link line).
target_link_libraries(dfp_static PRIVATE zip Threads::Threads m)

foreach(lib dfp_shared dfp_static)
  target_include_directories(${lib} INTERFACE "$<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>"
                                               "$<INSTALL_INTERFACE:${DFP_INSTALL_INCLUDEDIR}>")
  target_compile_features(${lib} INTERFACE cxx_std_17)
  foreach(dep IN LISTS DFP_RUNTIME_LIBS)
    add_dependencies(${lib} ${dep})
  endforeach()
endforeach()

install(TARGETS dfp_shared dfp_static EXPORT dfpTargets
        LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT runtime NAMELINK_COMPONENT dev
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" COMPONENT dev)

# The public headers: include/dfp/, the C and C++ APIs and what they include.
install(DIRECTORY "${PROJECT_SOURCE_DIR}/include/dfp" DESTINATION "${DFP_INSTALL_INCLUDEDIR}" COMPONENT dev)
install(FILES "${PROJECT_SOURCE_DIR}/docs/scene.md" DESTINATION "${CMAKE_INSTALL_DOCDIR}" COMPONENT dev)

# The tools that exist in this build.
foreach(tool dfp-export dfp-inspect dfp-plan dfp-bench dfp-batch dfp-soak dfp-codegen dfp-accuracy)
  if(TARGET ${tool})
    install(TARGETS ${tool} RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT tools)
  endif()
endforeach()
# dfp-codegen's templates, where an installed dfp-codegen looks for them
# (share/dfp/codegen/templates beside its bin/; codegen/main.cpp).
if(TARGET dfp-codegen)
  install(DIRECTORY "${PROJECT_SOURCE_DIR}/codegen/templates" DESTINATION "${CMAKE_INSTALL_DATADIR}/dfp/codegen"
          COMPONENT tools)
endif()
install(PROGRAMS "${PROJECT_SOURCE_DIR}/tools/dfp-bench/regress.sh" DESTINATION "${CMAKE_INSTALL_BINDIR}"
        RENAME dfp-bench-regress COMPONENT tools)

# pkg-config: prefix relative to the .pc file, so the package may be moved
# or installed with --prefix.
file(RELATIVE_PATH DFP_PC_PREFIX "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" DFP_PC_PREFIX "${DFP_PC_PREFIX}")
configure_file("${PROJECT_SOURCE_DIR}/cmake/dfp.pc.in" "${PROJECT_BINARY_DIR}/cmake/dfp.pc" @ONLY)
install(FILES "${PROJECT_BINARY_DIR}/cmake/dfp.pc" DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig" COMPONENT dev)

# The CMake package.
install(EXPORT dfpTargets NAMESPACE dfp:: DESTINATION "${DFP_INSTALL_CMAKEDIR}" COMPONENT dev)
configure_package_config_file("${PROJECT_SOURCE_DIR}/cmake/dfpConfig.cmake.in"
                              "${PROJECT_BINARY_DIR}/cmake/dfpConfig.cmake"
                              INSTALL_DESTINATION "${DFP_INSTALL_CMAKEDIR}")
write_basic_package_version_file("${PROJECT_BINARY_DIR}/cmake/dfpConfigVersion.cmake"
                                 VERSION "${PROJECT_VERSION}" COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/cmake/dfpConfig.cmake" "${PROJECT_BINARY_DIR}/cmake/dfpConfigVersion.cmake"
        DESTINATION "${DFP_INSTALL_CMAKEDIR}" COMPONENT dev)
