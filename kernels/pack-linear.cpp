// pack_linear: W [N][K] (PyTorch Linear weight) -> W^T [K][packed_ld(N)],
// padding columns zero. Load-time code, plain C++, blocked so that both the
// strided reads and the writes stay in cache.
#include <cstddef>

#include "kernels/kernels.h"

namespace dfp::kernels {

void pack_linear(const float* w, int n, int k, float* out) {
  const int ldw = packed_ld(n);
  constexpr int kBlock = 32;
  for (int k0 = 0; k0 < k; k0 += kBlock) {
    const int k1 = k0 + kBlock < k ? k0 + kBlock : k;
    for (int n0 = 0; n0 < n; n0 += kBlock) {
      const int n1 = n0 + kBlock < n ? n0 + kBlock : n;
      for (int kk = k0; kk < k1; ++kk) {
        float* row = out + std::size_t(kk) * ldw;
        for (int nn = n0; nn < n1; ++nn) row[nn] = w[std::size_t(nn) * k + kk];
      }
    }
    for (int kk = k0; kk < k1; ++kk) {
      float* row = out + std::size_t(kk) * ldw;
      for (int nn = n; nn < ldw; ++nn) row[nn] = 0.0f;
    }
  }
}

}  // namespace dfp::kernels
