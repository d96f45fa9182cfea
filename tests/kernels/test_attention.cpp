// attention and attention_kt on every ISA path against ref::attention.
#include <algorithm>

#include "kernel_test_util.h"

namespace dfp::kernels::test {
namespace {

enum class Mask { none, random, all };

struct AttnCase {
  int lq, lk, heads, dh;
  Mask mask;
  int h0, h1;
  int pad;  // ldq/ldk/ldv/ldo - heads * dh (each a little different)
  bool transposed = false;  // attention_kt: the keys as K^T [heads * dh][packed_ld(lk)]
};

std::string describe(const AttnCase& c) {
  std::ostringstream s;
  s << "attention Lq=" << c.lq << " Lk=" << c.lk << " heads=" << c.heads << " dh=" << c.dh
    << " mask=" << (c.mask == Mask::none ? "none" : c.mask == Mask::random ? "random" : "all") << " heads ["
    << c.h0 << "," << c.h1 << ") pad=" << c.pad << (c.transposed ? " (attention_kt)" : "");
  return s.str();
}

struct AttnProblem {
  AttnCase c;
  int ldq, ldk, ldv, ldo, ldkt;
  Guarded<float> q, k, v, kt;
  Guarded<std::uint8_t> mask;
  Out o, scratch;
  float scale;

  AttnProblem(const AttnCase& c_, Rng& rng)
      : c(c_), ldq(c.heads * c.dh + c.pad), ldk(c.heads * c.dh + 2 * c.pad), ldv(c.heads * c.dh + 3 * c.pad),
        ldo(c.heads * c.dh + c.pad + 1), ldkt(packed_ld(c.lk)), q(std::size_t(c.lq - 1) * ldq + c.heads * c.dh),
        k(std::size_t(c.lk - 1) * ldk + c.heads * c.dh), v(std::size_t(c.lk - 1) * ldv + c.heads * c.dh),
        kt(std::size_t(c.heads) * c.dh * ldkt), mask(static_cast<std::size_t>(c.lk)),
        o(std::size_t(c.lq - 1) * ldo + c.heads * c.dh), scratch(scratch_size(c)),
        scale(float(1.0 / std::sqrt(double(c.dh)))) {
    const int w = c.heads * c.dh;
    auto fill = [&](Guarded<float>& b, int ld, float amp) {
      for (std::size_t i = 0; i < b.size(); ++i) b[i] = int(i % ld) < w ? rng.uniform(-amp, amp) : sentinel();
    };
    fill(q, ldq, 2.0f);
    fill(k, ldk, 2.0f);
    fill(v, ldv, 1.0f);
    for (int j = 0; j < c.lk; ++j) {
      mask[j] = c.mask == Mask::all ? 1 : c.mask == Mask::random ? std::uint8_t(rng.below(3) == 0) : 0;
    }
    // K^T with zero padding columns, as attention_kt asks.
    for (int r = 0; r < w; ++r)
      for (int j = 0; j < ldkt; ++j) kt[std::size_t(r) * ldkt + j] = j < c.lk ? k[std::size_t(j) * ldk + r] : 0.0f;
    o.snapshot();
    scratch.snapshot();
  }
  static std::size_t scratch_size(const AttnCase& c) {
    return c.transposed ? std::size_t(c.lq) * packed_ld(c.lk) : std::size_t(c.lk);
  }
  const std::uint8_t* key_mask() const { return c.mask == Mask::none ? nullptr : mask.data(); }
  void call(int h0, int h1) {
    if (c.transposed) {
      attention_kt(c.lq, c.lk, c.dh, scale, q.data(), ldq, kt.data(), ldkt, v.data(), ldv, o.data(), ldo, h0, h1,
                   scratch.data());
      return;
    }
    attention(c.lq, c.lk, c.heads, c.dh, scale, q.data(), ldq, k.data(), ldk, v.data(), ldv, key_mask(), o.data(),
              ldo, h0, h1, scratch.data());
  }
  bool written(std::size_t i) const {
    const int col = int(i % std::size_t(ldo));
    return col >= c.h0 * c.dh && col < c.h1 * c.dh;
  }
};

void run(const AttnCase& c, Rng& rng, Mismatches& mm, Mismatches& bits) {
  const std::string where = describe(c);
  AttnProblem p(c, rng);
  std::vector<float> want(p.o.size(), 0.0f);
  ref::attention(c.lq, c.lk, c.heads, c.dh, p.scale, p.q.data(), p.ldq, p.k.data(), p.ldk, p.v.data(), p.ldv,
                 p.key_mask(), want.data(), p.ldo, c.h0, c.h1, nullptr);
  p.call(c.h0, c.h1);
  if (const std::size_t bad = p.o.changed_outside([&](std::size_t i) { return p.written(i); })) {
    mm.check(float(bad), 0, 0, where + ": output elements written outside heads [h0, h1)");
  }
  if (const std::size_t bad = p.scratch.changed_outside([&](std::size_t i) { return i < p.scratch_size(c); })) {
    mm.check(float(bad), 0, 0, where + ": scratch written past its size");
  }
  // Tolerance (reason): a score s_j = scale * q.k errs by sigma_j =
  // (dh + 2) eps * scale * sum_d |q_d k_jd|; that and the float subtraction
  // (eps |s_j - max|), the exp (a few ulp), the sum over lk keys and the
  // reciprocal make each weight p_j wrong by a relative
  // rho = 2 max sigma + (2 max|s - max| + lk + 10) eps; then
  // O_d = sum_j p_j v_jd adds lk + 2 roundings of sum_j p_j |v_jd|.
  std::vector<double> s(static_cast<std::size_t>(c.lk)), sig(static_cast<std::size_t>(c.lk));
  for (int h = c.h0; h < c.h1; ++h) {
    for (int i = 0; i < c.lq; ++i) {
      double mx = -INFINITY, sigma = 0;
      for (int j = 0; j < c.lk; ++j) {
        double dot = 0, mag = 0;
        for (int d = 0; d < c.dh; ++d) {
          const double t = double(p.q[std::size_t(i) * p.ldq + h * c.dh + d]) *
                           double(p.k[std::size_t(j) * p.ldk + h * c.dh + d]);
          dot += t;
          mag += std::fabs(t);
        }
        s[j] = p.scale * dot;
        if (p.key_mask() && p.mask[j]) continue;
        mx = std::max(mx, s[j]);
        sigma = std::max(sigma, (c.dh + 2) * kEps * p.scale * mag);
      }
      double sum = 0, spread = 0;
      for (int j = 0; j < c.lk; ++j) {
        if (p.key_mask() && p.mask[j]) continue;
        spread = std::max(spread, mx - s[j]);
        sum += std::exp(s[j] - mx);
      }
      const double rho = 2 * sigma + (2 * spread + c.lk + 10) * kEps;
      for (int d = 0; d < c.dh; ++d) {
        double pv = 0;
        for (int j = 0; j < c.lk; ++j) {
          if (p.key_mask() && p.mask[j]) continue;
          pv += std::exp(s[j] - mx) / sum * std::fabs(double(p.v[std::size_t(j) * p.ldv + h * c.dh + d]));
        }
        const std::size_t at = std::size_t(i) * p.ldo + h * c.dh + d;
        mm.check(p.o[at], want[at], (rho + (c.lk + 2) * kEps) * pv + 1e-30,
                 where + " at i=" + std::to_string(i) + " h=" + std::to_string(h) + " d=" + std::to_string(d));
      }
    }
  }
  // Heads are independent: two calls over [h0, hm) and [hm, h1) give the same bits.
  const std::vector<float> one = p.o.copy();
  const int hm = c.h0 + (c.h1 - c.h0) / 2;
  p.call(hm, c.h1);
  p.call(c.h0, hm);
  const std::vector<float> two = p.o.copy();
  std::size_t diff = 0;
  for (std::size_t i = 0; i < one.size(); ++i) diff += bits_of(one[i]) != bits_of(two[i]);
  bits.check(float(diff), 0, 0, where + ": head split changed bits");
}

// Every (lk, dh) pair, cycling through query counts, head counts and
// ranges, masks (attention() only) and stride pads.
template <int NQ, int NK, int ND>
void sweep(const int (&lqs)[NQ], const int (&lks)[NK], const int (&dhs)[ND], bool transposed, Rng& rng,
           Mismatches& mm, Mismatches& bits) {
  int i = 0;
  for (int lk : lks) {
    for (int dh : dhs) {
      const int heads = 1 + i % 3;
      const int h0 = (i % 4 == 1) ? heads - 1 : 0;
      const int h1 = (i % 4 == 2 && heads > 1) ? heads - 1 : heads;
      const Mask mask = transposed || i % 3 == 0 ? Mask::none : Mask::random;
      AttnCase c{lqs[i % NQ], lk, heads, dh, mask, h0, h1, (i % 5) * 2};
      c.transposed = transposed;
      run(c, rng, mm, bits);
      ++i;
    }
  }
}

}  // namespace

TEST_CASE("attention: shapes, masks, head ranges, strides") {
  const int lqs[] = {1, 2, 5, 16};
  const int lks[] = {1, 2, 3, 7, 16, 17, 33};
  const int dhs[] = {1, 3, 4, 8, 15, 16, 17, 32, 33, 48, 64, 65};
  for_each_isa([&](Isa) {
    Rng rng(23);
    Mismatches mm, bits;
    sweep(lqs, lks, dhs, false, rng, mm, bits);
    run({32, 32, 6, 32, Mask::random, 0, 6, 0}, rng, mm, bits);   // model: D = 192, 6 heads
    run({12, 40, 4, 48, Mask::none, 1, 3, 3}, rng, mm, bits);
    DFP_CHECK_MISMATCHES(mm);
    DFP_CHECK_MISMATCHES(bits);
  });
}

TEST_CASE("attention_kt: shapes, head ranges, strides, the decoder's cross-attention") {
  const int lqs[] = {1, 2, 5, 6, 12, 13};
  const int lks[] = {1, 2, 3, 7, 16, 17, 33, 107};
  const int dhs[] = {1, 3, 8, 15, 16, 17, 32, 33, 48};
  for_each_isa([&](Isa) {
    Rng rng(31);
    Mismatches mm, bits;
    sweep(lqs, lks, dhs, true, rng, mm, bits);
    for (int lq : {6, 12}) {  // the model: D = 192, 6 heads, 107 context tokens
      AttnCase c{lq, 107, 6, 32, Mask::none, 0, 6, 0};
      c.transposed = true;
      run(c, rng, mm, bits);
    }
    DFP_CHECK_MISMATCHES(mm);
    DFP_CHECK_MISMATCHES(bits);
  });
}

TEST_CASE("attention: every key masked gives O = 0 (and no NaN)") {
  for_each_isa([&](Isa) {
    Rng rng(29);
    Mismatches mm, bits;
    for (int dh : {1, 16, 33}) run({3, 9, 2, dh, Mask::all, 0, 2, 1}, rng, mm, bits);
    DFP_CHECK_MISMATCHES(mm);
    DFP_CHECK_MISMATCHES(bits);
  });
}

}  // namespace dfp::kernels::test
