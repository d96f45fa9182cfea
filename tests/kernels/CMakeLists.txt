# Every kernel on every ISA path the machine has, against kernels/reference.
dfp_add_test(test_kernels
  SOURCES test_attention.cpp test_dispatch.cpp test_gemm.cpp test_reference.cpp test_rowwise.cpp
  LIBS dfp_kernels)

# DFP_ISA at first use: the test case runs alone so nothing forced a path
# before it. "bogus" checks the error message; an unsupported name would too.
foreach(value scalar avx2 bogus)
  add_test(NAME test_kernels_dfp_isa_${value} COMMAND test_kernels "--test-case=DFP_ISA*")
  set_tests_properties(test_kernels_dfp_isa_${value} PROPERTIES ENVIRONMENT "DFP_ISA=${value}")
endforeach()
