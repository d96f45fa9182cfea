dfp_add_test(test_io
  SOURCES test_tensor.cpp test_pth.cpp test_safetensors.cpp test_npz.cpp
  LIBS dfp_io)
