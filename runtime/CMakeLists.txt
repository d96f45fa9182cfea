# Load, verify, execute, plan.
add_library(dfp STATIC model_file.cpp scene.cpp schedule.cpp team.cpp executor.cpp planner.cpp dfp_c.cpp)
target_include_directories(dfp PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(dfp PUBLIC dfp_model dfp_kernels PRIVATE OpenMP::OpenMP_CXX)
target_sources(dfp PRIVATE realtime.cpp)  # runtime/realtime.h: lock_memory()
