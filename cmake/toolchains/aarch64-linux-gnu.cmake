# Cross build for 64-bit Arm Linux (Armv8-A: Cortex-A72/A76/A78AE, Neoverse)
# on a Debian x86-64 machine, with Debian's cross compiler and the arm64
# libraries of multiarch; tools/setup/deps-aarch64.sh installs both.
#
#   cmake --preset aarch64 && cmake --build --preset aarch64 && ctest --preset aarch64
#
# or by hand: cmake -S . -B build/aarch64 -G Ninja --toolchain cmake/toolchains/aarch64-linux-gnu.cmake
#
# The programs the build runs (dfp-codegen, dfp-export making test models) and
# the tests run under qemu-user: CMake puts CMAKE_CROSSCOMPILING_EMULATOR
# before every target executable in custom commands and add_test. The arm64
# loader and libraries of multiarch are at their own paths on the host
# (/lib/ld-linux-aarch64.so.1, /usr/lib/aarch64-linux-gnu), which the
# binaries name, so qemu needs no -L prefix.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64)

# CMAKE_LIBRARY_ARCHITECTURE makes find_package and find_library look in the
# arm64 multiarch directories (/usr/lib/aarch64-linux-gnu and its cmake/)
# besides the architecture-independent ones (/usr/include, /usr/share); the
# compiler searches the same. pkg-config (libzip) is told the same. Programs
# such as flatc are the host's.
set(ENV{PKG_CONFIG_LIBDIR} /usr/lib/aarch64-linux-gnu/pkgconfig:/usr/share/pkgconfig)

# libyaml-cpp-dev:arm64 cannot be installed beside the native one (not
# Multi-Arch: same); tools/setup/deps-aarch64.sh unpacks it here instead.
set(_dfp_yaml "${CMAKE_CURRENT_LIST_DIR}/../../build/aarch64-deps/usr/lib/aarch64-linux-gnu/cmake/yaml-cpp")
if(EXISTS "${_dfp_yaml}/yaml-cpp-config.cmake")
  get_filename_component(_dfp_yaml "${_dfp_yaml}" REALPATH)
  set(yaml-cpp_DIR "${_dfp_yaml}" CACHE PATH "yaml-cpp for arm64, unpacked by tools/setup/deps-aarch64.sh" FORCE)
endif()
