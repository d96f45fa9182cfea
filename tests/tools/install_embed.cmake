# cmake -DBUILD_DIR -DSOURCE_DIR -DWORK -DGENERATOR -DCC -DCXX -DBUILD_TYPE -DVERSION -DHAVE_SOAK -P install_embed.cmake
# What an embedder does with the package, from the installed files alone:
# installs the build into WORK/prefix, checks what is (and is not) there,
# builds examples/c with `pkg-config --cflags --libs dfp` (C99, the shared
# library), examples/embed with find_package(dfp) as C++17 (dfp::dfp, shared)
# and as C++20 (dfp::dfp_static), compiles every installed C++ header as
# C++17, makes a tiny model with the installed dfp-export and runs all three.
function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "${what} failed (${rc})\n${cmd}\nstdout:\n${out}\nstderr:\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()
function(expect_in text what)
  foreach(s IN LISTS ARGN)
    string(FIND "${text}" "${s}" at)
    if(at EQUAL -1)
      message(FATAL_ERROR "expected '${s}' in the output of ${what}:\n${text}")
    endif()
  endforeach()
endfunction()

file(REMOVE_RECURSE "${WORK}")
set(prefix "${WORK}/prefix")
# dfp-soak (bench/soak) exists when the build has the benchmarks (-DHAVE_SOAK=1).
set(SOAK "")
if(HAVE_SOAK)
  set(SOAK "${prefix}/bin/dfp-soak")
endif()
step("cmake --install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}")

# ---- the files -------------------------------------------------------------
# GNUInstallDirs' libdir: lib, or lib/<multiarch> for a /usr prefix.
file(GLOB pc_files "${prefix}/lib*/pkgconfig/dfp.pc" "${prefix}/lib/*/pkgconfig/dfp.pc")
list(GET pc_files 0 pc)
get_filename_component(libdir "${pc}" DIRECTORY)
get_filename_component(libdir "${libdir}" DIRECTORY)
string(REGEX MATCH "^([0-9]+)\\.([0-9]+)" _ "${VERSION}")
set(soname "libdfp.so.${CMAKE_MATCH_1}.${CMAKE_MATCH_2}")
foreach(f "${libdir}/libdfp.so" "${libdir}/${soname}" "${libdir}/libdfp.so.${VERSION}" "${libdir}/libdfp.a"
          "${libdir}/cmake/dfp/dfpConfig.cmake" "${prefix}/include/dfp/dfp.h"
          "${prefix}/include/dfp/planner.h" "${prefix}/include/dfp/guidance.h" "${prefix}/include/dfp/scene.h"
          "${prefix}/include/dfp/realtime.h" "${prefix}/include/dfp/config.h"
          "${prefix}/include/dfp/error.h" "${prefix}/share/doc/dfp/scene.md" "${prefix}/bin/dfp-export"
          "${prefix}/bin/dfp-plan" "${prefix}/bin/dfp-inspect" "${prefix}/bin/dfp-bench" ${SOAK})
  if(NOT EXISTS "${f}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
find_program(READELF readelf REQUIRED)
step("readelf -d libdfp.so" "${READELF}" -d "${libdir}/libdfp.so.${VERSION}")
expect_in("${out}" "readelf -d libdfp.so" "Library soname: [${soname}]")
# Only the public API: no internal header, and none that names an internal type.
file(GLOB_RECURSE headers RELATIVE "${prefix}/include/dfp" "${prefix}/include/dfp/*")
list(SORT headers)
set(public config.h dfp.h error.h export.h guidance.h phases.inc planner.h realtime.h scene.h sizes.inc)
if(NOT headers STREQUAL public)
  message(FATAL_ERROR "installed headers: ${headers}\nexpected exactly: ${public}")
endif()
foreach(h IN LISTS headers)
  file(READ "${prefix}/include/dfp/${h}" text)
  foreach(internal "ModelFile" "BoundWeights" "<span>" "kernels/" "readers.h" "session.h" "#include \""
                   "kMixerTokens" "TensorSpec" "SizeField")
    string(FIND "${text}" "${internal}" at)
    if(NOT at EQUAL -1)
      message(FATAL_ERROR "installed ${h} names '${internal}'")
    endif()
  endforeach()
endforeach()

# ---- what libdfp.so exports: the API only ----------------------------------
# Every defined dynamic symbol is a C API function (dfp_*) or belongs to one of
# the public C++ types and functions (include/dfp/*.h, DFP_EXPORT): nothing of
# the thread team, the kernels, the session or the readers.
find_program(NM nm REQUIRED)
step("nm -D libdfp.so" "${NM}" -D --defined-only -C "${libdir}/libdfp.so.${VERSION}")
string(REPLACE "\n" ";" symbols "${out}")
set(n_c 0)
set(n_cxx 0)
foreach(line IN LISTS symbols)
  if(line STREQUAL "")
    continue()
  endif()
  string(REGEX REPLACE "^[0-9a-f]+ [A-Za-z] " "" sym "${line}")
  if(sym MATCHES "^dfp_[a-z0-9_]+$")
    math(EXPR n_c "${n_c} + 1")
  elseif(sym MATCHES "^(typeinfo for |typeinfo name for |vtable for )?dfp::(Model|Planner|Scene|Error|Config|Guidance|StopGuidance|CenterlineGuidance|StartGuidance)(::|$| )"
         OR sym MATCHES "^dfp::(arch_name|default_config|make_guidance|set_log_handler|library_version|supported_schema_version|scene_shape|is_ignored_scene_key|lock_memory)\\(")
    math(EXPR n_cxx "${n_cxx} + 1")
  elseif(sym MATCHES "^(DFP_|_init$|_fini$|_edata$|_end$|__bss_start$)")
    # the version node and the linker's own
  else()
    message(FATAL_ERROR "libdfp.so exports '${sym}', which is not the public API")
  endif()
endforeach()
message(STATUS "libdfp.so exports ${n_c} C functions and ${n_cxx} C++ symbols of the public API")
if(n_c LESS 30 OR n_cxx LESS 10)
  message(FATAL_ERROR "libdfp.so exports ${n_c} C and ${n_cxx} C++ API symbols: too few, the API is missing")
endif()

# ---- the installed dfp-codegen reads the installed templates ----------------
if(EXISTS "${prefix}/bin/dfp-codegen")
  if(NOT EXISTS "${prefix}/share/dfp/codegen/templates/kernel-set.cc.in")
    message(FATAL_ERROR "not installed: ${prefix}/share/dfp/codegen/templates/kernel-set.cc.in")
  endif()
  # A copy of the installed tree under another name: the templates it reads
  # are the copy's, found from its own bin/, not the source tree's.
  file(MAKE_DIRECTORY "${WORK}/gen")
  file(COPY "${prefix}/bin/dfp-codegen" DESTINATION "${WORK}/moved/bin")
  file(COPY "${prefix}/share/dfp/codegen/templates" DESTINATION "${WORK}/moved/share/dfp/codegen")
  file(APPEND "${WORK}/moved/share/dfp/codegen/templates/kernel-set.cc.in" "// from the moved copy\n")
  step("dfp-codegen (installed, moved)" "${WORK}/moved/bin/dfp-codegen" -o "${WORK}/gen" --isa avx2
       "sizes=arch=dfp,hidden_dim=64,num_heads=2,encoder_depth=1,decoder_depth=1,agent_num=4,lane_num=6,route_num=2")
  file(GLOB gen_sets "${WORK}/gen/gen_set_0_*.cpp")
  list(LENGTH gen_sets n_sets)
  if(NOT n_sets EQUAL 1)
    message(FATAL_ERROR "the installed dfp-codegen wrote ${n_sets} sets into ${WORK}/gen, expected 1")
  endif()
  file(READ "${gen_sets}" gen_text)
  expect_in("${gen_text}" "the set the installed dfp-codegen wrote" "// from the moved copy")
endif()

# ---- a model, made with the installed tool ---------------------------------
step("dfp-export (installed)" "${prefix}/bin/dfp-export" --random --arch dfp --hidden_dim 64 --num_heads 2
     --encoder_depth 1 --decoder_depth 1 --agent_num 4 --lane_num 6 --route_num 2 -o "${WORK}/tiny.dfp")

# ---- C, pkg-config ---------------------------------------------------------
find_program(PKG_CONFIG pkg-config REQUIRED)
step("pkg-config" "${CMAKE_COMMAND}" -E env "PKG_CONFIG_PATH=${libdir}/pkgconfig" "${PKG_CONFIG}" --cflags --libs dfp)
string(STRIP "${out}" pc_flags)
separate_arguments(pc_flags UNIX_COMMAND "${pc_flags}")
step("pkg-config --static" "${CMAKE_COMMAND}" -E env "PKG_CONFIG_PATH=${libdir}/pkgconfig" "${PKG_CONFIG}" --static
     --libs dfp)
expect_in("${out}" "pkg-config --static --libs dfp" "-ldfp" "-lzip" "-lstdc++" "-lpthread")
# A sanitizer build's test environment passes its flags (CMakePresets.json):
# the program must link the sanitizer runtime the libraries need.
separate_arguments(env_flags UNIX_COMMAND "$ENV{CXXFLAGS} $ENV{LDFLAGS}")
step("cc examples/c (C99, pkg-config)" "${CC}" -std=c99 -pedantic -Wall -Wextra -Werror ${env_flags}
     "${SOURCE_DIR}/examples/c/main.c" ${pc_flags} "-Wl,-rpath,${libdir}" -o "${WORK}/dfp-embed-c")
step("dfp-embed-c" "${WORK}/dfp-embed-c" "${WORK}/tiny.dfp" - 2)
message(STATUS "dfp-embed-c:\n${out}")
expect_in("${out}" "dfp-embed-c" "dfp ${VERSION} (model-file schema" "dfp-D64-H2-E1-L1-" "2 plans of 80 points"
          "last plan [ms]: normalise ")

# ---- C++: every installed header alone as C++17 ------------------------------
set(tu "${WORK}/headers.cpp")
file(WRITE "${tu}" "")
foreach(h IN LISTS headers)
  if(h MATCHES "\\.h$")
    file(APPEND "${tu}" "#include <dfp/${h}>\n")
  endif()
endforeach()
file(APPEND "${tu}" "int main() { return 0; }\n")
step("the installed headers as C++17" "${CXX}" -std=c++17 -pedantic -Wall -Wextra -Werror -fsyntax-only
     "-I${prefix}/include" "${tu}")

# ---- C++17 (shared) and C++20 (static), find_package -------------------------
foreach(variant "17;OFF" "20;ON")
  list(GET variant 0 std)
  list(GET variant 1 static)
  set(build "${WORK}/embed-${std}")
  step("configuring examples/embed (C++${std}, static ${static}) against the installed package"
       "${CMAKE_COMMAND}" -S "${SOURCE_DIR}/examples/embed" -B "${build}" -G "${GENERATOR}"
       "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_CXX_COMPILER=${CXX}" "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}"
       "-DCMAKE_CXX_STANDARD=${std}" "-DDFP_EMBED_STATIC=${static}" -DCMAKE_COMPILE_WARNING_AS_ERROR=ON)
  step("building examples/embed (C++${std})" "${CMAKE_COMMAND}" --build "${build}" --verbose)
  if(static)
    set(lib "${libdir}/libdfp.a")
  else()
    set(lib "${libdir}/libdfp.so")
  endif()
  expect_in("${out}" "the build of examples/embed (C++${std})" "-std=c++${std}" "${lib}")
  step("dfp-embed (C++${std})" "${build}/dfp-embed" --model "${WORK}/tiny.dfp" --cycles 3 --period-ms 50
       --threads 2)
  message(STATUS "dfp-embed (C++${std}, static ${static}):\n${out}")
  expect_in("${out}" "dfp-embed" "3 cycles at 50 ms" "deadline misses" "latency [ms]: min"
            "heap allocations inside the loop: 0" "planner threads' CPU time outside plan(): ")
endforeach()
