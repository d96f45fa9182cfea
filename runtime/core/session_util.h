// Small helpers the Session's units share (runtime/diffusion/encoder.cpp,
// runtime/diffusion/sampler.cpp, runtime/flow/encoder.cpp, runtime/flow/sampler.cpp).
#pragma once

#include <chrono>

namespace dfp::session_util {

// True when any of x[0..n) is not zero (a valid row, step or point).
inline bool any_nonzero(const float* x, int n) {
  for (int i = 0; i < n; ++i)
    if (x[i] != 0.0f) return true;
  return false;
}

using Clock = std::chrono::steady_clock;
// Milliseconds since `t`, and `t` moved to now (the phase timings).
inline double ms_since(Clock::time_point& t) {
  const auto now = Clock::now();
  const double d = std::chrono::duration<double, std::milli>(now - t).count();
  t = now;
  return d;
}

}  // namespace dfp::session_util
