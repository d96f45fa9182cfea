// The sampler's parts that the golden cases do not pin down: the default
// noise generator's distribution (a plan without a tape draws from it) and
// the stitching of overlapping future chunks (the golden cases have stride =
// chunk length, so no overlap), against MODEL.md section 5 read independently.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "model/config.h"
#include "runtime/core/schedule.h"

using namespace dfp;

namespace {

std::vector<float> draw(std::uint64_t seed, std::uint64_t stream, std::size_t n) {
  std::vector<float> v(n);
  gaussian(seed, stream, n, v.data());
  return v;
}

double mean(const std::vector<float>& v) {
  double s = 0;
  for (float x : v) s += x;
  return s / double(v.size());
}

double moment(const std::vector<float>& v, int k) {
  double s = 0;
  for (float x : v) s += std::pow(double(x), k);
  return s / double(v.size());
}

double correlation(const float* a, const float* b, std::size_t n) {
  double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
  for (std::size_t i = 0; i < n; ++i) {
    sa += a[i], sb += b[i], saa += double(a[i]) * a[i], sbb += double(b[i]) * b[i], sab += double(a[i]) * b[i];
  }
  const double dn = double(n);
  const double cov = sab / dn - sa / dn * sb / dn;
  return cov / std::sqrt((saa / dn - sa / dn * sa / dn) * (sbb / dn - sb / dn * sb / dn));
}

// Standard normal CDF.
double phi(double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }

}  // namespace

// Every bound is 5 standard errors of the statistic for n = 2^20 samples: a
// correct N(0, 1) generator fails one with probability ~6e-7 (the seeds are
// fixed, so the test is deterministic either way).
TEST_CASE("the default noise generator: N(0, 1) mean, variance, shape and tails") {
  const std::size_t n = std::size_t(1) << 20;
  const double se = 1.0 / std::sqrt(double(n));
  for (std::uint64_t seed : {0ull, 42ull, 0xFFFFFFFFFFFFFFFFull}) {
    CAPTURE(seed);
    const std::vector<float> v = draw(seed, 3, n);
    CHECK(std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); }));
    CHECK(std::fabs(mean(v)) < 5 * se);                                    // sd of the mean: 1/sqrt(n)
    CHECK(std::fabs(moment(v, 2) - 1.0) < 5 * std::sqrt(2.0) * se);        // sd of the variance: sqrt(2/n)
    CHECK(std::fabs(moment(v, 3)) < 5 * std::sqrt(15.0) * se);            // skewness 0, sd sqrt(15/n)
    CHECK(std::fabs(moment(v, 4) - 3.0) < 5 * std::sqrt(96.0) * se);      // kurtosis 3, sd sqrt(96/n)
    // The CDF at the centre and in both tails.
    for (double x : {-3.0, -1.96, -1.0, 0.0, 0.5, 1.0, 1.96, 3.0}) {
      CAPTURE(x);
      const double p = phi(x);
      const double f = double(std::count_if(v.begin(), v.end(), [x](float y) { return y < x; })) / double(n);
      CHECK(std::fabs(f - p) < 5 * std::sqrt(p * (1 - p)) * se);
    }
  }
}

TEST_CASE("the default noise generator: streams and seeds are independent, successive values too") {
  const std::size_t n = std::size_t(1) << 20;
  const double bound = 5.0 / std::sqrt(double(n));  // sd of a correlation of independent samples
  const std::vector<float> a = draw(7, 0, n), b = draw(7, 1, n), c = draw(8, 0, n), d = draw(7, 2, n);
  CHECK(std::fabs(correlation(a.data(), b.data(), n)) < bound);  // neighbouring streams of one seed
  CHECK(std::fabs(correlation(b.data(), d.data(), n)) < bound);
  CHECK(std::fabs(correlation(a.data(), c.data(), n)) < bound);  // neighbouring seeds, one stream
  CHECK(std::fabs(correlation(a.data(), a.data() + 1, n - 1)) < bound);  // lag 1 (a Box-Muller pair)
  CHECK(std::fabs(correlation(a.data(), a.data() + 2, n - 2)) < bound);  // lag 2 (successive pairs)
  // Squares too: independence is more than zero correlation (a pair sharing
  // its radius would correlate here).
  std::vector<float> a2(n), b2(n);
  for (std::size_t i = 0; i < n; ++i) a2[i] = a[i] * a[i], b2[i] = b[i] * b[i];
  CHECK(std::fabs(correlation(a2.data(), a2.data() + 1, n - 1)) < bound);
  CHECK(std::fabs(correlation(a2.data(), b2.data(), n)) < bound);
}

TEST_CASE("the default noise generator: a seed and stream give the same values, whatever n") {
  const std::vector<float> a = draw(11, 5, 1001), b = draw(11, 5, 1001), shorter = draw(11, 5, 7);
  CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
  CHECK(std::equal(shorter.begin(), shorter.end(), a.begin()));  // an odd n is a prefix
  CHECK(draw(11, 6, 1)[0] != a[0]);
  CHECK(draw(12, 5, 1)[0] != a[0]);
}

namespace {

// MODEL.md section 5, "Feathering", as written there: every future chunk j
// gets w_j(p) = 1, then on its first O points (when j > 0)
// w_j(p) = min(w_j(p), ramp(p)) and on its last O points (when j < N_F - 1)
// w_j(L-O+i) = min(w_j(L-O+i), ramp(O-1-i)), ramp(i) = i / (O - 1) for O >= 2,
// ramp(0) = 0.5 for O = 1; each point is sum_j w_j x_j / sum_j w_j over the
// chunks that cover it.
std::vector<double> spec_stitch(int L, int stride, int NF, int F, const std::vector<float>& chunks) {
  const int O = L - stride;
  auto ramp = [O](int i) { return O == 1 ? 0.5 : double(i) / double(O - 1); };
  std::vector<std::vector<double>> w(std::size_t(NF), std::vector<double>(std::size_t(L), 1.0));
  for (int j = 0; j < NF && O > 0; ++j) {
    if (j > 0)
      for (int p = 0; p < O; ++p) w[j][p] = std::min(w[j][p], ramp(p));
    if (j < NF - 1)
      for (int i = 0; i < O; ++i) w[j][L - O + i] = std::min(w[j][L - O + i], ramp(O - 1 - i));
  }
  std::vector<double> out(std::size_t(F) * 4, 0.0), wsum(std::size_t(F), 0.0);
  for (int j = 0; j < NF; ++j)
    for (int p = 0; p < L; ++p) {
      const int q = j * stride + p;
      if (q >= F) continue;
      for (int f = 0; f < 4; ++f) out[std::size_t(q) * 4 + f] += w[j][p] * chunks[(std::size_t(j) * L + p) * 4 + f];
      wsum[std::size_t(q)] += w[j][p];
    }
  for (int q = 0; q < F; ++q)
    for (int f = 0; f < 4; ++f) out[std::size_t(q) * 4 + f] /= wsum[std::size_t(q)];
  return out;
}

}  // namespace

TEST_CASE("stitching overlapping chunks follows MODEL.md's feathering formula") {
  struct Case {
    int L, stride, F;
  } cases[] = {
      {20, 10, 80},  // DFP with half-overlapping chunks: 7 of them
      {20, 19, 77},  // O = 1: ramp(0) = 0.5
      {4, 3, 10},    // O = 1, short chunks
      {4, 1, 10},    // O = 3: every point covered by up to 4 chunks
      {5, 2, 11},    // O = 3: three overlapping chunks
      {6, 2, 12},    // O = 4, even ramp
      {8, 8, 32},    // no overlap: a plain concatenation
  };
  for (const Case& k : cases) {
    CAPTURE(k.L);
    CAPTURE(k.stride);
    Config c;
    c.chunk_len = k.L, c.chunk_stride = k.stride, c.future_len = k.F, c.history_len = 0;
    REQUIRE((k.F - k.L) % k.stride == 0);
    const int NF = c.future_chunks();
    std::vector<float> chunks(std::size_t(NF) * k.L * 4);
    std::uint32_t st = 12345;
    for (float& x : chunks) {
      st = st * 1664525u + 1013904223u;
      x = float(st >> 8) / float(1 << 24) * 20.0f - 10.0f;
    }
    std::vector<float> got(std::size_t(k.F) * 4);
    stitch(c, chunks.data(), got.data());
    const std::vector<double> want = spec_stitch(k.L, k.stride, NF, k.F, chunks);
    double worst = 0;
    for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, std::fabs(double(got[i]) - want[i]));
    CHECK(worst < 1e-5);  // float output of a double computation: |x| <= 10, 2^-24 relative
  }
}

TEST_CASE("stitching: one overlap point by hand (L = 3, stride 2: the shared point is the mean)") {
  Config c;
  c.chunk_len = 3, c.chunk_stride = 2, c.future_len = 5, c.history_len = 0;
  REQUIRE(c.future_chunks() == 2);
  // Chunk 0 covers points 0..2, chunk 1 points 2..4; point 2 gets weight
  // ramp(0) = 0.5 from both.
  const std::vector<float> chunks = {1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3,  //
                                     5, 5, 5, 5, 6, 6, 6, 6, 7, 7, 7, 7};
  std::vector<float> got(20);
  stitch(c, chunks.data(), got.data());
  const std::vector<float> want = {1, 1, 1, 1, 2, 2, 2, 2, 4, 4, 4, 4, 6, 6, 6, 6, 7, 7, 7, 7};
  CHECK(got == want);
}
