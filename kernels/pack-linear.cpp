// pack_linear: W [N][K] (PyTorch Linear weight) -> W^T in 16-column panels
// [packed_ld(N) / 16][K][16], padding columns zero. Load-time code, plain
// C++: each panel is written in order while its 16 source rows of W are read
// along k (16 read streams, one write stream, all in cache).
#include <cstddef>

#include "kernels/kernels.h"

namespace dfp::kernels {

void pack_linear(const float* w, int n, int k, float* out) {
  constexpr int P = kPackAlign;
  for (int n0 = 0; n0 < n; n0 += P) {
    float* panel = out + std::size_t(n0) * k;
    const int cols = n - n0 < P ? n - n0 : P;
    for (int kk = 0; kk < k; ++kk) {
      float* row = panel + std::size_t(kk) * P;
      for (int c = 0; c < cols; ++c) row[c] = w[std::size_t(n0 + c) * k + kk];
      for (int c = cols; c < P; ++c) row[c] = 0.0f;
    }
  }
}

}  // namespace dfp::kernels
