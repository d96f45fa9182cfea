dfp_add_test(test_model SOURCES test_config.cpp test_export.cpp test_sizes.cpp LIBS dfp)
# Flow Planner's tensors, export and .hydra/config.yaml reader (no runtime).
dfp_add_test(test_fp_model SOURCES test_flow_planner.cpp LIBS dfp_model dfp_fp_config)
# The graph's op tensors and the walk over them (expected_tensors).
dfp_add_test(test_graph SOURCES test_graph.cpp LIBS dfp dfp_fp_config)
