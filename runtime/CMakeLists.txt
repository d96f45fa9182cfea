# Load, verify, execute, plan. The folders are the architecture:
#   core/       what every architecture shares: the planner and its C API, the
#               session (arena, team, schedule, kernel set), scene and input
#               checks, the bound weights, guidance, FLOP counts
#   diffusion/  DFP and DP: their encoder, denoisers and DPM-Solver++ sampler
#   flow/       Flow Planner: its encoder, decoder and ODE sampler
#   blocks/     the block functions every pipeline calls (generic and generated)
add_library(dfp STATIC
            core/input_checks.cpp core/scene.cpp core/schedule.cpp core/team.cpp core/arena.cpp core/weights.cpp
            core/session.cpp core/sampling.cpp core/scene_encoder.cpp core/guidance.cpp core/flops.cpp core/planner.cpp core/c_api.cpp core/kernel_registry.cpp
            core/realtime.cpp  # include/dfp/realtime.h: lock_memory()
            diffusion/pipeline.cpp diffusion/encoder.cpp diffusion/denoiser.cpp diffusion/sampler.cpp
            flow/pipeline.cpp flow/encoder.cpp flow/decoder.cpp flow/sampler.cpp
            blocks/generic.cpp)
target_include_directories(dfp PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(dfp PUBLIC dfp_model dfp_kernels PRIVATE Threads::Threads)
# The registry of generated kernels: codegen/ adds the generated one when
# DFP_KERNEL_MODELS names models; otherwise the empty one.
if(DEFINED DFP_KERNEL_MODELS AND NOT DFP_KERNEL_MODELS)
  target_sources(dfp PRIVATE core/kernel_registry_none.cpp)
endif()
# dfp::library_version(), dfp_version().
set_source_files_properties(core/planner.cpp PROPERTIES COMPILE_DEFINITIONS "DFP_VERSION=\"${PROJECT_VERSION}\"")
