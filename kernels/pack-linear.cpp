// pack_linear: W [N][K] (PyTorch Linear weight) -> W^T in 16-column panels
// [packed_ld(N) / 16][K][16], padding columns zero. Load-time code, plain
// C++: each panel is written in order while its 16 source rows of W are read
// along k (16 read streams, one write stream, all in cache).
#include <cstddef>
#include <vector>

#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "kernels/kernels.h"

namespace dfp::kernels {
namespace {

// pack_linear's layout for any element type (fp32, and fp16 as its bits).
template <class T>
void pack_panels(const T* w, int n, int k, T* out) {
  constexpr int P = kPackAlign;
  for (int n0 = 0; n0 < n; n0 += P) {
    T* panel = out + std::size_t(n0) * k;
    const int cols = n - n0 < P ? n - n0 : P;
    for (int kk = 0; kk < k; ++kk) {
      T* row = panel + std::size_t(kk) * P;
      for (int c = 0; c < cols; ++c) row[c] = w[std::size_t(n0 + c) * k + kk];
      for (int c = cols; c < P; ++c) row[c] = T(0);
    }
  }
}

// Load-time code: 16-bit values widened (exactly) by `widen`, then
// pack_linear's panels.
void pack_widened(const std::uint16_t* w, int n, int k, float* out, float (*widen)(std::uint16_t)) {
  std::vector<float> wide(std::size_t(n) * std::size_t(k));
  for (std::size_t i = 0; i < wide.size(); ++i) wide[i] = widen(w[i]);
  pack_panels(wide.data(), n, k, out);
}

}  // namespace

void pack_linear(const float* w, int n, int k, float* out) { pack_panels(w, n, k, out); }

void pack_linear_bf16(const std::uint16_t* w, int n, int k, std::uint16_t* out) {
  constexpr int P = kPackAlign;
  const int kp = kpairs(k);
  for (int n0 = 0; n0 < packed_ld(n); n0 += P) {
    std::uint16_t* panel = out + std::size_t(n0) * 2 * kp;
    for (int q = 0; q < kp; ++q) {
      std::uint16_t* row = panel + std::size_t(q) * 2 * P;
      for (int c = 0; c < P; ++c) {
        const int col = n0 + c;
        for (int h = 0; h < 2; ++h) {
          const int kk = 2 * q + h;
          row[2 * c + h] = col < n && kk < k ? w[std::size_t(col) * k + kk] : std::uint16_t(0);
        }
      }
    }
  }
}

void pack_linear_bf16_as_f32(const std::uint16_t* w, int n, int k, float* out) { pack_widened(w, n, k, out, bf16_to_float); }

void pack_linear_f16(const std::uint16_t* w, int n, int k, std::uint16_t* out) { pack_panels(w, n, k, out); }

void pack_linear_f16_as_f32(const std::uint16_t* w, int n, int k, float* out) { pack_widened(w, n, k, out, f16_to_float); }

}  // namespace dfp::kernels
