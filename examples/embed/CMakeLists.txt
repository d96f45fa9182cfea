# A program that embeds the planner the way a vehicle stack would, built
# against an installed dfp (cmake --install), not against the source tree:
#
#   cmake --install build/release --prefix /opt/dfp
#   cmake -S examples/embed -B build/embed -G Ninja -DCMAKE_PREFIX_PATH=/opt/dfp
#   cmake --build build/embed
#   build/embed/dfp-embed --model model.dfp --cycles 100
#
# dfp::dfp is the shared library (libdfp.so); -DDFP_EMBED_STATIC=ON links the
# static one (dfp::dfp_static) instead. C++17 is all the headers need.
cmake_minimum_required(VERSION 3.16)
project(dfp_embed LANGUAGES CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17 CACHE STRING "C++ standard of the example")
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
option(DFP_EMBED_STATIC "Link the static dfp library" OFF)

find_package(dfp 0.2 REQUIRED)

add_executable(dfp-embed main.cpp)
target_compile_options(dfp-embed PRIVATE -Wall -Wextra -pedantic)
if(DFP_EMBED_STATIC)
  target_link_libraries(dfp-embed PRIVATE dfp::dfp_static)
else()
  target_link_libraries(dfp-embed PRIVATE dfp::dfp)
endif()
