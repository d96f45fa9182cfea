#include "model/values.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <cstdio>
#include <string>

#include <dfp/error.h>

namespace dfp {

std::string value_text(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.9g", v);
  return b;
}

namespace {

[[noreturn]] void bad_value(const float* v, std::size_t i, const std::string& expected, const char* what) {
  const float x = v[i];
  throw Error(std::string(what) + " value " + value_text(x) + " at flat index " + std::to_string(i) +
              (std::isfinite(x) ? ": expected " + expected : " is not finite"));
}

}  // namespace

void check_values(const float* v, std::size_t n, float max_abs, const char* what) {
  // One branch-free pass over the magnitudes' bits (an unsigned max: it
  // vectorises; NaN and Inf have the largest), then the first bad index.
  std::uint32_t limit, worst = 0;
  std::memcpy(&limit, &max_abs, 4);
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t b;
    std::memcpy(&b, v + i, 4);
    worst = std::max(worst, b & 0x7fffffffu);
  }
  if (worst <= limit) return;
  for (std::size_t i = 0;; ++i)
    if (!(std::fabs(v[i]) <= max_abs)) bad_value(v, i, "|value| <= " + value_text(max_abs), what);
}

void check_values(const float* v, std::size_t n, ValueRange r, const char* what) {
  for (std::size_t i = 0; i < n; ++i)
    if (!(v[i] >= r.lo && v[i] <= r.hi)) bad_value(v, i, value_text(r.lo) + " .. " + value_text(r.hi), what);
}

void check_value(double v, ValueRange r, const char* what) {
  if (!(v >= r.lo && v <= r.hi)) throw Error(std::string(what) + " = " + value_text(v) + ": expected " + value_text(r.lo) + " .. " + value_text(r.hi));
}

void check_sampler(float cfg_weight, float history_anneal_beta, float init_noise_std, const char* who) {
  const struct {
    const char* name;
    float v;
    ValueRange r;
  } params[] = {{"cfg_weight", cfg_weight, kCfgWeight},
                {"history_anneal_beta", history_anneal_beta, kHistoryAnnealBeta},
                {"init_noise_std", init_noise_std, kInitNoiseStd}};
  for (const auto& p : params)
    if (!(p.v >= p.r.lo && p.v <= p.r.hi)) check_value(p.v, p.r, (std::string(who) + ": " + p.name).c_str());
}

}  // namespace dfp
