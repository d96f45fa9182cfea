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
endif()
foreach(suite test_codegen test_linears)
  foreach(isa IN LISTS gen_capable)
    get_property(name GLOBAL PROPERTY DFP_KERNEL_ISA_NAME_${isa})
    if(gen_dir)
      add_test(NAME ${suite}_${isa} COMMAND ${suite})
      set_tests_properties(${suite}_${isa} PROPERTIES ENVIRONMENT "DFP_TEST_GEN_PATH=${name}"
                                                      SKIP_RETURN_CODE ${DFP_TEST_SKIP_RETURN_CODE})
    else()
      # No generated kernels in this build (DFP_KERNEL_MODELS=""): shown as not run.
      add_test(NAME ${suite}_${isa} COMMAND ${CMAKE_COMMAND} -E true)
      set_tests_properties(${suite}_${isa} PROPERTIES DISABLED TRUE)
    endif()
  endforeach()
endforeach()
