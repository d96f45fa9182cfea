# The kernel sets, generated and generic, through one suite: whole plans
# (golden cases), every block against the fp64 reference, every generated
# fixed-shape kernel against the reference and the run-time-sized kernels.
# One CTest entry per ISA path dfp-codegen emits for on this target
# (test_codegen_<path>, test_linears_<path>; DFP_TEST_GEN_PATH names it,
# tests/codegen/gen_path.h): an entry whose path this CPU lacks or this
# build does not generate (DFP_KERNEL_GEN_PATHS) is reported skipped; one
# whose path is generated fails without the golden and odd sizes' sets.
get_property(gen_dir GLOBAL PROPERTY DFP_GENERATED_DIR)
get_property(gen_capable GLOBAL PROPERTY DFP_KERNEL_GEN_CAPABLE_ISAS)
if(gen_dir)
  dfp_add_test(test_codegen NO_CTEST SOURCES test_codegen.cpp LIBS dfp dfp_fp_config)
  add_dependencies(test_codegen dfp_generated_kernels)
  target_include_directories(test_codegen PRIVATE "${gen_dir}")
  dfp_test_gen_paths(test_codegen)

  # test_linears: every fixed-shape kernel of the generated sets (the sets'
  # own tables, KernelSet::linears, compiled in the sets' units) against the
  # reference, with sentinels past each output row.
  dfp_add_test(test_linears NO_CTEST SOURCES test_linears.cpp LIBS dfp)
  add_dependencies(test_linears dfp_generated_kernels)
  target_include_directories(test_linears PRIVATE "${gen_dir}")
  dfp_test_gen_paths(test_linears)
  # DFP_TEST_BF16_SETS: the build generated the avx512bf16 sets (codegen/CMakeLists.txt).
  get_property(bf16_sets GLOBAL PROPERTY DFP_KERNEL_BF16_SETS)
  if(bf16_sets)
    target_compile_definitions(test_linears PRIVATE DFP_TEST_BF16_SETS=1)
  else()
    target_compile_definitions(test_linears PRIVATE DFP_TEST_BF16_SETS=0)
  endif()
endif()
foreach(suite test_codegen test_linears)
  foreach(isa IN LISTS gen_capable)
    get_property(name GLOBAL PROPERTY DFP_KERNEL_ISA_NAME_${isa})
    if(gen_dir)
      # test_linears' avx512bf16 case has its own entry (below).
      set(filter)
      if(suite STREQUAL "test_linears")
        set(filter "--test-case-exclude=*avx512bf16*")
      endif()
      add_test(NAME ${suite}_${isa} COMMAND ${suite} ${filter})
      set_tests_properties(${suite}_${isa} PROPERTIES ENVIRONMENT "DFP_TEST_GEN_PATH=${name}"
                                                      SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE})
    else()
      # No generated kernels in this build (DFP_KERNEL_MODELS=""): shown as not run.
      add_test(NAME ${suite}_${isa} COMMAND ${CMAKE_COMMAND} -E true)
      set_tests_properties(${suite}_${isa} PROPERTIES DISABLED TRUE)
    endif()
  endforeach()
endforeach()
# The avx512bf16 sets' kernels (the x86 targets only: they extend the avx512
# path): skipped without AVX512-BF16 or without the sets in this build.
if("avx512" IN_LIST gen_capable)
  if(gen_dir)
    add_test(NAME test_linears_avx512bf16 COMMAND test_linears "--test-case=*avx512bf16*")
    set_tests_properties(test_linears_avx512bf16 PROPERTIES SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE})
  else()
    add_test(NAME test_linears_avx512bf16 COMMAND ${CMAKE_COMMAND} -E true)
    set_tests_properties(test_linears_avx512bf16 PROPERTIES DISABLED TRUE)
  endif()
endif()
