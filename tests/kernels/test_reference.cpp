// The references themselves, on values worked out by hand or by an
// independent formula, so that the ISA tests compare against something right.
#include "kernel_test_util.h"

namespace dfp::kernels::test {

TEST_CASE("ref::act on known values") {
  // GELU(1) = Phi(1) = 0.841344746..., GELU(-1) = -0.158655254...
  CHECK(ref::act(Act::gelu_erf, 1.0) == doctest::Approx(0.8413447460685429).epsilon(1e-15));
  CHECK(ref::act(Act::gelu_erf, -1.0) == doctest::Approx(-0.15865525393145707).epsilon(1e-14));
  // tanh form: 0.5 (1 + tanh(0.7978845608 * 1.044715)) = 0.8411919906...
  CHECK(ref::act(Act::gelu_tanh, 1.0) == doctest::Approx(0.8411919906082768).epsilon(1e-14));
  // SiLU(1) = 1 / (1 + e^-1) = 0.7310585786...
  CHECK(ref::act(Act::silu, 1.0) == doctest::Approx(0.7310585786300049).epsilon(1e-15));
  CHECK(ref::act(Act::none, -3.5) == -3.5);
  CHECK(ref::act(Act::gelu_erf, 0.0) == 0.0);
}

TEST_CASE("ref::linear on a 2 x 3 x 2 example with every epilogue part") {
  const float x[] = {1, 2, 3, /* row 1 */ -1, 0, 2};
  const float w[] = {1, 0, -1, /* n = 1 */ 2, 1, 0};  // W[N=2][K=3]
  const float bias[] = {0.5f, -1};
  const float gate[] = {2, 3, /* row 1 */ -1, 0.5f};
  float y[4] = {10, 20, 30, 40};
  Epilogue e;
  ref::linear(2, x, 3, w, 2, 3, bias, e, y, 2);
  // x.w: row 0 -> (1 - 3, 2 + 2) = (-2, 4); row 1 -> (-1 - 2, -2) = (-3, -2); + bias
  CHECK(y[0] == -1.5f);
  CHECK(y[1] == 3.0f);
  CHECK(y[2] == -2.5f);
  CHECK(y[3] == -3.0f);
  float acc[4] = {10, 20, 30, 40};
  e.accumulate = true;
  e.gate = gate;
  e.ldg = 2;
  ref::linear(2, x, 3, w, 2, 3, bias, e, acc, 2);
  CHECK(acc[0] == 10 + 2 * -1.5f);
  CHECK(acc[1] == 20 + 3 * 3.0f);
  CHECK(acc[2] == 30 + -1 * -2.5f);
  CHECK(acc[3] == 40 + 0.5f * -3.0f);
}

TEST_CASE("ref::layernorm of [1, 2, 3, 4] with affine and modulation") {
  // mean 2.5, biased var 1.25
  const float x[] = {1, 2, 3, 4};
  const float g[] = {2, 2, 2, 2}, b[] = {1, 1, 1, 1}, sh[] = {0, 0, 0, 1}, sc[] = {0, 1, 0, 0};
  float y[4];
  ref::layernorm(1, 4, x, 4, g, b, 0.0f, sh, sc, 4, y, 4);
  const double r = 1 / std::sqrt(1.25);
  CHECK(y[0] == doctest::Approx(-1.5 * r * 2 + 1));
  CHECK(y[1] == doctest::Approx((-0.5 * r * 2 + 1) * 2));
  CHECK(y[2] == doctest::Approx(0.5 * r * 2 + 1));
  CHECK(y[3] == doctest::Approx(1.5 * r * 2 + 1 + 1));
}

TEST_CASE("ref::softmax, ref::exp, ref::attention on small cases") {
  float s[3] = {0, std::log(2.0f), std::log(5.0f)};
  ref::softmax(3, s);
  CHECK(s[0] == doctest::Approx(1.0 / 8));
  CHECK(s[1] == doctest::Approx(2.0 / 8));
  CHECK(s[2] == doctest::Approx(5.0 / 8));
  const float in[2] = {0, 1};
  float out[2];
  ref::exp(2, in, out);
  CHECK(out[0] == 1.0f);
  CHECK(out[1] == doctest::Approx(2.718281828459045));
  // One head, dh = 1: scores q k_j = (0, ln 3); weights 1/4, 3/4; O = 0.25 * 4 + 0.75 * 8 = 7.
  const float q[1] = {1}, k[2] = {0, std::log(3.0f)}, v[2] = {4, 8};
  float o[1] = {-1};
  ref::attention(1, 2, 1, 1, 1.0f, q, 1, k, 1, v, 1, nullptr, o, 1, 0, 1, nullptr);
  CHECK(o[0] == doctest::Approx(7.0));
  const std::uint8_t mask[2] = {0, 1};
  ref::attention(1, 2, 1, 1, 1.0f, q, 1, k, 1, v, 1, mask, o, 1, 0, 1, nullptr);
  CHECK(o[0] == doctest::Approx(4.0));
  const std::uint8_t all[2] = {1, 1};
  ref::attention(1, 2, 1, 1, 1.0f, q, 1, k, 1, v, 1, all, o, 1, 0, 1, nullptr);
  CHECK(o[0] == 0.0f);
}

}  // namespace dfp::kernels::test
