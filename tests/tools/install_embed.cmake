# cmake -DBUILD_DIR -DSOURCE_DIR -DWORK -DGENERATOR -DCXX -DBUILD_TYPE -P install_embed.cmake
# Installs the build into WORK/prefix, builds examples/embed against it with
# find_package(dfp), makes a tiny model with the installed dfp-export and
# runs the example for 3 cycles.
function(step what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc})\nstdout:\n${out}\nstderr:\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE "${WORK}")
set(prefix "${WORK}/prefix")
step("cmake --install" "${CMAKE_COMMAND}" --install "${BUILD_DIR}" --prefix "${prefix}")
foreach(f lib/libdfp.a lib/libdfp_kernels.a include/dfp/runtime/planner.h include/dfp/runtime/dfp.h
          include/dfp/kernels/kernels.h lib/cmake/dfp/dfpConfig.cmake bin/dfp-bench bin/dfp-plan)
  if(NOT EXISTS "${prefix}/${f}")
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
step("configuring examples/embed against the installed package"
     "${CMAKE_COMMAND}" -S "${SOURCE_DIR}/examples/embed" -B "${WORK}/build" -G "${GENERATOR}"
     "-DCMAKE_PREFIX_PATH=${prefix}" "-DCMAKE_CXX_COMPILER=${CXX}" "-DCMAKE_BUILD_TYPE=${BUILD_TYPE}"
     -DCMAKE_COMPILE_WARNING_AS_ERROR=ON)
step("building examples/embed" "${CMAKE_COMMAND}" --build "${WORK}/build")
step("dfp-export (installed)" "${prefix}/bin/dfp-export" --random --arch dfp --hidden_dim 64 --num_heads 2
     --encoder_depth 1 --decoder_depth 1 --agent_num 4 --lane_num 6 --route_num 2 -o "${WORK}/tiny.dfp")
step("dfp-embed" "${WORK}/build/dfp-embed" --model "${WORK}/tiny.dfp" --cycles 3 --threads 1)
message(STATUS "dfp-embed:\n${out}")
foreach(s "3 cycles at 100 ms" "deadline misses" "latency [ms]: min" "heap allocations inside the loop: 0")
  string(FIND "${out}" "${s}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "expected '${s}' in the output of dfp-embed")
  endif()
endforeach()
