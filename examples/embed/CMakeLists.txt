# A program that embeds the planner the way a vehicle stack would, built
# against an installed dfp (cmake --install), not against the source tree:
#
#   cmake --install build/release --prefix /opt/dfp
#   cmake -S examples/embed -B build/embed -G Ninja -DCMAKE_PREFIX_PATH=/opt/dfp
#   cmake --build build/embed
#   build/embed/dfp-embed --model model.dfp --cycles 100
cmake_minimum_required(VERSION 3.25)
project(dfp_embed LANGUAGES CXX)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(dfp 0.1 REQUIRED)

add_executable(dfp-embed main.cpp)
target_compile_options(dfp-embed PRIVATE -Wall -Wextra)
target_link_libraries(dfp-embed PRIVATE dfp::dfp)
