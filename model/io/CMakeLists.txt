# dfp_io: readers of torch.save zips, safetensors and .npz, and the .npz writer.
# Nothing here executes code from a file (see pth.cpp for the pickle machine).
add_library(dfp_io STATIC
  tensor.cpp
  file.cpp
  zip_archive.cpp
  pth.cpp
  safetensors.cpp
  npz.cpp
  json.cpp)
target_include_directories(dfp_io PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(dfp_io PUBLIC libzip::zip PRIVATE nlohmann_json::nlohmann_json)
