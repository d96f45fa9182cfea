dfp_add_test(test_model SOURCES test_config.cpp test_export.cpp test_sizes.cpp LIBS dfp)
