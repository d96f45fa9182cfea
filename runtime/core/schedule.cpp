#include "runtime/core/schedule.h"

#include <algorithm>
#include <cmath>

namespace dfp {

double Schedule::alpha(double t) { return std::exp(log_alpha(t)); }
// sqrt(1 - a^2) with expm1: in float or with a naive 1 - a*a this is 9% wrong
// at t = 1e-6.
double Schedule::sigma(double t) { return std::sqrt(-std::expm1(2.0 * log_alpha(t))); }
double Schedule::lambda(double t) {
  const double la = log_alpha(t);
  return la - 0.5 * std::log(-std::expm1(2.0 * la));
}
double Schedule::inverse_lambda(double l) {
  // log(1 + exp(-2 l)) without overflow for very negative l.
  const double x = -2.0 * l;
  const double log1pexp = x > 0 ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x));
  const double u = 2.0 * (kBeta1 - kBeta0) * log1pexp;
  return u / (std::sqrt(kBeta0 * kBeta0 + u) + kBeta0) / (kBeta1 - kBeta0);
}

void Schedule::reset(double t_max, double t_0, int steps) {
  const double lT = lambda(t_max), l0 = lambda(t_0);
  grid.resize(std::size_t(steps) + 1);
  for (int k = 0; k <= steps; ++k) grid[std::size_t(k)] = inverse_lambda(lT + (l0 - lT) * double(k) / double(steps));
  grid[std::size_t(steps)] = t_0;  // exact, as the final denoise-to-zero call uses t_0 itself
  eval_t.assign(grid.begin(), grid.end());
}

void Schedule::update(int order, double t0, double t1, double t, const float* m0, const float* m1, float* x,
                      std::size_t n) const {
  const double l0 = lambda(t0), lt = lambda(t);
  const double h = lt - l0;
  const double ratio = sigma(t) / sigma(t0);
  const double phi = std::expm1(-h);
  const double at = alpha(t);
  if (order == 1) {
    for (std::size_t i = 0; i < n; ++i) x[i] = float(ratio * x[i] - at * phi * m0[i]);
    return;
  }
  const double h0 = l0 - lambda(t1);
  const double r0 = h0 / h;
  for (std::size_t i = 0; i < n; ++i) {
    const double d1 = (double(m0[i]) - double(m1[i])) / r0;
    x[i] = float(ratio * x[i] - at * phi * m0[i] - 0.5 * at * phi * d1);
  }
}

namespace {

std::uint64_t splitmix(std::uint64_t& s) {
  std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

}  // namespace

void gaussian(std::uint64_t seed, std::uint64_t stream, std::size_t n, float* out) {
  std::uint64_t s = seed ^ (0xD1B54A32D192ED03ull * (stream + 1));
  splitmix(s);
  constexpr double two_pi = 6.283185307179586476925286766559;
  for (std::size_t i = 0; i < n; i += 2) {
    // Box-Muller on (0, 1] x [0, 1).
    const double u1 = (double(splitmix(s) >> 11) + 1.0) * (1.0 / 9007199254740992.0);
    const double u2 = double(splitmix(s) >> 11) * (1.0 / 9007199254740992.0);
    const double r = std::sqrt(-2.0 * std::log(u1));
    out[i] = float(r * std::cos(two_pi * u2));
    if (i + 1 < n) out[i + 1] = float(r * std::sin(two_pi * u2));
  }
}

void stitch(const Config& c, const float* chunks, float* points) {
  const int L = c.chunk_len, stride = c.chunk_stride, NF = c.future_chunks(), F = c.future_len;
  const int O = L - stride;
  auto ramp = [O](int i) { return O == 1 ? 0.5 : double(i) / double(O - 1); };
  for (int q = 0; q < F; ++q) {
    double acc[4] = {0, 0, 0, 0}, wsum = 0;
    for (int j = 0; j < NF; ++j) {
      const int p = q - j * stride;
      if (p < 0 || p >= L) continue;
      double w = 1.0;
      if (O > 0) {
        if (j > 0 && p < O) w = std::min(w, ramp(p));
        if (j < NF - 1 && p >= L - O) w = std::min(w, ramp(O - 1 - (p - (L - O))));
      }
      const float* x = chunks + (std::size_t(j) * L + p) * 4;
      for (int f = 0; f < 4; ++f) acc[f] += w * x[f];
      wsum += w;
    }
    for (int f = 0; f < 4; ++f) points[std::size_t(q) * 4 + f] = float(wsum > 0 ? acc[f] / wsum : 0.0);
  }
}

}  // namespace dfp
