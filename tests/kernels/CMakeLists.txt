# Every kernel on every ISA path the machine has, against kernels/reference.
dfp_add_test(test_kernels NO_CTEST
  SOURCES test_attention.cpp test_dispatch.cpp test_gemm.cpp test_gemm_bf16.cpp test_reference.cpp test_rowwise.cpp
  LIBS dfp_kernels)
# The native bf16/fp16 kernels' cases have their own entries below (skipped
# without the instructions).
add_test(NAME test_kernels COMMAND test_kernels "--test-case-exclude=avx512bf16 kernel*,bfdot kernel*,fmlal kernel*")
set_tests_properties(test_kernels PROPERTIES SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE})

# DFP_ISA at first use: the test case runs alone so nothing forced a path
# before it. Every path built here (kernels/isa.inc) by name: the ones the CPU
# runs must serve every kernel, the others give the exact error; "bogus"
# checks the error for a name that is no path.
get_property(isas GLOBAL PROPERTY DFP_KERNEL_ISAS)
foreach(isa IN LISTS isas ITEMS bogus)
  get_property(value GLOBAL PROPERTY DFP_KERNEL_ISA_NAME_${isa})
  if(NOT value)
    set(value ${isa})
  endif()
  add_test(NAME test_kernels_dfp_isa_${isa} COMMAND test_kernels "--test-case=DFP_ISA*")
  set_tests_properties(test_kernels_dfp_isa_${isa} PROPERTIES ENVIRONMENT "DFP_ISA=${value}")
endforeach()

# The avx512bf16 kernel alone: skipped (CTest) on a CPU without AVX512-BF16.
add_test(NAME test_kernels_bf16_avx512bf16 COMMAND test_kernels "--test-case=avx512bf16 kernel*")
# (a filter that matched no case would pass: fail on doctest's "test cases: 0 |")
set_tests_properties(test_kernels_bf16_avx512bf16 PROPERTIES SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE}
                     FAIL_REGULAR_EXPRESSION "test cases: +0 \\|")

# The aarch64 bf16 (BFDOT) and fp16 (FMLAL) kernels alone: skipped (CTest)
# on a CPU without FEAT_BF16 / FEAT_FHM (QEMU_CPU=cortex-a72 under qemu-user).
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$")
  add_test(NAME test_kernels_bf16_bfdot COMMAND test_kernels "--test-case=bfdot kernel*")
  add_test(NAME test_kernels_f16_fmlal COMMAND test_kernels "--test-case=fmlal kernel*")
  set_tests_properties(test_kernels_bf16_bfdot test_kernels_f16_fmlal PROPERTIES
                       SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE} FAIL_REGULAR_EXPRESSION "test cases: +0 \\|")
endif()
