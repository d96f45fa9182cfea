# Load, verify, execute, plan.
add_library(dfp STATIC input_checks.cpp scene.cpp schedule.cpp team.cpp arena.cpp weights.cpp session.cpp encoder.cpp denoiser.cpp fp_encoder.cpp fp_denoiser.cpp fp_sampler.cpp
            sampler.cpp guidance.cpp flops.cpp blocks/generic.cpp planner.cpp dfp_c.cpp generated.cpp)
target_include_directories(dfp PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(dfp PUBLIC dfp_model dfp_kernels PRIVATE Threads::Threads)
target_sources(dfp PRIVATE realtime.cpp)  # include/dfp/realtime.h: lock_memory()
# The registry of generated kernels: codegen/ adds the generated one when
# DFP_KERNEL_MODELS names models; otherwise the empty one.
if(DEFINED DFP_KERNEL_MODELS AND NOT DFP_KERNEL_MODELS)
  target_sources(dfp PRIVATE generated_none.cpp)
endif()
# dfp::library_version(), dfp_version().
set_source_files_properties(planner.cpp PROPERTIES COMPILE_DEFINITIONS "DFP_VERSION=\"${PROJECT_VERSION}\"")
