# Generated vs generic kernels, per block and per denoiser call.
get_property(gen_dir GLOBAL PROPERTY DFP_GENERATED_DIR)
if(gen_dir)
  add_executable(bench_codegen bench_codegen.cpp)
  target_link_libraries(bench_codegen PRIVATE dfp benchmark::benchmark Threads::Threads)
  add_dependencies(bench_codegen dfp_generated_kernels)
  target_include_directories(bench_codegen PRIVATE "${gen_dir}")
endif()
