// CTest's skip status: a test that cannot run here, or a path a build
// deliberately left out, ends its executable with kSkipReturnCode, which
// every entry dfp_add_test registers reads as "Skipped" (SKIP_RETURN_CODE,
// tests/CMakeLists.txt) — never a pass that asserted nothing.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

namespace dfp::test {

inline constexpr int kSkipReturnCode = 77;  // tests/CMakeLists.txt: SKIP_RETURN_CODE

// Says why on stdout and exits at once: call it before the case has
// started threads or made a Planner (no destructor runs).
[[noreturn]] inline void skip(const std::string& why) {
  std::printf("skipped: %s\n", why.c_str());
  std::fflush(nullptr);
  std::_Exit(kSkipReturnCode);
}

}  // namespace dfp::test
