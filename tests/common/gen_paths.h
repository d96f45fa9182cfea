// The ISA paths this build was configured to generate kernel sets for
// (DFP_TEST_GEN_PATHS, from the build's DFP_KERNEL_GEN_ISAS: kernels/isa.inc's
// gen paths of the target's family, narrowed by DFP_KERNEL_GEN_PATHS; empty
// without generated kernels). Whenever a path has sets, the golden and the
// odd sizes are among them (codegen/CMakeLists.txt), so a planner of a golden
// case built on such a path must run its generated set, and on any other
// path the generic one. The test's target gets the definition from
// dfp_test_gen_paths() (tests/CMakeLists.txt).
#pragma once

#include <sstream>
#include <string>

#include "kernels/kernels.h"

namespace dfp::test {

inline bool build_generates(kernels::Isa isa) {
  std::stringstream ss(DFP_TEST_GEN_PATHS);
  for (std::string p; std::getline(ss, p, ',');)
    if (p == kernels::isa_name(isa)) return true;
  return false;
}

// What Planner::kernel_path() must say for a golden size on `isa`: the
// generated set of that path ("dfp-codegen <version> (<isa>)") or "generic".
inline bool is_kernel_path_of(const std::string& kernel_path, kernels::Isa isa) {
  if (!build_generates(isa)) return kernel_path == "generic";
  const std::string tail = std::string(" (") + kernels::isa_name(isa) + ")";
  return kernel_path.rfind("dfp-codegen ", 0) == 0 && kernel_path.size() > tail.size() &&
         kernel_path.compare(kernel_path.size() - tail.size(), tail.size(), tail) == 0;
}

}  // namespace dfp::test
