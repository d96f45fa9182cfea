# SIMD kernels and their scalar references.
#
# One translation unit per (kernel, ISA), each compiled with its own flags
# (xsimd's documented dispatch: a functor template in kernels/<op>.h, explicit
# instantiation in kernels/<op>-<isa>.cpp, extern template everywhere else).
# dispatch.cpp is baseline code: it checks the CPU and fills the table.
# No -march=native: the same library runs on any CPU of its architecture.

# The kernels: kernels/kernels.inc, one X(a, op, name, unit, ...) per line; the
# unit of each is compiled once per path (kernels/<unit>-<isa>.cpp).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS kernels.inc)
# (file(READ), not file(STRINGS): each line ends in a backslash, which would
# escape the list separator and join the lines into one element.)
file(READ kernels.inc kernel_text)
string(REGEX MATCHALL "\nX\\(a, [a-z0-9_]+, [a-z0-9_]+, [a-z0-9-]+, " kernel_lines "${kernel_text}")
set(DFP_KERNEL_OPS)
foreach(line IN LISTS kernel_lines)
  string(REGEX REPLACE "^\nX\\(a, [a-z0-9_]+, [a-z0-9_]+, ([a-z0-9-]+), $" "\\1" op "${line}")
  list(APPEND DFP_KERNEL_OPS ${op})
endforeach()
if(NOT DFP_KERNEL_OPS)
  message(FATAL_ERROR "kernels/kernels.inc: no X(a, op, name, unit, ...) entries read")
endif()

add_library(dfp_kernels STATIC dispatch.cpp pack-linear.cpp reference.cpp)

# The ISA paths: kernels/isa.inc, one DFP_ISA_PATH(id, "name", family, arch,
# "flags") per line, the list the C++ expands too. This target builds the
# portable path and those of its CPU family, each path's units with its flags.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64|x86|i[3-6]86)$")
  set(DFP_ISA_FAMILY x86)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  set(DFP_ISA_FAMILY aarch64)
else()
  set(DFP_ISA_FAMILY none)  # the portable path only
endif()
# DFP_KERNEL_GEN_PATHS: the ISA paths (isa.inc ids) dfp-codegen writes sets
# for, of those marked gen that this target builds; empty: all of them. The
# sanitizer presets take avx2 only (their -O1 instrumented AVX-512 sets were
# the largest compiles of CI); a path without sets runs the generic set.
set(DFP_KERNEL_GEN_PATHS "" CACHE STRING "ISA paths to generate kernel sets for (empty: every gen path of kernels/isa.inc)")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS isa.inc)
file(STRINGS isa.inc isa_lines REGEX "^DFP_ISA_PATH\\(")
set(simd_isas)
foreach(line IN LISTS isa_lines)
  if(NOT line MATCHES "^DFP_ISA_PATH\\(([a-z0-9_]+), \"([^\"]*)\", ([a-z0-9_]+), [^,]+, \"([^\"]*)\", [0-9]+, [0-9]+, (gen|none)\\)$")
    message(FATAL_ERROR "kernels/isa.inc: cannot read '${line}'\n"
                        "(want DFP_ISA_PATH(id, \"name\", family, arch, \"flags\", lanes, registers, gen|none) on one line)")
  endif()
  set(generated ${CMAKE_MATCH_5})
  set(isa ${CMAKE_MATCH_1})
  set(family ${CMAKE_MATCH_3})
  separate_arguments(flags UNIX_COMMAND "${CMAKE_MATCH_4}")
  set_property(GLOBAL PROPERTY DFP_KERNEL_ISA_NAME_${isa} "${CMAKE_MATCH_2}")
  if(family STREQUAL "portable")
    set_property(GLOBAL APPEND PROPERTY DFP_KERNEL_ISAS ${isa})
  elseif(family STREQUAL DFP_ISA_FAMILY)
    set_property(GLOBAL APPEND PROPERTY DFP_KERNEL_ISAS ${isa})
    list(APPEND simd_isas ${isa})
    # Every path dfp-codegen can emit for on this target, generated here or not
    # (the tests register one entry per such path: tests/codegen/CMakeLists.txt).
    if(generated STREQUAL "gen")
      set_property(GLOBAL APPEND PROPERTY DFP_KERNEL_GEN_CAPABLE_ISAS ${isa})
    endif()
    # The paths dfp-codegen writes kernel sets for (codegen/CMakeLists.txt).
    if(generated STREQUAL "gen" AND (NOT DFP_KERNEL_GEN_PATHS OR isa IN_LIST DFP_KERNEL_GEN_PATHS))
      set_property(GLOBAL APPEND PROPERTY DFP_KERNEL_GEN_ISAS ${isa})
    endif()
  else()
    continue()
  endif()
  # GCC 12 warns about its own _mm512_undefined_ps() (self-initialised, GCC bug
  # 105593, fixed in 13) wherever xsimd inlines an AVX-512 intrinsic using it.
  if(isa STREQUAL "avx512" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    list(APPEND flags -Wno-maybe-uninitialized)
  endif()
  # One list of flags, also for other per-ISA units (the benchmarks' FMA probe).
  set_property(GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_${isa} "${flags}")
  foreach(op IN LISTS DFP_KERNEL_OPS)
    target_sources(dfp_kernels PRIVATE ${op}-${isa}.cpp)
    if(flags)
      set_source_files_properties(${op}-${isa}.cpp PROPERTIES COMPILE_OPTIONS "${flags}")
    endif()
  endforeach()
endforeach()
# The bf16 GEMM's AVX512-BF16 kernel (kernels/bf16.h): one unit, on x86 only,
# with the avx512 path's flags and -mavx512bf16; dispatch.cpp calls it only
# where cpuid reports AVX512-BF16.
if(DFP_ISA_FAMILY STREQUAL "x86")
  get_property(bf16_flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_avx512)
  list(APPEND bf16_flags -mavx512bf16)
  target_sources(dfp_kernels PRIVATE bf16-gemm-avx512bf16.cpp)
  set_source_files_properties(bf16-gemm-avx512bf16.cpp PROPERTIES COMPILE_OPTIONS "${bf16_flags}")
endif()
# The xsimd paths built here (all but the portable one), for the benchmarks.
set_property(GLOBAL PROPERTY DFP_KERNEL_SIMD_ISAS ${simd_isas})

target_include_directories(dfp_kernels PUBLIC ${PROJECT_SOURCE_DIR})
# -ffp-contract=off comes from the top level: every fused multiply-add is
# written out (simd::fmadd).
# xsimd is header-only and only the kernel units include it (kernels.h does
# not), so it is a private dependency. Its headers are taken rather than the
# imported target: Debian's xsimd 8.1 lists "xtl" in the target's link
# interface without depending on xtl (needed only for XSIMD_ENABLE_XTL_COMPLEX),
# which would put a missing -lxtl on every link line.
if(TARGET xtl)
  target_link_libraries(dfp_kernels PRIVATE xsimd)
else()
  target_include_directories(dfp_kernels SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
endif()

# dfp_add_fma_peak_probes(target): the fp32 FMA-peak probe (bench/kernels) is ISA code, one unit per
# xsimd path this build compiles (kernels/isa.inc), each with the kernels'
# flags of its path, and fma-peak-probes.cpp to find them by Isa.
function(dfp_add_fma_peak_probes target)
  set(dir "${PROJECT_SOURCE_DIR}/bench/kernels")
  target_sources(${target} PRIVATE "${dir}/fma-peak-probes.cpp")
  get_property(isas GLOBAL PROPERTY DFP_KERNEL_SIMD_ISAS)
  foreach(isa IN LISTS isas)
    get_property(flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_${isa})
    target_sources(${target} PRIVATE "${dir}/f32-fma-peak-${isa}.cpp")
    if(flags)
      set_source_files_properties("${dir}/f32-fma-peak-${isa}.cpp" TARGET_DIRECTORY ${target}
                                  PROPERTIES COMPILE_OPTIONS "${flags}")
    endif()
  endforeach()
  # The VDPBF16PS peak (x86: the avx512 flags and -mavx512bf16), for bf16 models.
  if("avx512" IN_LIST isas)
    get_property(flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_avx512)
    target_sources(${target} PRIVATE "${dir}/bf16-dot-peak-avx512bf16.cpp")
    set_source_files_properties("${dir}/bf16-dot-peak-avx512bf16.cpp" TARGET_DIRECTORY ${target}
                                PROPERTIES COMPILE_OPTIONS "${flags};-mavx512bf16")
    set_source_files_properties("${dir}/fma-peak-probes.cpp" TARGET_DIRECTORY ${target}
                                PROPERTIES COMPILE_DEFINITIONS DFP_BF16_PEAK_PROBE=1)
  endif()
  target_include_directories(${target} SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
endfunction()
