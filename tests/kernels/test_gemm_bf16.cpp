// The bf16 GEMM (kernels/bf16.h) against ref::linear_bf16: the emulated path
// on every fp32 ISA path this machine has, the avx512bf16 kernel where the
// CPU has AVX512-BF16 (its own CTest entry, skipped elsewhere).
#include <algorithm>

#include "kernel_test_util.h"
#include "kernels/bf16.h"
#include "tests/common/skip.h"

namespace dfp::kernels::test {
namespace {

std::uint16_t b16(float f) { return bf16_from_float(f); }

enum class Mode { store, accumulate, gated };

struct Shape {
  int m, k, n;
};

struct Problem {
  Shape s;
  Act act;
  bool bias, row_bias;
  Mode mode;
  int ldx, ldy, ldg;
  std::vector<float> w;          // [N][K] fp32, the reference's input
  std::vector<std::uint16_t> wb;  // [N][K] bf16
  Guarded<float> x, bias_v, row_bias_v, gate, wt;
  Guarded<std::uint16_t> wt16;
  Out y;
  bool native;

  Problem(Shape s_, Act a, bool b, bool rb, Mode md, int pad, bool native_, Rng& rng)
      : s(s_), act(a), bias(b), row_bias(rb), mode(md), ldx(s.k + pad), ldy(s.n + pad), ldg(s.n + 2 * pad),
        w(std::size_t(s.n) * s.k), wb(w.size()), x(std::size_t(s.m - 1) * ldx + s.k), bias_v(std::size_t(s.n)),
        row_bias_v(std::size_t(s.m)), gate(std::size_t(s.m - 1) * ldg + s.n),
        wt(native_ ? 1 : packed_size(s.n, s.k)), wt16(native_ ? packed_size_bf16(s.n, s.k) : 1),
        y(std::size_t(s.m - 1) * ldy + s.n), native(native_) {
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = int(i % std::size_t(ldx)) < s.k ? rng.uniform(-1, 1) : sentinel();
    for (std::size_t i = 0; i < gate.size(); ++i) gate[i] = rng.uniform(-2, 2);
    rng.fill(w, w.size(), -1, 1);
    for (std::size_t i = 0; i < w.size(); ++i) wb[i] = b16(w[i]);
    rng.fill(bias_v, bias_v.size(), -1, 1);
    rng.fill(row_bias_v, row_bias_v.size(), -1, 1);
    if (native)
      pack_linear_bf16(wb.data(), s.n, s.k, wt16.data());
    else
      pack_linear_bf16_as_f32(wb.data(), s.n, s.k, wt.data());
    for (std::size_t i = 0; i < y.size(); ++i) y[i] = mode == Mode::store ? sentinel() : rng.uniform(-3, 3);
    y.snapshot();
  }
  PackedLinear packed() const {
    PackedLinear p = panels(native ? nullptr : wt.data(), bias ? bias_v.data() : nullptr, s.k, s.n);
    p.wt_bf16 = native ? wt16.data() : nullptr;
    p.bf16_input = true;
    return p;
  }
  Epilogue epilogue() const {
    Epilogue e;
    e.act = act;
    if (row_bias) e.row_bias = row_bias_v.data();
    e.accumulate = mode != Mode::store;
    if (mode == Mode::gated) e.gate = gate.data(), e.ldg = ldg;
    return e;
  }
  void reset_y() {
    for (std::size_t i = 0; i < y.size(); ++i) y[i] = y.before()[i];
  }
  std::string describe() const {
    std::ostringstream o;
    o << (native ? "avx512bf16" : "emulated") << " M=" << s.m << " K=" << s.k << " N=" << s.n << " act=" << act_name(act)
      << " bias=" << bias << " row_bias=" << row_bias << " mode=" << int(mode) << " ldx=" << ldx;
    return o.str();
  }
};

// y against ref::linear_bf16. Tolerance (reason): the emulated path's sums
// are the reference's bits (both sum the exact products in fp32 in k order),
// so only the epilogue differs (float against double: two roundings of the
// bias adds, the activation's own error, scaled by its slope); the
// avx512bf16 kernel adds each pair's two products to the sum in an order of
// its own, within K roundings of the running sum: (K + 1) eps sum_k |x w|
// over the rounded values. The accumulate step as in test_gemm.
void check(Problem& p, Mismatches& mm) {
  const PackedLinear pw = p.packed();
  const Epilogue e = p.epilogue();
  std::vector<float> want(p.y.size());
  for (std::size_t i = 0; i < want.size(); ++i) want[i] = p.y.before()[i];
  ref::linear_bf16(p.s.m, p.x.data(), p.ldx, p.w.data(), p.s.n, p.s.k, pw.bias, e, want.data(), p.ldy);
  const std::string where = p.describe();
  for (int i = 0; i < p.s.m; ++i)
    for (int c = 0; c < p.s.n; ++c) {
      double mag = 0, v = 0, sum_mag = 0;
      for (int k = 0; k < p.s.k; ++k) {
        const double xw = double(bf16_round(p.x[std::size_t(i) * p.ldx + k])) * double(p.w.size() ? bf16_to_float(p.wb[std::size_t(c) * p.s.k + k]) : 0);
        sum_mag += std::fabs(xw);
        v += xw;
      }
      if (pw.bias) mag += std::fabs(double(pw.bias[c])), v += double(pw.bias[c]);
      if (e.row_bias) mag += std::fabs(double(e.row_bias[i])), v += double(e.row_bias[i]);
      const double a = ref::act(p.act, v);
      const double acc_err = p.native ? (p.s.k + 1) * kEps * sum_mag : 0.0;
      double tol = act_lipschitz(p.act) * (acc_err + 2 * kEps * (mag + std::fabs(v))) + act_tol(p.act, v, a);
      const std::size_t at = std::size_t(i) * p.ldy + c;
      if (e.accumulate) {
        const double g = e.gate ? std::fabs(double(e.gate[std::size_t(i) * e.ldg + c])) : 1.0;
        tol = g * tol + 2 * kEps * (std::fabs(double(p.y.before()[at])) + g * std::fabs(a));
      }
      mm.check(p.y[at], want[at], tol + 1e-30, where + " at m=" + std::to_string(i) + " n=" + std::to_string(c));
    }
}

const Shape kShapes[] = {{1, 1, 1},   {1, 2, 16},   {3, 7, 5},     {12, 32, 32},  {13, 33, 47}, {5, 64, 96},
                         {4, 17, 70}, {25, 192, 192}, {6, 768, 40}, {11, 80, 512}, {2, 31, 33},  {24, 129, 17}};

// Every shape and a rotation of epilogues; each result also split into
// three column ranges and two row ranges, which must give the same bits.
void run_all(bool native, unsigned seed) {
  Rng rng(seed);
  Mismatches mm, bits;
  int vi = 0;
  for (Shape s : kShapes)
    for (int rep = 0; rep < 4; ++rep, ++vi) {
      const Act act = kActs[vi % 4];
      const Mode mode = Mode(vi % 3);
      Problem p(s, act, (vi / 3) % 2 == 0, (vi / 5) % 2 == 1, mode, vi % 2 ? 3 : 0, native, rng);
      const PackedLinear pw = p.packed();
      const Epilogue e = p.epilogue();
      gemm(s.m, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, 0, s.n);
      const std::size_t overrun = p.y.changed_outside([&](std::size_t i) {
        return int(i / std::size_t(p.ldy)) < s.m && int(i % std::size_t(p.ldy)) < s.n;
      });
      if (overrun) mm.check(float(overrun), 0, 0, p.describe() + ": elements written outside the output");
      check(p, mm);
      const std::vector<float> full = p.y.copy();
      const int a = rng.below(s.n + 1), b = a + rng.below(s.n - a + 1), r = rng.below(s.m + 1);
      p.reset_y();
      gemm(s.m, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, b, s.n);
      gemm(s.m, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, 0, a);
      gemm(s.m, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, a, b);
      const std::vector<float> split = p.y.copy();
      p.reset_y();
      Epilogue er = e;
      if (er.gate) er.gate += std::size_t(r) * er.ldg;
      if (er.row_bias) er.row_bias += r;
      gemm(r, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, 0, s.n);
      gemm(s.m - r, p.x.data() + std::size_t(r) * p.ldx, p.ldx, pw, er, p.y.data() + std::size_t(r) * p.ldy, p.ldy, 0, s.n);
      std::size_t diff = 0;
      for (std::size_t i = 0; i < full.size(); ++i)
        diff += (bits_of(full[i]) != bits_of(split[i])) + (bits_of(full[i]) != bits_of(p.y[i]));
      bits.check(float(diff), 0, 0, p.describe() + ": values differing from the one-call result");
    }
  DFP_CHECK_MISMATCHES(mm);
  DFP_CHECK_MISMATCHES(bits);
  MESSAGE(std::string(native ? "avx512bf16" : "emulated"), ": worst error / tolerance ", mm.worst);
}

}  // namespace

TEST_CASE("bf16_from_float: round to nearest even, ties to even, fp32 denormals to signed zero, NaN stays NaN") {
  CHECK(b16(1.0f) == 0x3f80);
  CHECK(b16(1.0f + 0x1p-8f) == 0x3f80);               // tie, even below
  CHECK(b16(1.0f + 3 * 0x1p-8f) == 0x3f82);           // tie, even above
  CHECK(b16(1.0f + 0x1p-8f + 0x1p-20f) == 0x3f81);    // past the tie
  CHECK(b16(1.0f + 0x1p-8f - 0x1p-20f) == 0x3f80);    // short of it
  CHECK(b16(-1.5f) == 0xbfc0);
  CHECK(b16(0.0f) == 0x0000);
  CHECK(b16(-0.0f) == 0x8000);
  CHECK(b16(1e-40f) == 0x0000);                        // fp32 denormal
  CHECK(b16(-1e-40f) == 0x8000);
  CHECK(b16(0x1p-126f) == 0x0080);                     // smallest normal
  CHECK(b16(INFINITY) == 0x7f80);
  CHECK(b16(-INFINITY) == 0xff80);
  CHECK(b16(3.4e38f) == 0x7f80);                       // past the largest bf16 (3.3895e38)
  CHECK(b16(3.3895e38f) == 0x7f7f);
  const std::uint16_t n = b16(std::nanf(""));
  CHECK((n & 0x7f80) == 0x7f80);
  CHECK((n & 0x007f) != 0);
  for (float f : {0.1f, -3.14159f, 1234.567f, 7.7e-30f}) {
    CHECK(bf16_to_float(b16(f)) == bf16_round(f));
    CHECK(std::fabs(bf16_round(f) - f) <= std::fabs(f) * 0x1p-8f);  // half an ulp of 8 bits
  }
}

TEST_CASE("pack_linear_bf16: element (k, c) at panel c/16, pair k/2, lane c%16, half k%2; zero padding") {
  for (Shape s : {Shape{0, 1, 1}, {0, 3, 17}, {0, 32, 16}, {0, 33, 40}}) {
    std::vector<std::uint16_t> w(std::size_t(s.n) * s.k);
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = std::uint16_t(i + 1);
    Guarded<std::uint16_t> out(packed_size_bf16(s.n, s.k));
    pack_linear_bf16(w.data(), s.n, s.k, out.data());
    const int kp = kpairs(s.k);
    std::size_t bad = 0;
    for (int c = 0; c < packed_ld(s.n); ++c)
      for (int k = 0; k < 2 * kp; ++k) {
        const std::uint16_t want = c < s.n && k < s.k ? w[std::size_t(c) * s.k + k] : 0;
        bad += out[std::size_t(c / 16) * kp * 32 + std::size_t(k / 2) * 32 + (c % 16) * 2 + k % 2] != want;
      }
    CHECK_MESSAGE(bad == 0, "K=" << s.k << " N=" << s.n << ": " << bad << " misplaced");
  }
}

TEST_CASE("bf16 gemm, emulated: ref::linear_bf16's sums bit for bit on every ISA path, epilogues within fp32 rounding") {
  force_bf16_path(Bf16Path::emulated);
  for_each_isa([&](Isa) {
    const std::uint64_t before = bf16_calls(Bf16Path::emulated), native = bf16_calls(Bf16Path::avx512bf16);
    run_all(false, 7);
    // The sums themselves: no bias, no activation, stored: every value the reference's bits.
    Rng rng(3);
    Problem p({13, 129, 47}, Act::none, false, false, Mode::store, 1, false, rng);
    gemm(p.s.m, p.x.data(), p.ldx, p.packed(), p.epilogue(), p.y.data(), p.ldy, 0, p.s.n);
    std::vector<float> want(p.y.size());
    ref::linear_bf16(p.s.m, p.x.data(), p.ldx, p.w.data(), p.s.n, p.s.k, nullptr, Epilogue{}, want.data(), p.ldy);
    std::size_t diff = 0;
    for (int i = 0; i < p.s.m; ++i)
      for (int c = 0; c < p.s.n; ++c) diff += bits_of(p.y[std::size_t(i) * p.ldy + c]) != bits_of(want[std::size_t(i) * p.ldy + c]);
    CHECK_MESSAGE(diff == 0, diff << " sums differ from ref::linear_bf16's bits");
    CHECK(bf16_calls(Bf16Path::emulated) > before);
    CHECK(bf16_calls(Bf16Path::avx512bf16) == native);
  });
  clear_forced_bf16_path();
}

TEST_CASE("bf16 gemm, the tolerance tells rounded from unrounded activations") {
  // ref::linear_bf16 against the same weights with x NOT rounded (fp64 sum):
  // the difference is the activations' rounding, and most outputs must lie
  // outside the avx512bf16 test's tolerance, or that test could not see a
  // kernel that forgot to round x.
  Rng rng(11);
  const Shape s{12, 192, 64};
  std::vector<float> x(std::size_t(s.m) * s.k), w(std::size_t(s.n) * s.k), wr(w.size());
  rng.fill(x, x.size(), -1, 1);
  rng.fill(w, w.size(), -1, 1);
  for (std::size_t i = 0; i < w.size(); ++i) wr[i] = bf16_round(w[i]);
  std::vector<float> a(std::size_t(s.m) * s.n), b(a.size());
  ref::linear_bf16(s.m, x.data(), s.k, w.data(), s.n, s.k, nullptr, Epilogue{}, a.data(), s.n);
  ref::linear(s.m, x.data(), s.k, wr.data(), s.n, s.k, nullptr, Epilogue{}, b.data(), s.n);
  int outside = 0;
  for (int i = 0; i < s.m; ++i)
    for (int c = 0; c < s.n; ++c) {
      double mag = 0;
      for (int k = 0; k < s.k; ++k) mag += std::fabs(double(bf16_round(x[std::size_t(i) * s.k + k])) * wr[std::size_t(c) * s.k + k]);
      const double tol = (s.k + 1) * kEps * mag;
      outside += std::fabs(double(a[std::size_t(i) * s.n + c]) - b[std::size_t(i) * s.n + c]) > tol;
    }
  CHECK_MESSAGE(outside > s.m * s.n * 3 / 4, outside << " of " << s.m * s.n << " outside the tolerance");
}

// Its own CTest entry (test_kernels_bf16_avx512bf16, "avx512bf16 kernel*"): skipped on a CPU without AVX512-BF16.
TEST_CASE("avx512bf16 kernel: within fp32 accumulation error of ref::linear_bf16") {
  if (!cpu_has_avx512bf16()) dfp::test::skip("this CPU has no AVX512-BF16: the avx512bf16 kernel is not tested");
  force_bf16_path(Bf16Path::avx512bf16);
  REQUIRE(bf16_path() == Bf16Path::avx512bf16);
  const std::uint64_t before = bf16_calls(Bf16Path::avx512bf16), emulated = bf16_calls(Bf16Path::emulated);
  run_all(true, 5);
  CHECK(bf16_calls(Bf16Path::avx512bf16) > before);
  CHECK(bf16_calls(Bf16Path::emulated) == emulated);
  clear_forced_bf16_path();
}

TEST_CASE("bf16_path: avx512bf16 only where the CPU has it and the active ISA path is avx512") {
  clear_forced_bf16_path();
  for (int i = 0; i < kIsaCount; ++i) {
    if (!isa_supported(Isa(i))) continue;
    force_isa(Isa(i));
    const bool native = cpu_has_avx512bf16() && std::string(isa_name(Isa(i))) == "avx512";
    CHECK_MESSAGE(bf16_path() == (native ? Bf16Path::avx512bf16 : Bf16Path::emulated), isa_name(Isa(i)));
  }
  force_isa(best_isa());
  if (!cpu_has_avx512bf16()) {
    CHECK_THROWS_WITH(force_bf16_path(Bf16Path::avx512bf16), "force_bf16_path(avx512bf16): this CPU has no AVX512-BF16");
  }
}

}  // namespace dfp::kernels::test
