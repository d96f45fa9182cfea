// The ISA path one CTest entry of test_codegen or test_linears tests:
// tests/codegen/CMakeLists.txt registers test_<suite>_<path> for each path
// the generator emits for on this target (kernels/isa.inc's gen column),
// with DFP_TEST_GEN_PATH=<its name>. A path this CPU lacks, one above
// DFP_ISA (DFP_ISA=avx2 keeps AVX-512 code out of a valgrind run) or one the
// build was configured not to generate (DFP_KERNEL_GEN_PATHS: the sanitizer
// presets generate AVX2 only) ends the run as skipped (CTest's skip status,
// tests/common/skip.h); a path the build generates must hold at least the
// sets of the golden and odd sizes, or the entry fails.
#pragma once

#include <cstdlib>
#include <string>

#include "kernels/kernels.h"
#include "tests/common/gen_paths.h"
#include "tests/common/skip.h"
#include "tests/kernels/kernel_test_util.h"

namespace dfp::test {

// dfp_small, dp_small, fp_small and the odd size: sets every generated path
// holds whatever else DFP_KERNEL_MODELS and DFP_KERNEL_DEFAULT_SIZES add.
inline constexpr int kMinSetsPerPath = 4;

inline kernels::Isa tested_gen_path() {
  const char* env = std::getenv("DFP_TEST_GEN_PATH");
  kernels::Isa isa{};
  REQUIRE_MESSAGE((env && kernels::parse_isa(env, &isa)),
                  "DFP_TEST_GEN_PATH names no ISA path: run the ctest entries test_codegen_<path>, test_linears_<path>");
  const std::string name = kernels::isa_name(isa);
  if (!kernels::isa_supported(isa)) skip("this CPU has no " + name + " path");
  if (int(isa) > kernels::test::isa_cap()) skip("DFP_ISA=" + std::string(std::getenv("DFP_ISA")) + " is below the " + name + " path");
  if (!build_generates(isa))
    skip("this build generates no kernel sets for the " + name + " path (DFP_KERNEL_GEN_PATHS; it generates: " +
         std::string(DFP_TEST_GEN_PATHS) + ")");
  return isa;
}

}  // namespace dfp::test
