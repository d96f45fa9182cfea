# The kernel sets, generated and generic, through one suite: whole plans
# (golden cases), every block against the fp64 reference, every generated
# fixed-shape kernel against the reference and the run-time-sized kernels.
get_property(gen_dir GLOBAL PROPERTY DFP_GENERATED_DIR)
get_property(gen_default GLOBAL PROPERTY DFP_GENERATED_DEFAULT_MODELS)
if(gen_dir)
  dfp_add_test(test_codegen SOURCES test_codegen.cpp LIBS dfp dfp_fp_config)
  add_dependencies(test_codegen dfp_generated_kernels)
  target_include_directories(test_codegen PRIVATE "${gen_dir}")
  # The default model list includes the golden and the odd sizes: their
  # generated sets must be there, never a silent generic fallback.
  target_compile_definitions(test_codegen PRIVATE DFP_GEN_DEFAULT_MODELS=$<BOOL:${gen_default}>)

  # test_linears: every fixed-shape kernel of the generated sets (the sets'
  # own tables, KernelSet::linears, compiled in the sets' units) against the
  # reference, with sentinels past each output row.
  dfp_add_test(test_linears SOURCES test_linears.cpp LIBS dfp)
  add_dependencies(test_linears dfp_generated_kernels)
  target_include_directories(test_linears PRIVATE "${gen_dir}")
endif()
