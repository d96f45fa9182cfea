// Internal to kernels/: float helpers of the portable `scalar` path (plain
// C++, float arithmetic, baseline flags). Same formulas as the vector paths.
#pragma once

#include <cmath>

#include "kernels/kernels.h"

namespace dfp::kernels::scalar {

inline float activate(Act act, float x) {
  switch (act) {
    case Act::gelu_erf: return 0.5f * x * (1.0f + std::erf(x * 0.70710678118654752440f));
    case Act::gelu_tanh: {
      const float inner = 0.79788456080286535588f * (x + 0.044715f * x * x * x);
      return 0.5f * x * (1.0f + std::tanh(inner));
    }
    case Act::silu: return x / (1.0f + std::exp(-x));
    case Act::none: break;
  }
  return x;
}

}  // namespace dfp::kernels::scalar
