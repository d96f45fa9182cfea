// Scalar references of the kernels: plain loops, fp64 accumulation and fp64
// transcendental functions, one float rounding at the end. Written to be
// obviously right, not fast; tests/kernels hold every ISA path against them.
//
// Formulas (the kernels implement the same):
//   GELU erf  = 0.5 x (1 + erf(x / sqrt 2))
//   GELU tanh = 0.5 x (1 + tanh(sqrt(2 / pi) (x + 0.044715 x^3)))
//   SiLU      = x / (1 + exp(-x))
//   LayerNorm = (x - mean) / sqrt(var + eps) * gamma + beta, biased variance,
//               then * (1 + scale) + shift when given (adaLN)
#pragma once

#include <cstdint>

#include "kernels/kernels.h"

namespace dfp::kernels::ref {

// act(v) in double.
double act(Act act, double v);

// y[m][n] for all m < M, n < N from the UNPACKED weight w [N][K] (PyTorch
// layout): v = sum_k x[m][k] w[n][k] + bias[n]; v = act(v);
// y = accumulate ? y + (gate ? gate[m*ldg + n] : 1) * v : v.
void linear(int m, const float* x, int ldx, const float* w, int n, int k, const float* bias, const Epilogue& e,
            float* y, int ldy);

// The bf16 GEMM's reference (kernels/bf16.h), from the UNPACKED fp32 weight
// w [N][K]: every x[m][k] and w[n][k] rounded to bf16 (bf16_round: round to
// nearest even, fp32 denormals to zero), their products (exact in fp32)
// summed in fp32 in the order k = 0..K-1 from 0, then the epilogue of
// linear() above in double.
void linear_bf16(int m, const float* x, int ldx, const float* w, int n, int k, const float* bias, const Epilogue& e,
                 float* y, int ldy);
// The fp16 GEMM's reference (kernels/f16.h), the same with f16_round (IEEE
// round to nearest even, fp16 subnormals kept, inf past 65504).
void linear_f16(int m, const float* x, int ldx, const float* w, int n, int k, const float* bias, const Epilogue& e,
                float* y, int ldy);

// Same arguments and meaning as kernels::layernorm; x and y may alias.
void layernorm(int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
               const float* shift, const float* scale, int ldm, float* y, int ldy);

void activate(Act act, int n, float* x);
void softmax(int n, float* x);
void exp(int n, const float* x, float* y);

// Same arguments and meaning as kernels::attention (scratch is not used).
void attention(int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k, int ldk,
               const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0, int h1,
               float* scratch);

}  // namespace dfp::kernels::ref
