// Small helpers the Session's units share (runtime/diffusion/encoder.cpp,
// runtime/diffusion/sampler.cpp, runtime/flow/encoder.cpp, runtime/flow/sampler.cpp).
#pragma once

#include <chrono>
#include <cmath>
#include <cstring>
#include <vector>

#include <dfp/config.h>
#include <dfp/planner.h>
#include <dfp/scene.h>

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

// The sinusoidal timestep features of t (MODEL.md 4; FLOW_PLANNER.md 4 with
// max_period 10): f[k] = cos(t w_k), f[half + k] = sin(t w_k) with
// w_k = exp(-ln(max_period) k / half), half = features / 2.
inline void time_features(double t, double max_period, int features, float* f) {
  const int half = features / 2;
  for (int k = 0; k < half; ++k) {
    const double arg = t * std::exp(-std::log(max_period) * k / half);
    f[k] = float(std::cos(arg));
    f[half + k] = float(std::sin(arg));
  }
}

// The scene's `key` copied to `out` (rows of `features` floats) and, when
// `apply` and the model has a normaliser for the key, normalised as MODEL.md
// 2 says: (x - mean) / std per feature, padding rows (all zero) left zero.
// The key is present and sized (the scene was checked).
inline void normalise_observation(const Scene& scene, const Config& c, const char* key, float* out, int features,
                                  bool apply) {
  const SceneArray* a = scene.find(key);
  const std::size_t n = a->data.size();
  std::memcpy(out, a->data.data(), n * sizeof(float));
  auto it = c.observation_normalizer.find(key);
  if (!apply || it == c.observation_normalizer.end()) return;
  const Normalizer& s = it->second;
  for (std::size_t r = 0; r < n / std::size_t(features); ++r) {
    float* row = out + r * features;
    if (!any_nonzero(row, features)) continue;  // padding stays zero
    for (int f = 0; f < features; ++f) row[f] = (row[f] - s.mean[std::size_t(f)]) / s.std[std::size_t(f)];
  }
}

// One normalised trajectory point (x, y, cos, sin) in metres: x * std + mean
// per feature. The one de-normalisation of every architecture's output and
// of the trajectory the guidances see.
inline void denormalise_point(const float* p, const Normalizer& s, float* q) {
  for (int f = 0; f < 4; ++f) q[f] = p[f] * s.std[std::size_t(f)] + s.mean[std::size_t(f)];
}

// F normalised points [F][4] as the plan's trajectory (t = 0.1 s * (i + 1),
// metres, heading = atan2(sin, cos)) into dst (sized F); also copied as they
// are into norm_out when it is not null.
inline void emit_trajectory(const float* pts, int F, const Normalizer& s, std::vector<TrajectoryPoint>& dst,
                            float* norm_out) {
  for (int i = 0; i < F; ++i) {
    const float* p = pts + std::size_t(i) * 4;
    if (norm_out) std::memcpy(norm_out + std::size_t(i) * 4, p, 4 * sizeof(float));
    float m[4];
    denormalise_point(p, s, m);
    TrajectoryPoint& q = dst[std::size_t(i)];
    q.t = 0.1f * float(i + 1);
    q.x = m[0], q.y = m[1], q.cos_h = m[2], q.sin_h = m[3];
    q.heading = std::atan2(q.sin_h, q.cos_h);
  }
}

}  // namespace dfp::session_util
