dfp_add_test(test_loader SOURCES test_loader.cpp LIBS dfp)
dfp_add_test(test_team SOURCES test_team.cpp LIBS dfp)
dfp_add_test(test_golden SOURCES test_golden.cpp test_determinism.cpp LIBS dfp)
dfp_add_test(test_zero_alloc SOURCES test_zero_alloc.cpp LIBS dfp ${CMAKE_DL_LIBS})
