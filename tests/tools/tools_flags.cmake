# cmake -DBENCH=... -DPLAN=... -DEXPORT=... [-DSOAK=...] -DCODEGEN=... -DSIZES=include/dfp/sizes.inc -DMODEL=tiny.dfp
#       -DWORK=dir -P tools_flags.cmake
# Every tool's integer and float flags are parsed strictly (tools/common/cli.h):
# a value that would wrap, is out of range, NaN or has trailing characters is a
# usage error naming the flag and the range, never a plan with a wrapped value.
function(expect_error expect_rc message)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  string(REPLACE ";" " " cmd "${ARGN}")
  if(NOT rc EQUAL expect_rc)
    message(FATAL_ERROR "`${cmd}` exited ${rc}, expected ${expect_rc}\nstdout:\n${out}\nstderr:\n${err}")
  endif()
  string(FIND "${err}" "${message}" at)
  if(at EQUAL -1)
    message(FATAL_ERROR "`${cmd}`: expected '${message}' in stderr:\n${err}")
  endif()
endfunction()

set(M --model "${MODEL}")
# 4294967299 = 2^32 + 3: planned with 3 steps before.
expect_error(2 "option --steps expects an integer in 1 .. 1000, got '4294967299'"
             "${PLAN}" ${M} --worst-case --threads 1 --quiet --steps 4294967299)
expect_error(2 "option --threads expects an integer in 1 .. 64, got '4294967298'"
             "${PLAN}" ${M} --worst-case --quiet --threads 4294967298)
expect_error(2 "option --beta expects a number in -3.40282347e+38 .. 3.40282347e+38, got 'nan'"
             "${PLAN}" ${M} --worst-case --threads 1 --quiet --beta nan)
expect_error(2 "option --repeat expects an integer in 0 .. 10000000, got '5x'"
             "${PLAN}" ${M} --worst-case --threads 1 --quiet --repeat 5x)
expect_error(2 "option --runs expects an integer in 1 .. 10000000, got '4294967297'"
             "${BENCH}" ${M} --runs 4294967297)
expect_error(2 "option --threshold (a percentage like 5%) expects a number in 0 .. 1000, got 'inf'"
             "${BENCH}" ${M} --runs 2 --threshold inf%)
expect_error(2 "option --cores (CPU numbers like 0,1) expects an integer in 0 .. 1023, got '4294967296'"
             "${BENCH}" ${M} --runs 2 --cores 0,4294967296)
expect_error(2 "option --hidden_dim expects an integer in 1 .. 4096, got '4294967312'"
             "${EXPORT}" --random --hidden_dim 4294967312 -o "${WORK}/never.dfp")
expect_error(2 "option --seed expects an integer in 0 .. 9223372036854775807, got '-1'"
             "${EXPORT}" --random --seed -1 -o "${WORK}/never.dfp")
expect_error(1 "sizes: hidden_dim expects an integer in 1 .. 4096, got '4294967312'"
             "${CODEGEN}" -o "${WORK}/never" sizes=arch=dfp,hidden_dim=4294967312)
# Every size of the list is a dfp-export flag and a dfp-codegen sizes= key
# with the list's limits.
file(STRINGS "${SIZES}" size_lines REGEX "^DFP_SIZE\\(")
list(LENGTH size_lines n)
if(n LESS 16)
  message(FATAL_ERROR "${SIZES}: read ${n} sizes")
endif()
foreach(line IN LISTS size_lines)
  if(NOT line MATCHES "^DFP_SIZE\\( *([a-z_0-9]+), *(-?[0-9]+), *(-?[0-9]+), *(-?[0-9]+),")
    message(FATAL_ERROR "cannot read '${line}'")
  endif()
  set(name ${CMAKE_MATCH_1})
  set(range "${CMAKE_MATCH_3} .. ${CMAKE_MATCH_4}")
  math(EXPR over "${CMAKE_MATCH_4} + 1")
  expect_error(2 "option --${name} expects an integer in ${range}, got '${over}'"
               "${EXPORT}" --random --${name} ${over} -o "${WORK}/never.dfp")
  expect_error(1 "sizes: ${name} expects an integer in ${range}, got '${over}'"
               "${CODEGEN}" -o "${WORK}/never" sizes=arch=dfp,${name}=${over})
endforeach()

if(SOAK)
  expect_error(2 "option --max-seconds expects a number in 0 .. 10000000, got 'nan'" "${SOAK}" ${M} --max-seconds nan)
  expect_error(2 "option --p99-bound expects a number in 1 .. 1000, got '-1'" "${SOAK}" ${M} --p99-bound -1)
  expect_error(2 "option --p99-bound expects a number in 1 .. 1000, got 'nan'" "${SOAK}" ${M} --p99-bound nan)
  expect_error(2 "option --rss-tolerance expects an integer in 0 .. 1000000, got '-1'" "${SOAK}" ${M} --rss-tolerance -1)
  expect_error(2 "option --step-tolerance expects an integer in 0 .. 1000000, got '-8'" "${SOAK}" ${M} --step-tolerance -8)
  expect_error(2 "option --plans expects an integer in 10 .. 10000000, got '9223372036854775807'"
               "${SOAK}" ${M} --plans 9223372036854775807)
endif()
# A noise tape for 10 steps given to a plan of 9: the error names the file.
expect_error(1 "${NOISE}: noise tape: 'eps_u' has 880 values, expected 800"
             "${PLAN}" ${M} --worst-case --threads 1 --quiet --steps 9 --noise "${NOISE}")

if(EXISTS "${WORK}/never.dfp")
  message(FATAL_ERROR "dfp-export wrote a model from a bad flag")
endif()
