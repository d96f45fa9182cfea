// The bf16 and fp16 GEMMs (kernels/bf16.h, kernels/f16.h) against
// ref::linear_bf16 / ref::linear_f16: the emulated paths on every fp32 ISA
// path this machine has; the native kernels where the CPU has them, each in
// its own CTest entry (skipped elsewhere): avx512bf16 on x86, bfdot (bf16,
// FEAT_BF16) and fmlal (fp16, FEAT_FHM) on aarch64.
#include <algorithm>

#include "kernel_test_util.h"
#include "kernels/bf16.h"
#include "kernels/f16.h"
#include "kernels/isa.h"
#include "tests/common/skip.h"

namespace dfp::kernels::test {
namespace {

std::uint16_t b16(float f) { return bf16_from_float(f); }
std::uint16_t h16(float f) { return f16_from_float(f); }

enum class Mode { store, accumulate, gated };
// The kernel under test: the emulated path of a type, or a native kernel.
enum class Kernel { bf16_emulated, f16_emulated, avx512bf16, bfdot, fmlal };
bool is_f16(Kernel k) { return k == Kernel::f16_emulated || k == Kernel::fmlal; }
bool is_native(Kernel k) { return k != Kernel::bf16_emulated && k != Kernel::f16_emulated; }
const char* kernel_name(Kernel k) {
  switch (k) {
    case Kernel::bf16_emulated: return "bf16 emulated";
    case Kernel::f16_emulated: return "fp16 emulated";
    case Kernel::avx512bf16: return "avx512bf16";
    case Kernel::bfdot: return "bfdot";
    case Kernel::fmlal: return "fmlal";
  }
  return "?";
}

struct Shape {
  int m, k, n;
};

struct Problem {
  Shape s;
  Act act;
  bool bias, row_bias;
  Mode mode;
  int ldx, ldy, ldg;
  Kernel kernel;
  bool f16, native;
  std::vector<float> w;          // [N][K] fp32, the reference's input
  std::vector<std::uint16_t> wb;  // [N][K] bf16 or fp16
  Guarded<float> x, bias_v, row_bias_v, gate, wt;
  Guarded<std::uint16_t> wt16;
  Out y;

  Problem(Shape s_, Act a, bool b, bool rb, Mode md, int pad, Kernel kernel_, Rng& rng)
      : s(s_), act(a), bias(b), row_bias(rb), mode(md), ldx(s.k + pad), ldy(s.n + pad), ldg(s.n + 2 * pad),
        kernel(kernel_), f16(is_f16(kernel_)), native(is_native(kernel_)), w(std::size_t(s.n) * s.k), wb(w.size()),
        x(std::size_t(s.m - 1) * ldx + s.k), bias_v(std::size_t(s.n)), row_bias_v(std::size_t(s.m)),
        gate(std::size_t(s.m - 1) * ldg + s.n), wt(native ? 1 : packed_size(s.n, s.k)),
        wt16(!native ? 1 : f16 ? packed_size(s.n, s.k) : packed_size_bf16(s.n, s.k)),
        y(std::size_t(s.m - 1) * ldy + s.n) {
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = int(i % std::size_t(ldx)) < s.k ? rng.uniform(-1, 1) : sentinel();
    for (std::size_t i = 0; i < gate.size(); ++i) gate[i] = rng.uniform(-2, 2);
    rng.fill(w, w.size(), -1, 1);
    for (std::size_t i = 0; i < w.size(); ++i) wb[i] = f16 ? h16(w[i]) : b16(w[i]);
    rng.fill(bias_v, bias_v.size(), -1, 1);
    rng.fill(row_bias_v, row_bias_v.size(), -1, 1);
    if (native)
      (f16 ? pack_linear_f16 : pack_linear_bf16)(wb.data(), s.n, s.k, wt16.data());
    else
      (f16 ? pack_linear_f16_as_f32 : pack_linear_bf16_as_f32)(wb.data(), s.n, s.k, wt.data());
    for (std::size_t i = 0; i < y.size(); ++i) y[i] = mode == Mode::store ? sentinel() : rng.uniform(-3, 3);
    y.snapshot();
  }
  float round(float v) const { return f16 ? f16_round(v) : bf16_round(v); }
  float weight(std::size_t i) const { return f16 ? f16_to_float(wb[i]) : bf16_to_float(wb[i]); }
  PackedLinear packed() const {
    PackedLinear p = panels(native ? nullptr : wt.data(), bias ? bias_v.data() : nullptr, s.k, s.n);
    (f16 ? p.wt_f16 : p.wt_bf16) = native ? wt16.data() : nullptr;
    (f16 ? p.f16_input : p.bf16_input) = true;
    return p;
  }
  void reference(const Epilogue& e, float* out) const {
    (f16 ? ref::linear_f16 : ref::linear_bf16)(s.m, x.data(), ldx, w.data(), s.n, s.k, bias ? bias_v.data() : nullptr, e,
                                               out, ldy);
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
    o << kernel_name(kernel) << " M=" << s.m << " K=" << s.k << " N=" << s.n << " act=" << act_name(act)
      << " bias=" << bias << " row_bias=" << row_bias << " mode=" << int(mode) << " ldx=" << ldx;
    return o.str();
  }
};

// y against the reference. Tolerance (reason): the emulated paths' and the
// fmlal kernel's sums are the reference's bits (all sum the exact products
// in fp32 in k order from 0, one rounding a step), so only the epilogue
// differs (float against double: two roundings of the bias adds, the
// activation's own error, scaled by its slope); the avx512bf16 and bfdot
// kernels add each pair's two products to the sum in an order of their own,
// within K roundings of the running sum: (K + 1) eps sum_k |x w| over the
// rounded values. The accumulate step as in test_gemm.
void check(Problem& p, Mismatches& mm) {
  const PackedLinear pw = p.packed();
  const Epilogue e = p.epilogue();
  std::vector<float> want(p.y.size());
  for (std::size_t i = 0; i < want.size(); ++i) want[i] = p.y.before()[i];
  p.reference(e, want.data());
  const bool pair_order = p.kernel == Kernel::avx512bf16 || p.kernel == Kernel::bfdot;
  const std::string where = p.describe();
  for (int i = 0; i < p.s.m; ++i)
    for (int c = 0; c < p.s.n; ++c) {
      double mag = 0, v = 0, sum_mag = 0;
      for (int k = 0; k < p.s.k; ++k) {
        const double xw = double(p.round(p.x[std::size_t(i) * p.ldx + k])) * double(p.weight(std::size_t(c) * p.s.k + k));
        sum_mag += std::fabs(xw);
        v += xw;
      }
      if (pw.bias) mag += std::fabs(double(pw.bias[c])), v += double(pw.bias[c]);
      if (e.row_bias) mag += std::fabs(double(e.row_bias[i])), v += double(e.row_bias[i]);
      const double a = ref::act(p.act, v);
      const double acc_err = pair_order ? (p.s.k + 1) * kEps * sum_mag : 0.0;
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
void run_all(Kernel kernel, unsigned seed) {
  Rng rng(seed);
  Mismatches mm, bits;
  int vi = 0;
  for (Shape s : kShapes)
    for (int rep = 0; rep < 4; ++rep, ++vi) {
      const Act act = kActs[vi % 4];
      const Mode mode = Mode(vi % 3);
      Problem p(s, act, (vi / 3) % 2 == 0, (vi / 5) % 2 == 1, mode, vi % 2 ? 3 : 0, kernel, rng);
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
  MESSAGE(std::string(kernel_name(kernel)), ": worst error / tolerance ", mm.worst);
}

// The sums alone (no bias, no activation, stored) of a path whose sums are
// the reference's bits: every value the reference's bits.
void check_sum_bits(Kernel kernel) {
  Rng rng(3);
  Problem p({13, 129, 47}, Act::none, false, false, Mode::store, 1, kernel, rng);
  gemm(p.s.m, p.x.data(), p.ldx, p.packed(), p.epilogue(), p.y.data(), p.ldy, 0, p.s.n);
  std::vector<float> want(p.y.size());
  p.reference(Epilogue{}, want.data());
  std::size_t diff = 0;
  for (int i = 0; i < p.s.m; ++i)
    for (int c = 0; c < p.s.n; ++c) diff += bits_of(p.y[std::size_t(i) * p.ldy + c]) != bits_of(want[std::size_t(i) * p.ldy + c]);
  CHECK_MESSAGE(diff == 0, kernel_name(kernel) << ": " << diff << " sums differ from the reference's bits");
}

// An emulated path on every fp32 ISA path: the sums the reference's bits,
// served by the emulated path alone (`native`: this target's native kernel
// of the type, whose counter must not move).
template <class Path>
void run_emulated(Kernel kernel, Path emulated, Path native, void (*force)(Path), std::uint64_t (*calls)(Path),
                  void (*clear)(), unsigned seed) {
  force(emulated);
  for_each_isa([&](Isa) {
    const std::uint64_t before = calls(emulated), native_before = calls(native);
    run_all(kernel, seed);
    check_sum_bits(kernel);
    CHECK(calls(emulated) > before);
    CHECK(calls(native) == native_before);
  });
  clear();
}

// A native kernel's run: forced through its type's path functions, served
// by that path alone (the call counters), then the automatic choice back.
template <class Path>
void run_native(Kernel kernel, Path path, Path emulated, void (*force)(Path), Path (*chosen)(),
                std::uint64_t (*calls)(Path), void (*clear)()) {
  force(path);
  REQUIRE(chosen() == path);
  const std::uint64_t before = calls(path), emulated_before = calls(emulated);
  run_all(kernel, 5);
  if (kernel == Kernel::fmlal) check_sum_bits(kernel);
  CHECK(calls(path) > before);
  CHECK(calls(emulated) == emulated_before);
  clear();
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

TEST_CASE("f16_from_float: IEEE round to nearest even, subnormals, inf from 65520, NaN stays NaN") {
  CHECK(h16(1.0f) == 0x3c00);
  CHECK(h16(1.0f + 0x1p-11f) == 0x3c00);               // tie, even below
  CHECK(h16(1.0f + 3 * 0x1p-11f) == 0x3c02);           // tie, even above
  CHECK(h16(1.0f + 0x1p-11f + 0x1p-20f) == 0x3c01);    // past the tie
  CHECK(h16(-2.0f) == 0xc000);
  CHECK(h16(0.0f) == 0x0000);
  CHECK(h16(-0.0f) == 0x8000);
  CHECK(h16(65504.0f) == 0x7bff);                      // the largest fp16
  CHECK(h16(65519.99f) == 0x7bff);
  CHECK(h16(65520.0f) == 0x7c00);                      // the tie above it rounds to inf
  CHECK(h16(-1e6f) == 0xfc00);
  CHECK(h16(INFINITY) == 0x7c00);
  CHECK(h16(0x1p-14f) == 0x0400);                      // smallest normal
  CHECK(h16(0x1p-24f) == 0x0001);                      // smallest subnormal
  CHECK(h16(0x1p-25f) == 0x0000);                      // its half: tie to even, zero
  CHECK(h16(0x1p-25f + 0x1p-40f) == 0x0001);
  CHECK(h16(3 * 0x1p-25f) == 0x0002);                  // 1.5 units: tie to even, 2
  CHECK(h16(-0x1p-20f) == 0x8010);
  CHECK(h16(1e-40f) == 0x0000);
  const std::uint16_t n = h16(std::nanf(""));
  CHECK((n & 0x7c00) == 0x7c00);
  CHECK((n & 0x03ff) != 0);
  CHECK(f16_to_float(0x0001) == 0x1p-24f);
  CHECK(f16_to_float(0x03ff) == 1023 * 0x1p-24f);
  CHECK(f16_to_float(0xfbff) == -65504.0f);
}

// An independent conversion: the compiler's half type (aarch64: __fp16,
// converted by FCVT; x86: _Float16, by libgcc's __truncsfhf2 without
// AVX512-FP16).
#if defined(__aarch64__)
using CompilerHalf = __fp16;
#define DFP_HAVE_COMPILER_HALF 1
#elif defined(__FLT16_MAX__)
using CompilerHalf = _Float16;
#define DFP_HAVE_COMPILER_HALF 1
#endif
TEST_CASE("f16_from_float and f16_to_float agree with the compiler's half-precision conversions") {
#if DFP_HAVE_COMPILER_HALF
  std::size_t bad = 0;
  for (std::uint32_t h = 0; h < 0x10000u; ++h) {  // every fp16 value, widened
    const std::uint16_t v = std::uint16_t(h);
    CompilerHalf hf;
    std::memcpy(&hf, &v, 2);
    const float want = float(hf), got = f16_to_float(v);
    bad += std::isnan(want) ? !std::isnan(got) : bits_of(want) != bits_of(got);
  }
  CHECK_MESSAGE(bad == 0, bad << " of 65536 fp16 values widened differently");
  bad = 0;
  for (std::uint64_t b = 0; b < (std::uint64_t(1) << 32); b += 4093) {  // 1.05 M fp32 values, narrowed
    float f;
    const std::uint32_t bb = std::uint32_t(b);
    std::memcpy(&f, &bb, 4);
    const CompilerHalf hf = CompilerHalf(f);
    std::uint16_t want;
    std::memcpy(&want, &hf, 2);
    const std::uint16_t got = h16(f);
    bad += std::isnan(f) ? (got & 0x7c00) != 0x7c00 || !(got & 0x3ff) : got != want;
  }
  CHECK_MESSAGE(bad == 0, bad << " fp32 values narrowed differently");
#else
  dfp::test::skip("this compiler has no half-precision type");
#endif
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

TEST_CASE("pack_linear_f16: element (k, c) at panel c/16, row k, lane c%16 (pack_linear's layout); zero padding") {
  for (Shape s : {Shape{0, 1, 1}, {0, 3, 17}, {0, 32, 16}, {0, 33, 40}}) {
    std::vector<std::uint16_t> w(std::size_t(s.n) * s.k);
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = std::uint16_t(i + 1);
    Guarded<std::uint16_t> out(packed_size(s.n, s.k));
    pack_linear_f16(w.data(), s.n, s.k, out.data());
    std::size_t bad = 0;
    for (int c = 0; c < packed_ld(s.n); ++c)
      for (int k = 0; k < s.k; ++k) {
        const std::uint16_t want = c < s.n ? w[std::size_t(c) * s.k + k] : 0;
        bad += out[std::size_t(c / 16) * s.k * 16 + std::size_t(k) * 16 + c % 16] != want;
      }
    CHECK_MESSAGE(bad == 0, "K=" << s.k << " N=" << s.n << ": " << bad << " misplaced");
  }
}

TEST_CASE("bf16 gemm, emulated: ref::linear_bf16's sums bit for bit on every ISA path, epilogues within fp32 rounding") {
  run_emulated(Kernel::bf16_emulated, Bf16Path::emulated, DFP_ISA_AARCH64 ? Bf16Path::bfdot : Bf16Path::avx512bf16,
               force_bf16_path, bf16_calls, clear_forced_bf16_path, 7);
}

TEST_CASE("fp16 gemm, emulated: ref::linear_f16's sums bit for bit on every ISA path, epilogues within fp32 rounding") {
  run_emulated(Kernel::f16_emulated, F16Path::emulated, F16Path::fmlal, force_f16_path, f16_calls, clear_forced_f16_path, 9);
}

TEST_CASE("bf16 gemm, the tolerance tells rounded from unrounded activations") {
  // ref::linear_bf16 against the same weights with x NOT rounded (fp64 sum):
  // the difference is the activations' rounding, and most outputs must lie
  // outside the avx512bf16/bfdot tests' tolerance, or those tests could not
  // see a kernel that forgot to round x.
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
  run_native(Kernel::avx512bf16, Bf16Path::avx512bf16, Bf16Path::emulated, force_bf16_path, bf16_path, bf16_calls,
             clear_forced_bf16_path);
}

// Its own CTest entry on aarch64 (test_kernels_bf16_bfdot, "bfdot kernel*"):
// skipped on a CPU without FEAT_BF16 (qemu-aarch64 -cpu cortex-a72).
TEST_CASE("bfdot kernel: within fp32 accumulation error of ref::linear_bf16") {
  if (!cpu_has_arm_bf16()) dfp::test::skip("this CPU has no FEAT_BF16 (BFDOT): the bfdot kernel is not tested");
  run_native(Kernel::bfdot, Bf16Path::bfdot, Bf16Path::emulated, force_bf16_path, bf16_path, bf16_calls,
             clear_forced_bf16_path);
}

// Its own CTest entry on aarch64 (test_kernels_f16_fmlal, "fmlal kernel*"):
// skipped on a CPU without FEAT_FHM (qemu-aarch64 -cpu cortex-a76 has FP16
// arithmetic but not FMLAL).
TEST_CASE("fmlal kernel: ref::linear_f16's sums bit for bit, epilogues within fp32 rounding") {
  if (!cpu_has_fhm()) dfp::test::skip("this CPU has no FEAT_FHM (FMLAL): the fmlal kernel is not tested");
  run_native(Kernel::fmlal, F16Path::fmlal, F16Path::emulated, force_f16_path, f16_path, f16_calls, clear_forced_f16_path);
}

TEST_CASE("bf16_path, f16_path: a native kernel only where the CPU has it and its ISA path is active") {
  clear_forced_bf16_path();
  clear_forced_f16_path();
  for (int i = 0; i < kIsaCount; ++i) {
    if (!isa_supported(Isa(i))) continue;
    force_isa(Isa(i));
    const std::string isa = isa_name(Isa(i));
    const Bf16Path bf = cpu_has_avx512bf16() && isa == "avx512" ? Bf16Path::avx512bf16
                        : cpu_has_arm_bf16() && isa == "neon"   ? Bf16Path::bfdot
                                                                : Bf16Path::emulated;
    CHECK_MESSAGE(bf16_path() == bf, isa);
    CHECK_MESSAGE(f16_path() == (cpu_has_fhm() && isa == "neon" ? F16Path::fmlal : F16Path::emulated), isa);
  }
  force_isa(best_isa());
  if (!cpu_has_avx512bf16())
    CHECK_THROWS_WITH(force_bf16_path(Bf16Path::avx512bf16), "force_bf16_path(avx512bf16): this CPU has no AVX512-BF16");
  if (!cpu_has_arm_bf16())
    CHECK_THROWS_WITH(force_bf16_path(Bf16Path::bfdot), "force_bf16_path(bfdot): this CPU has no FEAT_BF16 (BFDOT)");
  if (!cpu_has_fhm())
    CHECK_THROWS_WITH(force_f16_path(F16Path::fmlal), "force_f16_path(fmlal): this CPU has no FEAT_FHM (FMLAL)");
}

}  // namespace dfp::kernels::test
