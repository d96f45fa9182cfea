// The ranges of the floats the runtime is given — weights, normaliser
// statistics, sampler parameters, noise tapes — and their checks. Each
// failure is a dfp::Error naming the tensor or key, the flat index, the value
// and the range (docs/reliability.md, "Limits"). Scene values have their own
// checks (runtime/core/scene.cpp: finite, positions within 1000 m, every feature
// within 10000).
#pragma once

#include <cstddef>
#include <string>

namespace dfp {

struct ValueRange {
  double lo, hi;
};

// A trained DiT's weights are O(1) (the golden checkpoints: |w| <= 3.2);
// 65504, the largest f16, is far above any, and far below where an fp32
// forward pass overflows (3.4e38 is a few products of such weights away).
inline constexpr float kMaxAbsWeight = 65504.0f;
// Normalisers divide by std: positions and speeds are metres and m/s, a
// one-hot's std is about 1; 1e-4 .. 1e4 keeps (x - mean) / std of a scene's
// values (|x| <= 1000) far from overflow and from noise amplified 1e38 times.
inline constexpr float kMaxAbsNormalizerMean = 1e4f;
inline constexpr ValueRange kNormalizerStd{1e-4, 1e4};
// Sampler parameters (MODEL.md section 5): x0 = x0_u + w (x0_g - x0_u) is an
// extrapolation for w > 1 (DP's default 0.2); t_h = t_s^beta needs beta >= 0
// (t_h <= 1), 100 is far past any use (t_s^100 < 0.006 for t_s < 0.95);
// x_T = sigma * eps.
inline constexpr ValueRange kCfgWeight{-10, 10};
inline constexpr ValueRange kHistoryAnnealBeta{0, 100};
inline constexpr ValueRange kInitNoiseStd{0, 10};
// A noise tape holds N(0, 1) samples: |x| > 10 has probability 1.5e-23.
inline constexpr float kMaxAbsNoise = 1000.0f;

// A value as the range errors print it: "%.9g" (every float's digits).
std::string value_text(double v);

// Every v[i] finite with |v[i]| <= max_abs, else "<what> value nan at flat
// index 3 is not finite" / "<what> value 3e+38 at flat index 3: expected
// |value| <= 65504". Allocates nothing unless it throws.
void check_values(const float* v, std::size_t n, float max_abs, const char* what);
// Every v[i] in [r.lo, r.hi], else "<what> value 1e-38 at flat index 2:
// expected 0.0001 .. 10000".
void check_values(const float* v, std::size_t n, ValueRange r, const char* what);
// lo <= v <= hi, else "<what> = -1e+30: expected 0 .. 100".
void check_value(double v, ValueRange r, const char* what);
// The three sampler parameters in their ranges: "<who>: history_anneal_beta =
// -1e+30: expected 0 .. 100" (who: "sampler" for a model's defaults, "plan"
// for PlanOptions).
void check_sampler(float cfg_weight, float history_anneal_beta, float init_noise_std, const char* who);

}  // namespace dfp
