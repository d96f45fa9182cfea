// gemm and pack_linear on every ISA path against ref::linear.
#include <algorithm>

#include "kernel_test_util.h"

namespace dfp::kernels::test {
namespace {

enum class Mode { store, accumulate, gated, gate_ignored };
constexpr Mode kModes[] = {Mode::store, Mode::accumulate, Mode::gated, Mode::gate_ignored};

const char* mode_name(Mode m) {
  switch (m) {
    case Mode::store: return "store";
    case Mode::accumulate: return "accumulate";
    case Mode::gated: return "gated";
    case Mode::gate_ignored: return "gate_without_accumulate";
  }
  return "?";
}

struct Shape {
  int m, k, n;
};

struct Variant {
  Act act = Act::none;
  bool bias = false;
  bool row_bias = false;
  Mode mode = Mode::store;
  int ldx_pad = 0, ldy_pad = 0, ldg_pad = 0;
  int ldw_pad = -1;  // -1: pack_linear's W^T; >= 0: a plain [K][N + ldw_pad] right operand
};

// Everything a gemm call reads, with NaN in every stride gap of x and the
// gate so that reading one would show in the result.
struct Problem {
  Shape s;
  Variant v;
  int ldx, ldy, ldg, ldw;
  std::vector<float> w;  // [N][K], unpacked (the reference's layout)
  Guarded<float> x, wt, bias, row_bias, gate;
  Out y;

  Problem(Shape s_, Variant v_, Rng& rng)
      : s(s_), v(v_), ldx(s.k + v.ldx_pad), ldy(s.n + v.ldy_pad), ldg(s.n + v.ldg_pad), ldw(v.ldw_pad < 0 ? packed_ld(s.n) : s.n + v.ldw_pad),
        w(std::size_t(s.n) * s.k), x(std::size_t(s.m - 1) * ldx + s.k), wt(v.ldw_pad < 0 ? packed_size(s.n, s.k) : std::size_t(s.k - 1) * ldw + s.n),
        bias(static_cast<std::size_t>(s.n)), row_bias(static_cast<std::size_t>(s.m)), gate(std::size_t(s.m - 1) * ldg + s.n), y(std::size_t(s.m - 1) * ldy + s.n) {
    for (int i = 0; i < s.m; ++i) {
      for (int c = 0; c < ldx && std::size_t(i) * ldx + c < x.size(); ++c) {
        x[std::size_t(i) * ldx + c] = c < s.k ? rng.uniform(-1, 1) : sentinel();
      }
      for (int c = 0; c < ldg && std::size_t(i) * ldg + c < gate.size(); ++c) {
        gate[std::size_t(i) * ldg + c] = c < s.n ? rng.uniform(-2, 2) : sentinel();
      }
    }
    rng.fill(w, w.size(), -1, 1);
    rng.fill(bias, bias.size(), -1, 1);
    rng.fill(row_bias, row_bias.size(), -1, 1);
    if (v.ldw_pad < 0) {
      pack_linear(w.data(), s.n, s.k, wt.data());
    } else {  // just the K x N values, NaN in the row gaps, the buffer ending at the last one
      for (std::size_t i = 0; i < wt.size(); ++i) {
        const int c = int(i % std::size_t(ldw)), k = int(i / std::size_t(ldw));
        wt[i] = c < s.n ? w[std::size_t(c) * s.k + k] : sentinel();
      }
    }
    const bool acc = v.mode == Mode::accumulate || v.mode == Mode::gated;
    for (int i = 0; i < s.m; ++i) {
      for (int c = 0; c < s.n; ++c) y[std::size_t(i) * ldy + c] = acc ? rng.uniform(-3, 3) : sentinel();
    }
    y.snapshot();
  }

  PackedLinear packed() const {
    const float* b = v.bias ? bias.data() : nullptr;
    return v.ldw_pad < 0 ? panels(wt.data(), b, s.k, s.n) : PackedLinear{wt.data(), b, s.k, s.n, ldw};
  }
  Epilogue epilogue() const {
    Epilogue e;
    e.act = v.act;
    if (v.row_bias) e.row_bias = row_bias.data();
    e.accumulate = v.mode == Mode::accumulate || v.mode == Mode::gated;
    if (v.mode == Mode::gated || v.mode == Mode::gate_ignored) {
      e.gate = gate.data();
      e.ldg = ldg;
    }
    return e;
  }
  bool in_range(std::size_t i, int n0, int n1) const {
    const int c = int(i % std::size_t(ldy));
    return int(i / std::size_t(ldy)) < s.m && c >= n0 && c < n1;
  }
  void reset_y() {
    for (std::size_t i = 0; i < y.size(); ++i) y[i] = y.before()[i];
  }
};

std::string describe(const Problem& p) {
  std::ostringstream s;
  s << "M=" << p.s.m << " K=" << p.s.k << " N=" << p.s.n << " act=" << act_name(p.v.act) << " bias=" << p.v.bias << " row_bias=" << p.v.row_bias
    << " mode=" << mode_name(p.v.mode) << " ldx=" << p.ldx << " ldy=" << p.ldy << " ldg=" << p.ldg
    << (p.v.ldw_pad < 0 ? std::string(" panels") : " ldw=" + std::to_string(p.ldw));
  return s.str();
}

// y vs ref::linear, element by element. Tolerance (reason): the fp32 sum of K
// products, with fma or mul+add, errs by at most K roundings of the running
// sum: (K + 1) * eps * (sum_k |x w| + |bias|) covers it with the bias add;
// the activation can stretch that by its largest slope and adds its own
// error (act_tol); the accumulate step adds |gate| times that and two
// roundings of y + g * a.
void check_against_reference(Problem& p, Mismatches& mm) {
  const std::string where = describe(p);
  std::vector<float> want(p.y.copy().size());
  for (std::size_t i = 0; i < want.size(); ++i) want[i] = p.y.before()[i];
  const PackedLinear pw = p.packed();
  const Epilogue e = p.epilogue();
  ref::linear(p.s.m, p.x.data(), p.ldx, p.w.data(), p.s.n, p.s.k, pw.bias, e, want.data(), p.ldy);
  for (int i = 0; i < p.s.m; ++i) {
    for (int c = 0; c < p.s.n; ++c) {
      double mag = pw.bias ? std::fabs(double(pw.bias[c])) : 0.0, v = pw.bias ? double(pw.bias[c]) : 0.0;
      if (e.row_bias) mag += std::fabs(double(e.row_bias[i])), v += double(e.row_bias[i]);
      for (int k = 0; k < p.s.k; ++k) {
        const double xw = double(p.x[std::size_t(i) * p.ldx + k]) * double(p.w[std::size_t(c) * p.s.k + k]);
        mag += std::fabs(xw);
        v += xw;
      }
      const double a = ref::act(p.v.act, v);
      double tol = act_lipschitz(p.v.act) * (p.s.k + 1) * kEps * mag + act_tol(p.v.act, v, a);
      const std::size_t at = std::size_t(i) * p.ldy + c;
      if (e.accumulate) {
        const double g = e.gate ? std::fabs(double(e.gate[std::size_t(i) * e.ldg + c])) : 1.0;
        tol = g * tol + 2 * kEps * (std::fabs(double(p.y.before()[at])) + g * std::fabs(a));
      }
      mm.check(p.y[at], want[at], tol + 1e-30, where + " at m=" + std::to_string(i) + " n=" + std::to_string(c));
    }
  }
}

// Runs the whole [0, N) and checks it against the reference, then checks that
// splitting columns into [0, a), [a, b), [b, N) (run out of order) and rows
// into two calls gives the same bits.
void run(Shape s, Variant v, Rng& rng, Mismatches& mm, Mismatches& bits) {
  Problem p(s, v, rng);
  const PackedLinear pw = p.packed();
  const Epilogue e = p.epilogue();
  gemm(s.m, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, 0, s.n);
  const std::size_t overrun = p.y.changed_outside([&](std::size_t i) { return p.in_range(i, 0, s.n); });
  if (overrun) mm.check(float(overrun), 0, 0, describe(p) + ": elements written outside the output");
  check_against_reference(p, mm);
  const std::vector<float> full = p.y.copy();

  const int a = rng.below(s.n + 1), b = a + rng.below(s.n - a + 1);
  p.reset_y();
  gemm(s.m, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, b, s.n);
  gemm(s.m, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, 0, a);
  gemm(s.m, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, a, b);
  const int r = rng.below(s.m + 1);
  std::vector<float> split = p.y.copy();
  p.reset_y();
  gemm(r, p.x.data(), p.ldx, pw, e, p.y.data(), p.ldy, 0, s.n);
  gemm(s.m - r, p.x.data() + std::size_t(r) * p.ldx, p.ldx, pw,
       [&] {
         Epilogue er = e;
         if (er.gate) er.gate += std::size_t(r) * er.ldg;
         if (er.row_bias) er.row_bias += r;
         return er;
       }(),
       p.y.data() + std::size_t(r) * p.ldy, p.ldy, 0, s.n);
  const std::vector<float> rows = p.y.copy();
  std::size_t diff = 0;
  for (std::size_t i = 0; i < full.size(); ++i) {
    diff += bits_of(full[i]) != bits_of(split[i]);
    diff += bits_of(full[i]) != bits_of(rows[i]);
  }
  const std::string where = describe(p) + " columns [0," + std::to_string(a) + ")[" + std::to_string(a) + "," +
                            std::to_string(b) + ")[" + std::to_string(b) + ",N) rows [0," + std::to_string(r) + ")";
  bits.check(float(diff), 0, 0, where + ": values differing from the one-call result");
}

Variant variant_number(int i, Rng& rng) {
  Variant v;
  v.act = kActs[i % 4];
  v.bias = (i / 4) % 2;
  v.mode = kModes[(i / 8) % 4];
  constexpr int kPads[] = {0, 1, 5, 16, 0, 3};
  v.ldx_pad = kPads[rng.below(6)];
  v.ldy_pad = kPads[rng.below(6)];
  v.ldg_pad = kPads[rng.below(6)];
  v.row_bias = rng.below(2) == 1;
  return v;
}

}  // namespace

TEST_CASE("pack_linear: W[N][K] -> W^T in 16-column panels [packed_ld(N)/16][K][16], zero padded, nothing written past the end") {
  Rng rng(1);
  for (Shape s : {Shape{0, 1, 1}, {0, 3, 5}, {0, 16, 16}, {0, 17, 33}, {0, 64, 47}, {0, 9, 192}, {0, 40, 35}}) {
    std::vector<float> w(std::size_t(s.n) * s.k);
    rng.fill(w, w.size(), -1, 1);
    const int ldw = packed_ld(s.n);
    CHECK(ldw % kPackAlign == 0);
    CHECK(ldw >= s.n);
    CHECK(ldw < s.n + kPackAlign);
    Out out(packed_size(s.n, s.k));
    out.snapshot();
    pack_linear(w.data(), s.n, s.k, out.data());
    CHECK(out.changed_outside([&](std::size_t i) { return i < packed_size(s.n, s.k); }) == 0);
    std::size_t bad = 0;
    for (int k = 0; k < s.k; ++k) {
      for (int c = 0; c < ldw; ++c) {
        const float want = c < s.n ? w[std::size_t(c) * s.k + k] : 0.0f;
        const std::size_t at = std::size_t(c / kPackAlign) * kPackAlign * s.k + std::size_t(k) * kPackAlign + c % kPackAlign;
        bad += bits_of(out[at]) != bits_of(want);
      }
    }
    CHECK_MESSAGE(bad == 0, "K=", s.k, " N=", s.n);
  }
}

TEST_CASE("gemm: ragged shapes, all epilogues, strides, column and row splits") {
  // Below, at and above every vector width (4, 8, 16) and register tile
  // (rows 4/6/12, columns 8/16/32/64), primes, and the model's sizes.
  const int ms[] = {1, 2, 3, 4, 5, 6, 7, 8, 11, 12, 13, 15, 16, 17, 24, 25, 31, 33, 65};
  const int ns[] = {1, 2, 3, 4, 5, 7, 8, 9, 10, 15, 16, 17, 20, 21, 31, 32, 33, 47, 48, 63, 64, 65, 80, 127, 129};
  const int ks[] = {1, 2, 3, 4, 7, 8, 9, 16, 17, 20, 31, 64, 65, 128, 192, 257};
  for_each_isa([&](Isa) {
    Rng rng(42);
    Mismatches mm, bits;
    int i = 0;
    for (int m : ms) {
      for (int n : ns) {
        const int k = ks[(i * 7 + m) % 16];
        run({m, k, n}, variant_number(i, rng), rng, mm, bits);
        ++i;
      }
    }
    DFP_CHECK_MISMATCHES(mm);
    DFP_CHECK_MISMATCHES(bits);
  });
}

TEST_CASE("gemm: every epilogue on tile-straddling shapes") {
  for_each_isa([&](Isa) {
    Rng rng(7);
    Mismatches mm, bits;
    for (Shape s : {Shape{13, 33, 37}, Shape{12, 192, 65}, Shape{5, 1, 17}}) {
      for (int i = 0; i < 32; ++i) run(s, variant_number(i, rng), rng, mm, bits);
    }
    DFP_CHECK_MISMATCHES(mm);
    DFP_CHECK_MISMATCHES(bits);
  });
}

TEST_CASE("gemm: model shapes (decoder M=6..12 x 192 x 768, encoder 2048 x 128 x 128, wide K, token MLPs with a row bias)") {
  for_each_isa([&](Isa) {
    Rng rng(3);
    Mismatches mm, bits;
    Variant v;
    v.bias = true;
    run({12, 192, 768}, v, rng, mm, bits);
    v.act = Act::gelu_tanh;
    run({6, 192, 256}, v, rng, mm, bits);
    v.act = Act::silu;
    v.mode = Mode::gated;
    run({9, 768, 192}, v, rng, mm, bits);
    v = Variant{};
    run({2048, 128, 128}, v, rng, mm, bits);
    v.act = Act::gelu_erf;
    v.mode = Mode::accumulate;
    run({257, 1152, 21}, v, rng, mm, bits);
    // Token MLPs as W . Z: activations as the right operand, a bias per row.
    v = Variant{};
    v.row_bias = true;
    v.act = Act::gelu_erf;
    v.ldw_pad = 0;
    run({64, 21, 128}, v, rng, mm, bits);
    v.act = Act::none;
    v.mode = Mode::accumulate;
    run({32, 64, 64}, v, rng, mm, bits);
    DFP_CHECK_MISMATCHES(mm);
    DFP_CHECK_MISMATCHES(bits);
  });
}

TEST_CASE("gemm: empty calls write nothing") {
  for_each_isa([&](Isa) {
    Rng rng(5);
    Problem p({4, 8, 40}, Variant{}, rng);
    gemm(p.s.m, p.x.data(), p.ldx, p.packed(), p.epilogue(), p.y.data(), p.ldy, 17, 17);
    gemm(0, p.x.data(), p.ldx, p.packed(), p.epilogue(), p.y.data(), p.ldy, 0, 40);
    CHECK(p.y.changed_outside([](std::size_t) { return false; }) == 0);
  });
}

}  // namespace dfp::kernels::test

namespace dfp::kernels::test {

TEST_CASE("gemm: a right operand not padded to packed_ld (ldw = N, N + 3) is read only within N columns") {
  for_each_isa([&](Isa) {
    Rng rng(9);
    Mismatches mm, bits;
    int i = 0;
    for (Shape s : {Shape{3, 5, 1}, {7, 9, 20}, {12, 16, 33}, {13, 7, 47}, {2, 31, 64}, {5, 64, 65}, {33, 20, 17}}) {
      for (int pad : {0, 3}) {
        Variant v = variant_number(i++, rng);
        v.ldw_pad = pad;
        run(s, v, rng, mm, bits);
      }
    }
    DFP_CHECK_MISMATCHES(mm);
    DFP_CHECK_MISMATCHES(bits);
  });
}

}  // namespace dfp::kernels::test

namespace dfp::kernels::test {

// linear() with a LayerNorm'd A side whose table rows are gamma and beta
// (RowNorm::table_affine: LN(x) * gamma + beta, no "1 +"): bit for bit
// layernorm() with that gamma and beta, then gemm(); and within the GEMM's
// bound of the fp64 reference of the same LayerNorm and product.
TEST_CASE("linear: an A side LayerNorm'd with a table row's gamma and beta (table_affine) vs layernorm + gemm and the fp64 reference") {
  for_each_isa([&](Isa) {
    Rng rng(23);
    Mismatches mm;
    std::size_t diff = 0;
    for (Shape s : {Shape{1, 48, 144}, {9, 80, 240}, {21, 48, 32}, {13, 17, 20}, {40, 192, 48}}) {
      const int m = s.m, K = s.k, N = s.n, ld = 2 * K + 5;
      std::vector<float> x(std::size_t(m) * K), w(std::size_t(N) * K), bias(static_cast<std::size_t>(N)), table(std::size_t(3) * ld);
      rng.fill(x, x.size(), -2, 2);
      rng.fill(w, w.size(), -0.3f, 0.3f);
      rng.fill(bias, bias.size(), -1, 1);
      rng.fill(table, table.size(), -1.5f, 1.5f);
      std::vector<float> wt(packed_size(N, K));
      pack_linear(w.data(), N, K, wt.data());
      std::vector<int> rowt(static_cast<std::size_t>(m));
      for (int r = 0; r < m; ++r) rowt[std::size_t(r)] = (r / 3) % 3;  // runs of rows sharing a table row
      RowNorm norm;
      norm.table = table.data(), norm.table_ld = ld, norm.shift = 3, norm.rowt = rowt.data(), norm.table_affine = true;
      LinearArgs a;
      a.m = m, a.x = x.data(), a.ldx = K, a.norm = &norm, a.w = panels(wt.data(), bias.data(), K, N);
      a.e.act = Act::gelu_erf;
      std::vector<float> got(std::size_t(m) * N), want(std::size_t(m) * N), an(std::size_t(m) * K), ref_an(std::size_t(m) * K);
      a.y = got.data(), a.ldy = N, a.n0 = 0, a.n1 = N;
      linear(a);
      for (int r = 0; r < m; ++r) {
        const float* row = table.data() + std::size_t(rowt[std::size_t(r)]) * ld + 3;
        layernorm(1, K, x.data() + std::size_t(r) * K, K, row, row + K, 1e-5f, nullptr, nullptr, 0,
                  an.data() + std::size_t(r) * K, K);
        ref::layernorm(1, K, x.data() + std::size_t(r) * K, K, row, row + K, 1e-5f, nullptr, nullptr, 0,
                       ref_an.data() + std::size_t(r) * K, K);
      }
      std::vector<float> composed(std::size_t(m) * N);
      gemm(m, an.data(), K, a.w, a.e, composed.data(), N, 0, N);
      for (std::size_t i = 0; i < got.size(); ++i) diff += bits_of(got[i]) != bits_of(composed[i]);
      ref::linear(m, ref_an.data(), K, w.data(), N, K, bias.data(), a.e, want.data(), N);
      for (int r = 0; r < m; ++r)
        for (int c = 0; c < N; ++c) {
          // The normalised row has values of order |gamma| / std + |beta|; the
          // sum of K products errs by about K roundings of its magnitude.
          double mag = 1.0;
          for (int k = 0; k < K; ++k) mag += std::fabs(double(ref_an[std::size_t(r) * K + k]) * w[std::size_t(c) * K + k]);
          const std::size_t i = std::size_t(r) * N + c;
          mm.check(got[i], want[i], 1.13 * (K + 8) * kEps * mag + 1e-6, "M=" + std::to_string(m) + " K=" + std::to_string(K));
        }
    }
    CHECK(diff == 0);
    DFP_CHECK_MISMATCHES(mm);
  });
}

}  // namespace dfp::kernels::test
