// libFuzzer target: fp_config (see entry_points.h; run by tools/setup/fuzz.sh).
#include "tests/fuzz/entry_points.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  dfp::fuzz::fp_config(data, size);
  return 0;
}
