# SIMD kernels and their scalar references.
#
# One translation unit per (kernel, ISA), each compiled with its own flags
# (xsimd's documented dispatch: a functor template in kernels/<unit>.h,
# explicit instantiation in the unit <unit>-<isa>.cpp, extern template
# everywhere else). dispatch.cpp is baseline code: it checks the CPU and fills
# the table. No -march=native: the same library runs on any CPU of its
# architecture.
#
# Which units are generated and which are written by hand (docs/isa.md):
# - generated: the unit of every kernel of kernels.inc on every xsimd path of
#   isa.inc this target builds, written at configure time by configure_file
#   from kernel-unit.cpp.in (CMake only: the aarch64 cross build runs no host
#   program for it) into <build>/kernels/units/<unit>-<isa>.cpp. Each is the
#   explicit instantiation of kernels/<unit>.h for the path's xsimd
#   architecture and <op>__<isa> forwarding to it, compiled with the path's
#   flags;
# - hand-written, kernels/<unit>-scalar.cpp: the portable path's units. Plain
#   C++ loops of their own; that path has no xsimd architecture and
#   instantiates no template;
# - hand-written, named in DFP_KERNEL_HAND_WRITTEN below: an xsimd path's unit
#   that is not uniform, kernels/<unit>-<isa>.cpp, compiled with the path's
#   flags instead of the generated one. f32-gemm-avx512.cpp: it also defines
#   f32_gemm_epilogue__avx512, the avx512 GEMM epilogue out of line for the
#   bf16 kernel. Moved to a unit of its own, the epilogue changed the GEMM's
#   code (GCC inlined it differently into gemm_detail::rows<avx512bw, R> for
#   R = 5, 7, 8, 9, 11), so it stays in the GEMM's unit. f32-gemm-neon.cpp
#   likewise defines f32_gemm_epilogue__neon for the bfdot and fmlal kernels;
# - hand-written with flags of their own, added below the path loop:
#   bf16-gemm-avx512bf16.cpp (the avx512 flags and -mavx512bf16), and on
#   aarch64 bf16-gemm-bfdot.cpp (+bf16) and f16-gemm-fmlal.cpp (+fp16fml).

# The kernels: kernels/kernels.inc, one X(a, op, name, unit, (parameters),
# (arguments)) per line; the unit of each is compiled once per path.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS kernels.inc)
# (file(READ), not file(STRINGS): each line ends in a backslash, which would
# escape the list separator and join the lines into one element.)
file(READ kernels.inc kernel_text)
set(kernel_entry "\nX\\(a, ([a-z0-9_]+), [a-z0-9_]+, ([a-z0-9-]+), (\\([^()]*\\)), \\(([^()]*)\\)\\)")
string(REGEX MATCHALL "${kernel_entry}" kernel_lines "${kernel_text}")
set(DFP_KERNEL_UNITS)
foreach(line IN LISTS kernel_lines)
  string(REGEX MATCH "^${kernel_entry}$" line "${line}")
  set(unit ${CMAKE_MATCH_2})
  list(APPEND DFP_KERNEL_UNITS ${unit})
  set(kernel_op_${unit} ${CMAKE_MATCH_1})
  set(kernel_params_${unit} "${CMAKE_MATCH_3}")
  set(kernel_args_${unit} "${CMAKE_MATCH_4}")
endforeach()
# Every entry read, or the build would miss its units.
string(REGEX MATCHALL "\nX\\(a, " entries "${kernel_text}")
list(LENGTH entries entry_count)
list(LENGTH DFP_KERNEL_UNITS unit_count)
if(unit_count EQUAL 0 OR NOT unit_count EQUAL entry_count)
  message(FATAL_ERROR "kernels/kernels.inc: read ${unit_count} of its ${entry_count} entries (want X(a, op, name, unit, "
                      "(parameters), (arguments)) on one line, no parentheses inside the two lists)")
endif()

# The xsimd paths' hand-written units, <unit>-<isa> (see above).
set(DFP_KERNEL_HAND_WRITTEN f32-gemm-avx512 f32-gemm-neon)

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
set(all_isas)
foreach(line IN LISTS isa_lines)
  if(NOT line MATCHES "^DFP_ISA_PATH\\(([a-z0-9_]+), \"([^\"]*)\", ([a-z0-9_]+), ([^,]+), \"([^\"]*)\", [0-9]+, [0-9]+, (gen|none)\\)$")
    message(FATAL_ERROR "kernels/isa.inc: cannot read '${line}'\n"
                        "(want DFP_ISA_PATH(id, \"name\", family, arch, \"flags\", lanes, registers, gen|none) on one line)")
  endif()
  set(generated ${CMAKE_MATCH_6})
  set(isa ${CMAKE_MATCH_1})
  list(APPEND all_isas ${isa})
  set(family ${CMAKE_MATCH_3})
  set(arch "${CMAKE_MATCH_4}")
  set(isa_flags "${CMAKE_MATCH_5}")
  separate_arguments(flags UNIX_COMMAND "${isa_flags}")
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
  set(units)
  # kernel-unit.cpp.in's @DFP_ISA@, @DFP_ARCH@ and @DFP_FLAGS@: this path's; the others per kernel.
  set(DFP_ISA ${isa})
  set(DFP_ARCH "${arch}")
  set(DFP_FLAGS "${isa_flags}")
  if(NOT DFP_FLAGS)
    set(DFP_FLAGS "none (baseline)")
  endif()
  foreach(unit IN LISTS DFP_KERNEL_UNITS)
    if(family STREQUAL "portable" OR "${unit}-${isa}" IN_LIST DFP_KERNEL_HAND_WRITTEN)
      list(APPEND units ${unit}-${isa}.cpp)
      file(REMOVE "${CMAKE_CURRENT_BINARY_DIR}/units/${unit}-${isa}.cpp")  # one generated before
      continue()
    endif()
    set(DFP_UNIT ${unit})
    set(DFP_OP ${kernel_op_${unit}})
    string(TOUPPER "${DFP_OP}" DFP_OP_UPPER)
    set(DFP_PARAMS "${kernel_params_${unit}}")
    # One parameter a line where the signature would pass 120 columns.
    string(LENGTH "void ${DFP_OP}__${isa}${DFP_PARAMS} {" length)
    if(length GREATER 120)
      string(REPLACE ", " ",\n    " DFP_PARAMS "${DFP_PARAMS}")
    endif()
    set(DFP_ARGS "${kernel_args_${unit}}")
    set(f "${CMAKE_CURRENT_BINARY_DIR}/units/${unit}-${isa}.cpp")
    configure_file(kernel-unit.cpp.in "${f}" @ONLY)
    list(APPEND units "${f}")
  endforeach()
  target_sources(dfp_kernels PRIVATE ${units})
  if(flags)
    set_source_files_properties(${units} PROPERTIES COMPILE_OPTIONS "${flags}")
  endif()
endforeach()
# Each name of DFP_KERNEL_HAND_WRITTEN is a kernel and a path of the lists, with its file.
foreach(name IN LISTS DFP_KERNEL_HAND_WRITTEN)
  set(known OFF)
  foreach(unit IN LISTS DFP_KERNEL_UNITS)
    foreach(isa IN LISTS all_isas)
      if(name STREQUAL "${unit}-${isa}")
        set(known ON)
      endif()
    endforeach()
  endforeach()
  if(NOT known OR NOT EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp")
    message(FATAL_ERROR "kernels/CMakeLists.txt: DFP_KERNEL_HAND_WRITTEN names '${name}' (want <unit>-<isa> of a kernel "
                        "of kernels/kernels.inc and a path of kernels/isa.inc, written in kernels/${name}.cpp)")
  endif()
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
# The aarch64 bf16 and fp16 GEMMs (kernels/bf16.h, kernels/f16.h): one unit
# each, Armv8.2-A (GCC 12's arm_neon.h declares the intrinsics for it) plus
# the one extension it needs. Their code is integer and NEON arithmetic, no
# atomics (the Armv8.1 LSE ones -march=armv8.2-a would allow); dispatch.cpp
# calls each only where the kernel reports it (HWCAP2_BF16, HWCAP_ASIMDFHM).
if(DFP_ISA_FAMILY STREQUAL "aarch64")
  target_sources(dfp_kernels PRIVATE bf16-gemm-bfdot.cpp f16-gemm-fmlal.cpp)
  set_source_files_properties(bf16-gemm-bfdot.cpp PROPERTIES COMPILE_OPTIONS "-march=armv8.2-a+bf16")
  set_source_files_properties(f16-gemm-fmlal.cpp PROPERTIES COMPILE_OPTIONS "-march=armv8.2-a+fp16fml")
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
