# The kernel sets, generated and generic, through one suite: whole plans
# (golden cases), every block against the fp64 reference, every generated
# fixed-shape kernel (gen_linears.inc) against the reference and the
# run-time-sized kernels.
get_property(gen_dir GLOBAL PROPERTY DFP_GENERATED_DIR)
get_property(gen_default GLOBAL PROPERTY DFP_GENERATED_DEFAULT_MODELS)
if(gen_dir)
  dfp_add_test(test_codegen SOURCES test_codegen.cpp LIBS dfp dfp_fp_config)
  add_dependencies(test_codegen dfp_generated_kernels)
  target_include_directories(test_codegen PRIVATE "${gen_dir}")
  # The default model list includes the golden and the odd sizes: their
  # generated sets must be there, never a silent generic fallback.
  target_compile_definitions(test_codegen PRIVATE DFP_GEN_DEFAULT_MODELS=$<BOOL:${gen_default}>)

  # test_linears: every fixed-shape kernel of gen_linears.inc against the
  # reference, with sentinels past each output row. Its per-ISA units are the
  # build's largest compiles; the asan-ubsan preset leaves it out (the
  # generated blocks still run under ASan in test_codegen), the release and
  # aarch64 builds run it.
  option(DFP_TEST_LINEARS "Build test_linears (every generated fixed-shape kernel against the reference)" ON)
  if(NOT DFP_TEST_LINEARS)
    return()
  endif()
  # Each ISA path's kernels are instantiated in a unit built with its flags.
  set(units)
  get_property(isas GLOBAL PROPERTY DFP_KERNEL_GEN_ISAS)  # the paths the generator emits for
  foreach(isa IN LISTS isas)
    get_property(flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_${isa})
    # GCC 12's avx512fintrin.h reads its own self-initialised _mm512_undefined_ps()
    # (GCC bug 105593, fixed in 13) wherever an inlined intrinsic uses it.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
      list(APPEND flags -Wno-uninitialized)
    endif()
    set(ISA ${isa})
    set(unit "${CMAKE_CURRENT_BINARY_DIR}/linears-${isa}.cpp")
    configure_file(linears.cpp.in "${unit}" @ONLY)
    set_source_files_properties("${unit}" PROPERTIES COMPILE_OPTIONS "${flags};-ffp-contract=off")
    list(APPEND units "${unit}")
  endforeach()
  dfp_add_test(test_linears SOURCES test_linears.cpp ${units} LIBS dfp)
  add_dependencies(test_linears dfp_generated_kernels)
  target_include_directories(test_linears PRIVATE "${gen_dir}")
  target_include_directories(test_linears SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
endif()
