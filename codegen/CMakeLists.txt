# dfp-codegen, the host program that writes size-specialised kernels, and the
# build of its output (docs/codegen.md).
#
# DFP_KERNEL_MODELS   unset: the default DFP, DP and Flow Planner sizes, the
#                     three golden sizes (tests/data/*_small) and the tests'
#                     odd size; a list: kernels for those models as well
#                     (model.dfp paths, or entries "args=<args.json>",
#                     "config=<config.yaml>" / "sizes=<key=value,...>");
#                     set to "": no generated kernels (runtime/core/kernel_registry_none.cpp).
#
# It links dfp_model (sizes, graph, the model file's reader), not the dfp
# library: that would make the generator depend on its own output.
add_executable(dfp-codegen main.cpp template.cpp)
target_link_libraries(dfp-codegen PRIVATE dfp_model dfp_fp_config)
target_include_directories(dfp-codegen PRIVATE "${PROJECT_SOURCE_DIR}")
target_compile_definitions(dfp-codegen PRIVATE DFP_CODEGEN_TEMPLATES="${CMAKE_CURRENT_SOURCE_DIR}/templates")

if(DEFINED DFP_KERNEL_MODELS AND NOT DFP_KERNEL_MODELS)
  set_property(GLOBAL PROPERTY DFP_GENERATED_DIR "")
  return()
endif()

# Named models come in addition to the defaults, which the tests need.
# DFP_KERNEL_DEFAULT_SIZES OFF leaves out the default DFP, DP and Flow Planner
# sizes (the sanitizer presets: the same templates at larger constants, three
# of the seven sets to compile per ISA path); the golden and odd sizes stay,
# for the tests.
option(DFP_KERNEL_DEFAULT_SIZES "Generate kernels for the default DFP, DP and Flow Planner sizes" ON)
set(golden "${PROJECT_SOURCE_DIR}/tests/data")
set(models)
if(DFP_KERNEL_DEFAULT_SIZES)
  list(APPEND models
       "sizes=arch=dfp"                               # the default DFP size
       "sizes=arch=dp"                                # the default DP size
       "sizes=arch=fp")                               # Flow Planner's published size
endif()
# DFP_KERNEL_TEST_SIZES OFF leaves out the golden and odd sizes too: a build
# without the tests (the main job, tools/setup/main.sh, which names the models
# it plans in DFP_KERNEL_MODELS).
option(DFP_KERNEL_TEST_SIZES "Generate kernels for the golden and odd sizes the tests need" ON)
if(DFP_BUILD_TESTS AND NOT DFP_KERNEL_TEST_SIZES)
  message(FATAL_ERROR "DFP_KERNEL_TEST_SIZES=OFF needs DFP_BUILD_TESTS=OFF: the tests run the golden and odd sizes' "
                      "generated sets")
endif()
if(DFP_KERNEL_TEST_SIZES)
  list(APPEND models
       "args=${golden}/dfp_small/args.json"           # the golden cases
       "args=${golden}/dp_small/args.json"
       "config=${golden}/fp_small/config.yaml"
       # The tests' odd size (tests/codegen: D 160, 5 heads, depth 2, 48 lanes).
       "sizes=arch=dfp,hidden_dim=160,num_heads=5,encoder_depth=2,decoder_depth=2,lane_num=48")
endif()
set(default_models ON)
if(DEFINED DFP_KERNEL_MODELS)
  list(APPEND models ${DFP_KERNEL_MODELS})
endif()
if(NOT models)  # every list switched off and none named
  target_sources(dfp PRIVATE "${PROJECT_SOURCE_DIR}/runtime/core/kernel_registry_none.cpp")
  set_property(GLOBAL PROPERTY DFP_GENERATED_DIR "")
  return()
endif()
# The ISA paths the generator emits for: those of kernels/isa.inc marked gen
# that this target builds (kernels/CMakeLists.txt; the others run the generic set).
get_property(gen_isas GLOBAL PROPERTY DFP_KERNEL_GEN_ISAS)
if(NOT gen_isas)
  target_sources(dfp PRIVATE "${PROJECT_SOURCE_DIR}/runtime/core/kernel_registry_none.cpp")
  set_property(GLOBAL PROPERTY DFP_GENERATED_DIR "")
  return()
endif()
list(JOIN gen_isas "," gen_isa_arg)
# The avx512bf16 sets (docs/precision.md): per model a set for bf16 models on the
# avx512 path with AVX512-BF16, beside its fp32 avx512 set. Only where the avx512
# path is generated (so not in the sanitizer presets, which generate AVX2 only:
# their CI time budget) and DFP_KERNEL_BF16 is on.
option(DFP_KERNEL_BF16 "Generate the avx512bf16 kernel sets (bf16 models) beside the avx512 ones" ON)
set(set_isas ${gen_isas})
set(bf16_arg)
if(DFP_KERNEL_BF16 AND "avx512" IN_LIST gen_isas)
  list(APPEND set_isas avx512bf16)
  set(bf16_arg --bf16)
  get_property(flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_avx512)
  list(APPEND flags -mavx512bf16)
  set_property(GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_avx512bf16 "${flags}")
  # The tests run the sets' bf16 kernels (tests/codegen).
  set_property(GLOBAL PROPERTY DFP_KERNEL_BF16_SETS ON)
endif()
set(gen_dir "${CMAKE_CURRENT_BINARY_DIR}/generated")
set(tmp_dir "${CMAKE_CURRENT_BINARY_DIR}/generated.tmp")
set(lists kernel_sets.inc gen_linears.inc registry.cpp)
set(outputs)
set(tmp_outputs)
foreach(f IN LISTS lists)
  list(APPEND outputs "${gen_dir}/${f}")
  list(APPEND tmp_outputs "${tmp_dir}/${f}")
endforeach()
set(sources "${gen_dir}/registry.cpp")
set(inputs)
set(args)
set(i 0)
set(names)
foreach(m IN LISTS models)
  # The set's name: a hash of its model argument, so that adding or removing a
  # model changes no other set's file (and recompiles none of them).
  string(SHA1 name "${m}")
  string(SUBSTRING "${name}" 0 12 name)
  set(name "m${name}")
  list(APPEND names "${name}")
  if(m MATCHES "^sizes=")
    list(APPEND args "${m}")
  elseif(m MATCHES "^(args|config)=(.*)$")
    get_filename_component(f "${CMAKE_MATCH_2}" ABSOLUTE)
    list(APPEND args "${CMAKE_MATCH_1}=${f}")
    list(APPEND inputs "${f}")
  else()
    get_filename_component(f "${m}" ABSOLUTE)
    list(APPEND args "${f}")
    list(APPEND inputs "${f}")
  endif()
  foreach(isa IN LISTS set_isas)
    set(f "${gen_dir}/gen_set_${name}_${isa}.cpp")
    list(APPEND outputs "${f}")
    list(APPEND tmp_outputs "${tmp_dir}/gen_set_${name}_${isa}.cpp")
    list(APPEND sources "${f}")
    # Each set is compiled for its ISA path only, without fma contraction
    # (the same bits as the generic kernels, kernels/CMakeLists.txt).
    get_property(flags GLOBAL PROPERTY DFP_KERNEL_ISA_FLAGS_${isa})
    # GCC 12's avx512fintrin.h reads its own self-initialised _mm512_undefined_ps()
    # (GCC bug 105593, fixed in 13) wherever an inlined intrinsic uses it.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
      list(APPEND flags -Wno-uninitialized)
    endif()
    set_source_files_properties("${f}" TARGET_DIRECTORY dfp PROPERTIES COMPILE_OPTIONS "${flags};-ffp-contract=off")
  endforeach()
  math(EXPR i "${i} + 1")
endforeach()

list(JOIN names "," names_arg)
# Every template dfp-codegen expands (codegen/main.cpp).
set(templates kernel-set.cc.in kernel-sets.inc.in gen-linears.inc.in registry.cc.in)
list(TRANSFORM templates PREPEND "${CMAKE_CURRENT_SOURCE_DIR}/templates/")
# Generate into a scratch directory, then copy only the files whose content
# changed, so an unchanged kernel is not recompiled.
add_custom_command(
  OUTPUT ${outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory "${tmp_dir}" "${gen_dir}"
  COMMAND dfp-codegen -o "${tmp_dir}" --isa "${gen_isa_arg}" ${bf16_arg} --names "${names_arg}" ${args}
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${tmp_outputs} "${gen_dir}"
  DEPENDS dfp-codegen ${inputs} ${templates}
  COMMENT "dfp-codegen: kernels for ${i} model size(s)"
  VERBATIM)
add_custom_target(dfp_generated_kernels DEPENDS ${outputs})
add_dependencies(dfp dfp_generated_kernels)
target_sources(dfp PRIVATE ${sources})
# The generated sets include the kernel templates, hence xsimd (kernels/CMakeLists.txt).
target_include_directories(dfp SYSTEM PRIVATE $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
set_property(GLOBAL PROPERTY DFP_GENERATED_DIR "${gen_dir}")
set_property(GLOBAL PROPERTY DFP_GENERATED_DEFAULT_MODELS ${default_models})
