# The generated kernels and the generic executor, one suite for both paths.
get_property(gen_dir GLOBAL PROPERTY DFP_GENERATED_DIR)
get_property(gen_default GLOBAL PROPERTY DFP_GENERATED_DEFAULT_MODELS)
if(gen_dir)
  dfp_add_test(test_codegen SOURCES test_codegen.cpp LIBS dfp)
  add_dependencies(test_codegen dfp_generated_kernels)
  target_include_directories(test_codegen PRIVATE "${gen_dir}")
  # The default model list includes the golden and the odd sizes: their
  # generated sets must be there, never a silent generic fallback.
  target_compile_definitions(test_codegen PRIVATE DFP_GEN_DEFAULT_MODELS=$<BOOL:${gen_default}>)
endif()
