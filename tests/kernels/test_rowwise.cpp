// layernorm, activate, exp, softmax on every ISA path against the references.
#include <algorithm>

#include "kernel_test_util.h"

namespace dfp::kernels::test {
namespace {

// Row lengths below, at and above the vector widths 4/8/16 and their
// multiples, primes, and the model's widths.
const int kLens[] = {1, 2, 3, 4, 5, 7, 8, 9, 15, 16, 17, 31, 32, 33, 63, 64, 65, 127, 128, 129, 192, 257, 768, 1152};

struct LnCase {
  int m, n;
  bool affine;       // gamma and beta given
  int modulate;      // 0 none, 1 shift/scale per row (ldm = n + 3), 2 one row broadcast (ldm = 0)
  bool in_place;     // y == x, ldy == ldx
  int pad;           // ldx - n (and ldy - n)
  float offset;      // mean of x, to exercise cancellation in x - mean
};

void run_layernorm(const LnCase& c, Rng& rng, Mismatches& mm) {
  std::ostringstream w;
  w << "layernorm M=" << c.m << " N=" << c.n << " affine=" << c.affine << " modulate=" << c.modulate
    << " in_place=" << c.in_place << " pad=" << c.pad << " offset=" << c.offset;
  const std::string where = w.str();
  const int ld = c.n + c.pad;
  const std::size_t size = std::size_t(c.m - 1) * ld + c.n;
  const int ldm = c.modulate == 1 ? c.n + 3 : 0;
  const std::size_t msize = c.modulate == 1 ? std::size_t(c.m - 1) * ldm + c.n : std::size_t(c.n);
  Guarded<float> xin(size), gamma(static_cast<std::size_t>(c.n)), beta(static_cast<std::size_t>(c.n)), shift(msize), scale(msize);
  for (std::size_t i = 0; i < size; ++i) xin[i] = int(i % ld) < c.n ? c.offset + rng.uniform(-1, 1) : sentinel();
  rng.fill(gamma, gamma.size(), 0.5f, 1.5f);
  rng.fill(beta, beta.size(), -0.5f, 0.5f);
  rng.fill(shift, msize, -1, 1);
  rng.fill(scale, msize, -0.5f, 0.5f);
  const float* g = c.affine ? gamma.data() : nullptr;
  const float* b = c.affine ? beta.data() : nullptr;
  const float* sh = c.modulate ? shift.data() : nullptr;
  const float* sc = c.modulate ? scale.data() : nullptr;
  const float eps = 1e-5f;

  std::vector<float> want(size);
  ref::layernorm(c.m, c.n, xin.data(), ld, g, b, eps, sh, sc, ldm, want.data(), ld);

  Out y(size);
  for (std::size_t i = 0; i < size; ++i) y[i] = c.in_place ? xin[i] : sentinel();
  y.snapshot();
  const float* x = c.in_place ? y.data() : xin.data();
  layernorm(c.m, c.n, x, ld, g, b, eps, sh, sc, ldm, y.data(), ld);
  if (const std::size_t bad = y.changed_outside([&](std::size_t i) { return int(i % ld) < c.n; })) {
    mm.check(float(bad), 0, 0, where + ": elements written outside the rows");
  }
  // Tolerance (reason): float sums of n terms err by n * eps * sum|x|, so the
  // mean by (n + 1) eps mean|x| and the variance by about (n + 3) eps relative
  // (the mean error enters it only squared); rstd halves that, the normalise
  // step then errs by |xhat| (n/2 + 8) eps + rstd (n + 2) eps mean|x|; the
  // affine and modulation steps add a rounding each.
  for (int r = 0; r < c.m; ++r) {
    double mean = 0, abs_mean = 0, var = 0;
    for (int j = 0; j < c.n; ++j) {
      mean += xin[std::size_t(r) * ld + j];
      abs_mean += std::fabs(xin[std::size_t(r) * ld + j]);
    }
    mean /= c.n;
    abs_mean /= c.n;
    for (int j = 0; j < c.n; ++j) var += std::pow(xin[std::size_t(r) * ld + j] - mean, 2);
    const double rstd = 1 / std::sqrt(var / c.n + eps);
    for (int j = 0; j < c.n; ++j) {
      const double xhat = (xin[std::size_t(r) * ld + j] - mean) * rstd;
      const double gj = g ? g[j] : 1.0, bj = b ? b[j] : 0.0;
      const double scj = sc ? 1.0 + sc[std::size_t(r) * ldm + j] : 1.0;
      const double shj = sh ? sh[std::size_t(r) * ldm + j] : 0.0;
      const double e_hat = std::fabs(xhat) * (c.n / 2.0 + 8) * kEps + rstd * (c.n + 2) * kEps * abs_mean;
      const double y1 = std::fabs(xhat * gj) + std::fabs(bj);
      const double tol = (std::fabs(gj) * e_hat + 2 * kEps * y1) * std::fabs(scj) + 2 * kEps * (y1 * std::fabs(scj) + std::fabs(shj));
      const std::size_t at = std::size_t(r) * ld + j;
      mm.check(y[at], want[at], tol, where + " at m=" + std::to_string(r) + " n=" + std::to_string(j));
    }
  }
}

}  // namespace

TEST_CASE("layernorm: row lengths, affine, adaLN modulation, strides, in place") {
  for_each_isa([&](Isa) {
    Rng rng(11);
    Mismatches mm;
    int i = 0;
    for (int n : kLens) {
      for (int m : {1, 3, 6}) {  // 6: a group of 4 rows (kernels/f32-layernorm.h) and a tail
        LnCase c{m, n, bool(i % 2), i % 3, (i / 3) % 2 == 1, (i % 4) * 3, (i % 5 == 0) ? 4.0f : 0.0f};
        run_layernorm(c, rng, mm);
        ++i;
      }
    }
    run_layernorm({7, 192, true, 1, false, 0, 0.0f}, rng, mm);
    run_layernorm({5, 1152, true, 2, true, 5, 1.0f}, rng, mm);
    run_layernorm({4, 16, false, 0, false, 0, 0.0f}, rng, mm);
    DFP_CHECK_MISMATCHES(mm);
  });
}

TEST_CASE("layernorm: rows normalised together give the bits of rows normalised one by one") {
  for_each_isa([&](Isa) {
    Rng rng(12);
    std::size_t diff = 0;
    for (int n : kLens) {
      const int m = 9;
      std::vector<float> x(std::size_t(m) * n), g(static_cast<std::size_t>(n)), b(static_cast<std::size_t>(n)), sh(std::size_t(m) * n),
          sc(std::size_t(m) * n), all(std::size_t(m) * n), one(std::size_t(m) * n);
      rng.fill(x, x.size(), -3, 3);
      rng.fill(g, g.size(), -1, 1);
      rng.fill(b, b.size(), -1, 1);
      rng.fill(sh, sh.size(), -1, 1);
      rng.fill(sc, sc.size(), -1, 1);
      layernorm(m, n, x.data(), n, g.data(), b.data(), 1e-5f, sh.data(), sc.data(), n, all.data(), n);
      for (int r = 0; r < m; ++r) {
        const std::size_t at = std::size_t(r) * n;
        layernorm(1, n, x.data() + at, n, g.data(), b.data(), 1e-5f, sh.data() + at, sc.data() + at, n,
                  one.data() + at, n);
      }
      for (std::size_t i = 0; i < all.size(); ++i) diff += bits_of(all[i]) != bits_of(one[i]);
    }
    CHECK(diff == 0);
  });
}

TEST_CASE("layernorm: a constant row gives beta, not NaN") {
  for_each_isa([&](Isa) {
    Guarded<float> x(33), beta(33);
    for (int i = 0; i < 33; ++i) {
      x[i] = 2.5f;
      beta[i] = float(i);
    }
    Out y(33);
    y.snapshot();
    layernorm(1, 33, x.data(), 33, nullptr, beta.data(), 1e-5f, nullptr, nullptr, 0, y.data(), 33);
    Mismatches mm;
    for (int i = 0; i < 33; ++i) mm.check(y[i], double(i), 0.0, "y[" + std::to_string(i) + "]");
    DFP_CHECK_MISMATCHES(mm);
    CHECK(y.changed_outside([](std::size_t i) { return i < 33; }) == 0);
  });
}

namespace {

// Arguments covering the activations' regimes: the bulk, the saturated
// tails, exact and signed zeros, tiny values.
std::vector<float> act_inputs(Rng& rng, int n) {
  std::vector<float> v(static_cast<std::size_t>(n));
  const float special[] = {0.0f, -0.0f, 1e-30f, -1e-30f, 1.0f, -1.0f, 3.0f, -3.0f, 10.0f, -10.0f,
                           20.0f, -20.0f, 40.0f, -40.0f, 87.0f, -87.0f, 89.0f, -89.0f, 100.0f, -100.0f};
  for (int i = 0; i < n; ++i) {
    v[i] = (i % 7 == 3) ? special[rng.below(20)] : rng.uniform(-8, 8);
  }
  return v;
}

}  // namespace

TEST_CASE("activate: every activation, every length, against ref::activate") {
  for_each_isa([&](Isa) {
    Rng rng(13);
    Mismatches mm;
    for (Act act : kActs) {
      for (int n : kLens) {
        const std::vector<float> in = act_inputs(rng, n);
        std::vector<float> want = in;
        ref::activate(act, n, want.data());
        Out y(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) y[i] = in[i];
        y.snapshot();
        activate(act, n, y.data());
        const std::string where = std::string("activate ") + act_name(act) + " n=" + std::to_string(n);
        if (const std::size_t bad = y.changed_outside([&](std::size_t i) { return i < std::size_t(n); })) {
          mm.check(float(bad), 0, 0, where + ": elements written past the end");
        }
        // Tolerance: act_tol (the transcendental's few-ulp error plus the
        // formula's roundings, absolute eps * |x| where 1 + erf/tanh cancels).
        for (int i = 0; i < n; ++i) {
          mm.check(y[i], want[i], act_tol(act, in[i], want[i]), where + " x=" + std::to_string(in[i]));
        }
      }
    }
    DFP_CHECK_MISMATCHES(mm);
  });
}

TEST_CASE("exp: bulk range, limits and infinities, against ref::exp") {
  for_each_isa([&](Isa) {
    Rng rng(17);
    Mismatches mm;
    for (int n : kLens) {
      std::vector<float> in(static_cast<std::size_t>(n));
      const float special[] = {0.0f, -0.0f, 1.0f, -1.0f, 1e-8f, -1e-8f, 88.0f, 88.7f, 89.0f, -87.0f, -87.3f,
                               -88.0f, -104.0f, -1000.0f, 1000.0f, HUGE_VALF, -HUGE_VALF};
      for (int i = 0; i < n; ++i) in[i] = (i % 5 == 2) ? special[rng.below(17)] : rng.uniform(-87, 88);
      Guarded<float> x(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) x[i] = in[i];
      std::vector<float> want(static_cast<std::size_t>(n));
      ref::exp(n, x.data(), want.data());
      Out y(static_cast<std::size_t>(n));
      y.snapshot();
      exp(n, x.data(), y.data());
      const std::string where = "exp n=" + std::to_string(n);
      if (const std::size_t bad = y.changed_outside([&](std::size_t i) { return i < std::size_t(n); })) {
        mm.check(float(bad), 0, 0, where + ": elements written past the end");
      }
      // Tolerance: xsimd's expf (Cephes: reduction by ln 2 in two parts,
      // degree-5 polynomial) is documented at about 1 ulp and glibc's expf
      // below 1 ulp; 4 eps relative leaves room for either. Results below
      // FLT_MIN may be flushed to 0 (xsimd returns 0 under -87.3), hence the
      // absolute 2^-126.
      for (int i = 0; i < n; ++i) {
        mm.check(y[i], want[i], 4 * kEps * std::fabs(want[i]) + 0x1p-126, where + " x=" + std::to_string(in[i]));
      }
    }
    DFP_CHECK_MISMATCHES(mm);
  });
}

TEST_CASE("softmax: lengths, spreads, -inf entries, constant rows, against ref::softmax") {
  for_each_isa([&](Isa) {
    Rng rng(19);
    Mismatches mm;
    int c = 0;
    for (int n : kLens) {
      for (float spread : {1.0f, 20.0f}) {
        std::vector<float> in(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) in[i] = rng.uniform(-spread, spread) + 5.0f;
        if (n > 2 && c % 3 == 0) in[std::size_t(rng.below(n))] = -HUGE_VALF;  // a masked logit
        if (c % 7 == 0) std::fill(in.begin(), in.end(), 1.5f);
        ++c;
        std::vector<float> want = in;
        ref::softmax(n, want.data());
        Out y(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) y[i] = in[i];
        y.snapshot();
        softmax(n, y.data());
        const std::string where = "softmax n=" + std::to_string(n) + " spread=" + std::to_string(spread);
        if (const std::size_t bad = y.changed_outside([&](std::size_t i) { return i < std::size_t(n); })) {
          mm.check(float(bad), 0, 0, where + ": elements written past the end");
        }
        // Tolerance: each e_i = exp(fl(x_i - max)) errs by eps |x_i - max|
        // (the subtraction) plus the exp's few ulp; the float sum adds n eps;
        // the reciprocal and product a rounding each.
        double spread_max = 0;
        const double mx = *std::max_element(in.begin(), in.end());
        for (float v : in) {
          if (!std::isinf(v)) spread_max = std::max(spread_max, mx - v);
        }
        for (int i = 0; i < n; ++i) {
          const double tol = (2 * spread_max + n + 12) * kEps * std::fabs(want[i]) + 1e-37;
          mm.check(y[i], want[i], tol, where + " i=" + std::to_string(i));
        }
      }
    }
    DFP_CHECK_MISMATCHES(mm);
  });
}

}  // namespace dfp::kernels::test
