cmake_minimum_required(VERSION 3.25)
project(dfp VERSION 0.2.0 LANGUAGES C CXX)

# Release with -O3 unless told otherwise. No -march=native anywhere in the
# library: kernels are compiled once per ISA and chosen at run time.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
add_compile_options(-Wall -Wextra)
# No silent a*b+c -> fma contraction anywhere: every fused multiply-add is
# written out (simd::fmadd), so a value's bits depend only on the code that
# computes it, never on how the compiler treated the body or the tail of a
# loop. GCC contracts C++ by default wherever the target has FMA, which on
# AArch64 is every baseline unit (the runtime, the generated kernels), not
# only the kernel units built with -mfma.
add_compile_options(-ffp-contract=off)

# The public headers: include/dfp/ (<dfp/planner.h>, <dfp/dfp.h>, ...).
include_directories("${PROJECT_SOURCE_DIR}/include")

option(DFP_BUILD_TESTS "Build the test suite" ON)
option(DFP_BUILD_BENCH "Build the benchmarks" ON)

find_package(xsimd 8 REQUIRED)
# Debian's xsimd target names xtl as a link dependency although xsimd is
# header-only and the project uses no xtl: drop it (no libxtl to link).
set_target_properties(xsimd PROPERTIES INTERFACE_LINK_LIBRARIES "")
find_package(FlatBuffers REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# Debian's libzip CMake package insists on the zipcmp/zipmerge/ziptool
# binaries; pkg-config needs only the library.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
if(NOT TARGET libzip::zip)
  add_library(libzip::zip ALIAS PkgConfig::LIBZIP)
endif()
find_package(Threads REQUIRED)
find_package(yaml-cpp REQUIRED)  # Flow Planner's .hydra/config.yaml (model/fp_config.cpp)

add_subdirectory(schema)
add_subdirectory(kernels)
add_subdirectory(model)
add_subdirectory(runtime)
add_subdirectory(codegen)
add_subdirectory(tools)

if(DFP_BUILD_TESTS)
  find_package(doctest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DFP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  # The kernel benchmark's 2-thread rows; the runtime has its own team.
  find_package(OpenMP REQUIRED)
  add_subdirectory(bench)
endif()

# libFuzzer targets of every parser (clang): cmake --preset fuzz, then
# tools/setup/fuzz.sh. Off by default; see tests/fuzz/CMakeLists.txt.
option(DFP_BUILD_FUZZERS "Build the libFuzzer targets (clang, the fuzz preset)" OFF)
if(DFP_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# Installation and the CMake package (find_package(dfp)).
include(cmake/DfpInstall.cmake)
