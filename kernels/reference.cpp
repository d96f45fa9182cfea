// The scalar references. Each output is computed on its own in double, from
// the definition, in the most direct loop order.
#include "kernels/reference.h"

#include "kernels/bf16.h"
#include "kernels/f16.h"

#include <cmath>
#include <cstddef>
#include <vector>

namespace dfp::kernels::ref {

double act(Act act, double v) {
  switch (act) {
    case Act::none: return v;
    case Act::gelu_erf: return 0.5 * v * (1.0 + std::erf(v / std::sqrt(2.0)));
    case Act::gelu_tanh: {
      const double c = std::sqrt(2.0 / 3.14159265358979323846);
      return 0.5 * v * (1.0 + std::tanh(c * (v + 0.044715 * v * v * v)));
    }
    case Act::silu: return v / (1.0 + std::exp(-v));
  }
  return v;
}

void linear(int m, const float* x, int ldx, const float* w, int n, int k, const float* bias, const Epilogue& e,
            float* y, int ldy) {
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      double s = 0.0;
      for (int kk = 0; kk < k; ++kk) s += double(x[std::size_t(i) * ldx + kk]) * double(w[std::size_t(j) * k + kk]);
      if (bias) s += double(bias[j]);
      if (e.row_bias) s += double(e.row_bias[i]);
      double v = act(e.act, s);
      float& out = y[std::size_t(i) * ldy + j];
      if (e.accumulate) {
        const double g = e.gate ? double(e.gate[std::size_t(i) * e.ldg + j]) : 1.0;
        v = double(out) + g * v;
      }
      out = float(v);
    }
  }
}

namespace {

// The reduced-precision GEMMs' reference: every input and weight rounded by
// `round`, the (exact) products summed in fp32 in k order from 0, the
// epilogue in double.
void linear_rounded(int m, const float* x, int ldx, const float* w, int n, int k, const float* bias,
                    const Epilogue& e, float* y, int ldy, float (*round)(float)) {
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) {
      float s = 0.0f;
      for (int kk = 0; kk < k; ++kk)
        s = s + round(x[std::size_t(i) * ldx + kk]) * round(w[std::size_t(j) * k + kk]);
      double v = s;
      if (bias) v += double(bias[j]);
      if (e.row_bias) v += double(e.row_bias[i]);
      v = act(e.act, v);
      float& out = y[std::size_t(i) * ldy + j];
      if (e.accumulate) {
        const double g = e.gate ? double(e.gate[std::size_t(i) * e.ldg + j]) : 1.0;
        v = double(out) + g * v;
      }
      out = float(v);
    }
  }
}

}  // namespace

void linear_bf16(int m, const float* x, int ldx, const float* w, int n, int k, const float* bias, const Epilogue& e,
                 float* y, int ldy) {
  linear_rounded(m, x, ldx, w, n, k, bias, e, y, ldy, bf16_round);
}

void linear_f16(int m, const float* x, int ldx, const float* w, int n, int k, const float* bias, const Epilogue& e,
                float* y, int ldy) {
  linear_rounded(m, x, ldx, w, n, k, bias, e, y, ldy, f16_round);
}

void layernorm(int m, int n, const float* x, int ldx, const float* gamma, const float* beta, float eps,
               const float* shift, const float* scale, int ldm, float* y, int ldy) {
  std::vector<double> row(static_cast<std::size_t>(n > 0 ? n : 0));
  for (int r = 0; r < m; ++r) {
    for (int j = 0; j < n; ++j) row[j] = x[std::size_t(r) * ldx + j];  // x and y may alias
    double mean = 0.0;
    for (int j = 0; j < n; ++j) mean += row[j];
    mean /= n;
    double var = 0.0;
    for (int j = 0; j < n; ++j) var += (row[j] - mean) * (row[j] - mean);
    var /= n;
    const double inv = 1.0 / std::sqrt(var + double(eps));
    for (int j = 0; j < n; ++j) {
      double v = (row[j] - mean) * inv;
      if (gamma) v *= gamma[j];
      if (beta) v += beta[j];
      if (scale) v *= 1.0 + double(scale[std::size_t(r) * ldm + j]);
      if (shift) v += double(shift[std::size_t(r) * ldm + j]);
      y[std::size_t(r) * ldy + j] = float(v);
    }
  }
}

void activate(Act a, int n, float* x) {
  for (int i = 0; i < n; ++i) x[i] = float(act(a, x[i]));
}

void softmax(int n, float* x) {
  double mx = x[0];
  for (int i = 1; i < n; ++i) mx = x[i] > mx ? x[i] : mx;
  std::vector<double> e(static_cast<std::size_t>(n));
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    e[i] = std::exp(double(x[i]) - mx);
    sum += e[i];
  }
  for (int i = 0; i < n; ++i) x[i] = float(e[i] / sum);
}

void exp(int n, const float* x, float* y) {
  for (int i = 0; i < n; ++i) y[i] = float(std::exp(double(x[i])));
}

void attention(int lq, int lk, int heads, int dh, float scale, const float* q, int ldq, const float* k, int ldk,
               const float* v, int ldv, const std::uint8_t* key_mask, float* o, int ldo, int h0, int h1,
               float* scratch) {
  (void)heads;
  (void)scratch;
  std::vector<double> s(static_cast<std::size_t>(lk > 0 ? lk : 0));
  for (int h = h0; h < h1; ++h) {
    for (int i = 0; i < lq; ++i) {
      double mx = -INFINITY;
      bool any = false;
      for (int j = 0; j < lk; ++j) {
        if (key_mask && key_mask[j]) continue;
        double dot = 0.0;
        for (int d = 0; d < dh; ++d) {
          dot += double(q[std::size_t(i) * ldq + std::size_t(h) * dh + d]) *
                 double(k[std::size_t(j) * ldk + std::size_t(h) * dh + d]);
        }
        s[j] = double(scale) * dot;
        if (!any || s[j] > mx) mx = s[j];
        any = true;
      }
      double sum = 0.0;
      for (int j = 0; j < lk; ++j) {
        if (key_mask && key_mask[j]) continue;
        s[j] = std::exp(s[j] - mx);
        sum += s[j];
      }
      for (int d = 0; d < dh; ++d) {
        double acc = 0.0;
        for (int j = 0; j < lk; ++j) {
          if (key_mask && key_mask[j]) continue;
          acc += s[j] / sum * double(v[std::size_t(j) * ldv + std::size_t(h) * dh + d]);
        }
        o[std::size_t(i) * ldo + std::size_t(h) * dh + d] = any ? float(acc) : 0.0f;
      }
    }
  }
}

}  // namespace dfp::kernels::ref
