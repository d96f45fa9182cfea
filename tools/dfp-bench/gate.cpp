#include "tools/dfp-bench/gate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include <dfp/error.h>
#include "tools/common/cli.h"

namespace dfp::bench {

using nlohmann::json;

// ---- parsing ---------------------------------------------------------------

Statistic parse_statistic(const std::string& s) {
  Statistic st;
  st.name = s;
  if (s == "misses") {
    st.misses = true;
    return st;
  }
  double q = -1;
  if (s.size() > 1 && s[0] == 'p') {
    try {
      q = cli::parse_number(s.substr(1), "statistic", 0, 100);
    } catch (const std::invalid_argument&) {
      q = -1;
    }
  }
  if (!(q > 0 && q < 100))
    throw std::invalid_argument("unknown statistic '" + s + "' (expected pQ with 0 < Q < 100, e.g. p50, p99.9, or misses)");
  st.q = q;
  return st;
}

double parse_threshold(const std::string& text, const std::string& flag) {
  if (text.empty() || text.back() != '%')
    throw std::invalid_argument(flag + " " + text + ": write the threshold as a percentage with its % sign (5% for five per cent; a bare number would be read as per cent or as a fraction, so it is refused)");
  // NaN, infinities and negatives are out of range: a usage error, never a gate turned off.
  return cli::parse_number(text.substr(0, text.size() - 1), flag + " (a percentage like 5%)", 0, 1000) / 100;
}

std::vector<GateItem> default_items(const std::string& phase, const GateDefaults& d) {
  std::vector<GateItem> v = {{phase, parse_statistic("p50"), d.threshold}};
  if (phase == "plan") {
    v.push_back({phase, parse_statistic("p90"), d.tail_threshold});
    v.push_back({phase, parse_statistic("p99"), d.tail_threshold});
    v.push_back({phase, parse_statistic("misses"), d.misses_threshold});
  }
  return v;
}

namespace {

// The default threshold of a statistic named without one.
double default_threshold(const Statistic& s, const GateDefaults& d) {
  if (s.misses) return d.misses_threshold;
  return s.q > 50 ? d.tail_threshold : d.threshold;
}

void add_item(std::vector<GateItem>& v, GateItem it) {
  for (auto& x : v)
    if (x.phase == it.phase && x.stat.name == it.stat.name) {
      x = std::move(it);
      return;
    }
  v.push_back(std::move(it));
}

}  // namespace

std::vector<GateItem> parse_gate(const std::string& text, const GateDefaults& d) {
  std::vector<GateItem> items;
  std::string phase;  // the phase a bare statistic belongs to
  std::size_t i = 0;
  while (i <= text.size()) {
    std::size_t j = text.find(',', i);
    if (j == std::string::npos) j = text.size();
    const std::string tok = text.substr(i, j - i);
    i = j + 1;
    if (tok.empty()) {
      if (j == text.size()) break;
      throw std::invalid_argument("--gate '" + text + "': an empty item");
    }
    std::string stat = tok;
    if (const auto colon = tok.find(':'); colon != std::string::npos) {
      phase = tok.substr(0, colon);
      stat = tok.substr(colon + 1);
      if (!known_phase(phase))
        throw std::invalid_argument("--gate: unknown phase '" + phase + "' (phases: " + phase_list() + ")");
    } else if (known_phase(tok)) {
      phase = tok;
      for (auto& it : default_items(phase, d)) add_item(items, std::move(it));
      continue;
    } else if (phase.empty()) {
      throw std::invalid_argument("--gate: unknown phase '" + tok + "' (phases: " + phase_list() + ")");
    }
    std::string thr;
    if (const auto eq = stat.find('='); eq != std::string::npos) {
      thr = stat.substr(eq + 1);
      stat = stat.substr(0, eq);
    }
    GateItem it{phase, parse_statistic(stat), 0};
    it.threshold = thr.empty() ? default_threshold(it.stat, d) : parse_threshold(thr, "--gate " + phase + ":" + stat);
    add_item(items, std::move(it));
  }
  if (items.empty()) throw std::invalid_argument("--gate: no phase given");
  return items;
}

// ---- block resampling -------------------------------------------------------

BlockSamples::BlockSamples(const std::vector<double>& samples, const std::vector<std::size_t>& sizes) {
  std::size_t total = 0;
  for (std::size_t n : sizes)
    if (n) sizes_.push_back(n), total += n;
  if (total != samples.size()) throw Error("block sizes do not add up to the samples");
  const std::size_t B = sizes_.size(), n = samples.size();
  std::vector<std::uint32_t> of(n);
  for (std::size_t b = 0, i = 0; b < B; ++b)
    for (std::size_t k = 0; k < sizes_[b]; ++k) of[i++] = std::uint32_t(b);
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = std::uint32_t(i);
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return samples[a] < samples[b]; });
  values_.resize(n);
  block_.resize(n);
  for (std::size_t i = 0; i < n; ++i) values_[i] = samples[order[i]], block_[i] = of[order[i]];
  // A row per `stride_` positions; with many blocks, longer strides keep the
  // table no larger than the samples.
  stride_ = std::max<std::size_t>(64, B);
  const std::size_t rows = n / stride_ + 1;
  before_.assign(rows * B, 0);
  std::vector<std::uint32_t> count(B, 0);
  for (std::size_t i = 0; i <= n; ++i) {
    if (i % stride_ == 0) std::copy(count.begin(), count.end(), before_.begin() + std::ptrdiff_t(i / stride_ * B));
    if (i < n) ++count[block_[i]];
  }
}

std::pair<std::size_t, std::size_t> BlockSamples::order_statistic(const std::vector<int>& w, std::size_t k) const {
  const std::size_t B = sizes_.size();
  auto before = [&](std::size_t row) {
    const std::uint32_t* r = before_.data() + row * B;
    std::size_t s = 0;
    for (std::size_t b = 0; b < B; ++b) s += std::size_t(w[b]) * r[b];
    return s;
  };
  // The last row with at most k of the multiset before it, then a walk.
  std::size_t lo = 0, hi = before_.size() / B - 1;
  while (lo < hi) {
    const std::size_t mid = (lo + hi + 1) / 2;
    if (before(mid) <= k)
      lo = mid;
    else
      hi = mid - 1;
  }
  std::size_t acc = before(lo);
  for (std::size_t i = lo * stride_; i < values_.size(); ++i) {
    acc += std::size_t(w[block_[i]]);
    if (acc > k) return {i, acc};
  }
  throw Error("order statistic beyond the resample");
}

double BlockSamples::quantile(const std::vector<int>& w, double q) const {
  std::size_t n = 0;
  for (std::size_t b = 0; b < sizes_.size(); ++b) n += std::size_t(w[b]) * sizes_[b];
  if (n == 0) return 0;
  // stats::percentile on the expanded multiset: position q / 100 * (n - 1).
  const double pos = std::clamp(q, 0.0, 100.0) / 100.0 * double(n - 1);
  const std::size_t k = std::size_t(pos);
  const double frac = pos - double(k);
  const auto [i, through] = order_statistic(w, k);
  const double x = values_[i];
  if (frac == 0 || k + 1 >= n) return x;
  if (through >= k + 2) return x;  // the next one is a copy of the same sample
  std::size_t j = i + 1;
  while (w[block_[j]] == 0) ++j;
  return x + frac * (values_[j] - x);
}

std::vector<std::size_t> BlockSamples::above(double limit) const {
  std::vector<std::size_t> v(sizes_.size(), 0);
  for (auto i = std::size_t(std::upper_bound(values_.begin(), values_.end(), limit) - values_.begin());
       i < values_.size(); ++i)
    ++v[block_[i]];
  return v;
}

std::vector<std::size_t> block_sizes(const SceneRun& s, const Phase& p) {
  const std::size_t plans = s.plans(), n = p.samples_ms.size();
  // Samples per plan; a phase that is not a whole number of samples per plan
  // is cut as if each sample were a plan.
  const std::size_t per = plans && n % plans == 0 ? n / plans : 1;
  const std::size_t units = n / per;
  std::vector<std::size_t> sizes;
  if (!s.blocks.empty() && n % plans == 0) {
    for (long b : s.blocks) sizes.push_back(std::size_t(b) * per);
    return sizes;
  }
  std::size_t len = std::max<std::size_t>(1, std::size_t(std::lround(std::cbrt(double(units)))));
  len = std::max(len, (units + 99) / 100);
  const std::size_t count = (units + len - 1) / len;
  for (std::size_t i = 0; i < count; ++i) sizes.push_back((units * (i + 1) / count - units * i / count) * per);
  return sizes;
}

namespace {

struct SplitMix64 {
  std::uint64_t s;
  std::uint64_t operator()() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
};

// B draws with replacement out of B blocks, as counts per block.
void draw(std::vector<int>& w, SplitMix64& rng) {
  std::fill(w.begin(), w.end(), 0);
  for (std::size_t i = 0; i < w.size(); ++i) ++w[rng() % w.size()];
}

// The percentile interval of a statistic of (base weights, head weights).
template <class F>
Interval bootstrap(std::size_t nb, std::size_t nh, bool paired, int resamples, double confidence, std::uint64_t seed,
                   F stat) {
  Interval iv;
  std::vector<int> wb(nb, 1), wh(nh, 1);
  iv.value = iv.lo = iv.hi = stat(wb, wh);
  if (resamples < 1 || nb == 0 || nh == 0) return iv;
  if (paired && nb != nh) throw Error("paired resampling needs as many base as head blocks");
  SplitMix64 rng{seed};
  std::vector<double> v;
  v.reserve(std::size_t(resamples));
  for (int r = 0; r < resamples; ++r) {
    draw(wb, rng);
    if (paired)
      wh = wb;
    else
      draw(wh, rng);
    const double x = stat(wb, wh);
    if (std::isfinite(x)) v.push_back(x);
  }
  if (v.empty()) return iv;
  std::sort(v.begin(), v.end());
  const double tail = (1 - confidence) / 2 * 100;
  iv.lo = stats::percentile(v, tail);
  iv.hi = stats::percentile(v, 100 - tail);
  return iv;
}

double miss_fraction(const BlockSamples& s, const std::vector<std::size_t>& above, const std::vector<int>& w) {
  std::size_t n = 0, m = 0;
  for (std::size_t b = 0; b < s.blocks(); ++b) {
    n += std::size_t(w[b]) * s.block_size(b);
    m += std::size_t(w[b]) * above[b];
  }
  return n ? double(m) / double(n) : 0;
}

}  // namespace

Interval quantile_ratio(const BlockSamples& base, const BlockSamples& head, double q, bool paired, int resamples,
                        double confidence, std::uint64_t seed) {
  return bootstrap(base.blocks(), head.blocks(), paired, resamples, confidence, seed,
                   [&](const std::vector<int>& wb, const std::vector<int>& wh) {
                     const double b = base.quantile(wb, q);
                     return b > 0 ? head.quantile(wh, q) / b : NAN;
                   });
}

Interval miss_difference(const BlockSamples& base, const BlockSamples& head, double deadline, bool paired,
                         int resamples, double confidence, std::uint64_t seed) {
  return bootstrap(base.blocks(), head.blocks(), paired, resamples, confidence, seed,
                   [&, ab = base.above(deadline), ah = head.above(deadline)](const std::vector<int>& wb,
                                                                              const std::vector<int>& wh) {
                     return miss_fraction(head, ah, wh) - miss_fraction(base, ab, wb);
                   });
}

// ---- comparing ---------------------------------------------------------------

std::string Check::label() const { return scene + " " + phase + " " + stat.name; }

std::string Check::verdict() const {
  if (regression) return "REGRESSION";
  if (inconclusive) return "INCONCLUSIVE";
  if (slower) return "slower (not gated)";
  if (improvement) return "faster";
  return "ok";
}

bool Comparison::regression() const {
  for (const auto& c : checks)
    if (c.regression) return true;
  return false;
}

bool Comparison::inconclusive() const {
  if (regression()) return false;
  for (const auto& c : checks)
    if (c.inconclusive) return true;
  return false;
}

namespace {

// "+3.2%" for a ratio, "+1.5 pp" for a difference of fractions.
std::string change_text(const Statistic& s, double v) {
  return s.misses ? format("%+.1f pp", v * 100) : format("%+.1f%%", (v - 1) * 100);
}

std::string interval_text(const Check& c) {
  if (c.stat.misses) return "[" + format("%+.1f", c.change.lo * 100) + ", " + format("%+.1f", c.change.hi * 100) + "] pp";
  return "[" + format("%+.1f%%", (c.change.lo - 1) * 100) + ", " + format("%+.1f%%", (c.change.hi - 1) * 100) + "]";
}

std::string threshold_text(const Check& c) {
  return c.stat.misses ? format("%.3g pp", c.threshold * 100) : format("%.3g%%", c.threshold * 100);
}

std::string noise_text(const Check& c) {
  if (c.noise < 0) return "-";
  return c.stat.misses ? format("±%.1f pp", c.noise * 100) : format("±%.1f%%", c.noise * 100);
}

std::string value_text(const Check& c, bool head) {
  if (c.stat.misses)
    return std::to_string(head ? c.head_count : c.base_count) + "/" + std::to_string(head ? c.head_plans : c.base_plans);
  return format("%.3f", head ? c.head : c.base);
}

// FNV-1a: one generator stream per check, so that adding a check, a phase
// or a scene does not change the other checks' verdicts.
std::uint64_t stream_of(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char ch : s) h = (h ^ ch) * 1099511628211ull;
  return h;
}

// Even blocks against odd blocks of one side, paired (2k, 2k+1): the
// interval an A/A comparison within the run gives. -1 with fewer than 3 pairs.
double noise_floor(const std::vector<double>& samples, const std::vector<std::size_t>& sizes, const Check& c,
                   double deadline, const CompareOptions& o, std::uint64_t seed) {
  const std::size_t pairs = sizes.size() / 2;
  if (pairs < 3) return -1;
  std::vector<double> even, odd;
  std::vector<std::size_t> se, so;
  std::size_t off = 0;
  for (std::size_t b = 0; b < 2 * pairs; ++b) {
    auto& dst = b % 2 ? odd : even;
    dst.insert(dst.end(), samples.begin() + std::ptrdiff_t(off), samples.begin() + std::ptrdiff_t(off + sizes[b]));
    (b % 2 ? so : se).push_back(sizes[b]);
    off += sizes[b];
  }
  const BlockSamples a(even, se), b(odd, so);
  if (c.stat.misses) {
    const Interval iv = miss_difference(a, b, deadline, true, o.resamples, o.confidence, seed);
    return std::max(std::abs(iv.lo), std::abs(iv.hi));
  }
  const Interval iv = quantile_ratio(a, b, c.stat.q, true, o.resamples, o.confidence, seed);
  return std::max(std::abs(iv.lo - 1), std::abs(iv.hi - 1));
}

}  // namespace

std::string Comparison::summary() const {
  std::string s;
  int gated = 0;
  for (const auto& c : checks) {
    gated += c.gated;
    if (!c.regression) continue;
    s += (s.empty() ? "" : "; ") + c.label() + " " + change_text(c.stat, c.change.value) + " " + interval_text(c) +
         " > " + threshold_text(c);
  }
  if (!s.empty()) return "REGRESSION: " + s;
  for (const auto& c : checks) {
    if (!c.inconclusive) continue;
    s += (s.empty() ? "" : "; ") + c.label() + " " + change_text(c.stat, c.change.value) + " " + interval_text(c) +
         " reaches past " + threshold_text(c) + ", A/A noise " + noise_text(c);
  }
  if (!s.empty())
    return "INCONCLUSIVE (cannot tell a change of the threshold from this run's noise; more --runs or a quieter "
           "machine): " + s;
  return "no regression beyond the thresholds (" + std::to_string(gated) + " gated checks)";
}

Comparison compare(const Report& base, const Report& head, const CompareOptions& o) {
  Comparison c;
  c.resamples = o.resamples;
  c.confidence = o.confidence;
  std::vector<std::string> mismatch;
  if (base.meta.signature != head.meta.signature)
    mismatch.push_back("different models: base " + base.meta.signature + ", head " + head.meta.signature);
  if (base.meta.precision != head.meta.precision || base.meta.bf16_path != head.meta.bf16_path ||
      base.meta.fp16_path != head.meta.fp16_path)
    mismatch.push_back("different precisions: base " + base.meta.precision + " (" + base.meta.bf16_path + ", " +
                       base.meta.fp16_path + "), head " + head.meta.precision + " (" + head.meta.bf16_path + ", " +
                       head.meta.fp16_path + ")");
  if (base.meta.isa != head.meta.isa)
    mismatch.push_back("different ISA paths: base " + base.meta.isa + ", head " + head.meta.isa);
  if (!mismatch.empty() && !o.allow_mismatch) {
    std::string m;
    for (const auto& s : mismatch) m += (m.empty() ? "" : "; ") + s;
    throw Error("the reports are not comparable: " + m + " (--allow-mismatch compares them anyway)");
  }
  c.notes = mismatch;
  if (base.meta.cpu != head.meta.cpu)
    c.notes.push_back("different CPUs: base '" + base.meta.cpu + "', head '" + head.meta.cpu + "'");
  if (base.meta.threads != head.meta.threads)
    c.notes.push_back("different thread counts: base " + std::to_string(base.meta.threads) + ", head " +
                      std::to_string(head.meta.threads));
  if (base.meta.pinning != head.meta.pinning)
    c.notes.push_back("different pinning: base " + base.meta.pinning + ", head " + head.meta.pinning);
  c.deadline_ms = o.deadline_ms > 0 ? o.deadline_ms : head.meta.deadline_ms > 0 ? head.meta.deadline_ms
                                                                                  : base.meta.deadline_ms;
  std::string unresolved;  // gated checks whose threshold is below their noise floor
  const bool interleaved = !base.meta.interleave_id.empty() && base.meta.interleave_id == head.meta.interleave_id;
  c.paired = interleaved;
  if (!interleaved)
    c.notes.push_back("the reports were not made interleaved: each run's blocks are resampled on their own, and "
                      "drift between the two runs cannot be told from a difference (dfp-bench --ab interleaves them)");

  for (const auto& g : o.gate)
    if (g.stat.misses && !(c.deadline_ms > 0))
      throw Error("--gate " + g.phase + ":misses needs a deadline (--deadline-ms, or a report made with one)");

  for (const auto& hs : head.scenes) {
    const SceneRun* bs = nullptr;
    for (const auto& s : base.scenes)
      if (s.name == hs.name) bs = &s;
    if (!bs) {
      c.notes.push_back("scene " + hs.name + " only in head: not compared");
      continue;
    }
    bool paired = interleaved && bs->blocks.size() == hs.blocks.size() && !hs.blocks.empty();
    if (interleaved && !paired) {
      c.notes.push_back("scene " + hs.name + ": the two sides have different blocks: resampled unpaired");
      c.paired = false;
    }
    for (const auto& hp : hs.phases) {
      const Phase* bp = bs->find(hp.name);
      if (!bp) {
        c.notes.push_back("scene " + hs.name + " phase " + hp.name + " only in head: not compared");
        continue;
      }
      // What to check: the phase's defaults, gated unless --gate was given,
      // and the gate's items for this phase, gated.
      std::vector<std::pair<GateItem, bool>> items;
      for (auto& it : default_items(hp.name, o.defaults)) items.push_back({it, !o.gate_given});
      for (const auto& g : o.gate) {
        if (g.phase != hp.name) continue;
        bool found = false;
        for (auto& [it, gated] : items)
          if (it.stat.name == g.stat.name) it = g, gated = found = true;
        if (!found) items.push_back({g, true});
      }
      const auto bsz = block_sizes(*bs, *bp), hsz = block_sizes(hs, hp);
      const BlockSamples bsamp(bp->samples_ms, bsz), hsamp(hp.samples_ms, hsz);
      const bool pair_phase = paired && bsamp.blocks() == hsamp.blocks();
      for (const auto& [it, gated] : items) {
        if (it.stat.misses && (!(c.deadline_ms > 0) || hp.name != "plan")) continue;
        Check k;
        k.scene = hs.name;
        k.phase = hp.name;
        k.stat = it.stat;
        k.threshold = it.threshold;
        k.gated = gated;
        const std::uint64_t seed = o.seed ^ stream_of(k.label());
        if (it.stat.misses) {
          k.base_plans = long(bp->samples_ms.size());
          k.head_plans = long(hp.samples_ms.size());
          k.base_count = count_misses(*bs, c.deadline_ms);
          k.head_count = count_misses(hs, c.deadline_ms);
          k.base = double(k.base_count) / double(k.base_plans);
          k.head = double(k.head_count) / double(k.head_plans);
          k.change = miss_difference(bsamp, hsamp, c.deadline_ms, pair_phase, o.resamples, o.confidence, seed);
          k.slower = k.change.lo > k.threshold;
          k.improvement = k.change.hi < -k.threshold;
        } else {
          const std::vector<int> ones_b(bsamp.blocks(), 1), ones_h(hsamp.blocks(), 1);
          k.base = bsamp.quantile(ones_b, it.stat.q);
          k.head = hsamp.quantile(ones_h, it.stat.q);
          k.change = quantile_ratio(bsamp, hsamp, it.stat.q, pair_phase, o.resamples, o.confidence, seed);
          const bool big = std::abs(k.head - k.base) >= o.min_delta_ms;
          k.slower = big && k.change.lo > 1 + k.threshold;
          k.improvement = big && k.change.hi < 1 - k.threshold;
        }
        k.regression = k.gated && k.slower;
        k.noise = noise_floor(hp.samples_ms, hsz, k, c.deadline_ms, o, seed + 1);
        if (k.gated && k.noise > k.threshold) {
          unresolved += (unresolved.empty() ? "" : ", ") + k.label() + " (" + threshold_text(k) + " < " + noise_text(k) + ")";
          // The threshold is inside the noise: unless the interval stays
          // below it, "ok" would hide "could not resolve".
          const double limit = k.stat.misses ? k.threshold : 1 + k.threshold;
          k.inconclusive = !k.regression && k.change.hi > limit;
        }
        c.checks.push_back(std::move(k));
      }
    }
    for (const auto& bp : bs->phases)
      if (!hs.find(bp.name)) c.notes.push_back("scene " + hs.name + " phase " + bp.name + " only in base: not compared");
  }
  for (const auto& bs : base.scenes) {
    bool found = false;
    for (const auto& hs : head.scenes) found = found || hs.name == bs.name;
    if (!found) c.notes.push_back("scene " + bs.name + " only in base: not compared");
  }
  if (!unresolved.empty())
    c.notes.push_back("threshold below the head's A/A noise, so a change that small cannot be resolved in this run " 
                      "(more blocks or a quieter machine would): " + unresolved);
  for (const auto& g : o.gate) {
    bool found = false;
    for (const auto& k : c.checks) found = found || (k.phase == g.phase && k.stat.name == g.stat.name);
    if (!found) c.notes.push_back("--gate " + g.phase + ":" + g.stat.name + ": the phase is in no scene of both reports");
  }
  if (c.checks.empty()) throw Error("the reports have no scene and phase in common: nothing to compare");
  return c;
}

namespace {

std::string method_line(const Comparison& c) {
  std::string s = c.paired ? "paired block bootstrap over the interleaved base/head block pairs"
                           : "block bootstrap over runs of consecutive plans, each report on its own";
  s += ", " + format("%g", c.confidence * 100) + "% intervals, " + std::to_string(c.resamples) + " resamples";
  if (c.deadline_ms > 0) s += "; deadline " + format("%g", c.deadline_ms) + " ms";
  return s;
}

}  // namespace

std::string compare_table(const Comparison& c, const Report& base, const Report& head) {
  std::string out = "base: " + meta_lines(base.meta) + "head: " + meta_lines(head.meta);
  for (const auto& n : c.notes) out += "note: " + n + "\n";
  out += method_line(c) + "\n";
  char line[400];
  std::string scene;
  for (const auto& k : c.checks) {
    if (k.scene != scene) {
      scene = k.scene;
      out += "\nscene " + scene + "  (change = head / base - 1; misses: head - base, in percentage points)\n";
      std::snprintf(line, sizeof line, "  %-13s %-7s %11s %11s %9s %20s %9s %9s  %s\n", "phase [ms]", "stat", "base",
                    "head", "change", "interval", "threshold", "A/A", "verdict");
      out += line;
    }
    std::string verdict = k.verdict();
    if (!k.gated && !k.slower && verdict == "ok") verdict = "ok (not gated)";
    std::snprintf(line, sizeof line, "  %-13s %-7s %11s %11s %9s %20s %9s %9s  %s\n", k.phase.c_str(),
                  k.stat.name.c_str(), value_text(k, false).c_str(), value_text(k, true).c_str(),
                  change_text(k.stat, k.change.value).c_str(), interval_text(k).c_str(), threshold_text(k).c_str(),
                  noise_text(k).c_str(), verdict.c_str());
    out += line;
  }
  out += "\n" + c.summary() + "\n";
  return out;
}

namespace {

json side_json(const Meta& m) {
  return {{"commit", m.commit}, {"signature", m.signature}, {"model", m.model}, {"cpu", m.cpu},
          {"isa", m.isa},       {"threads", m.threads},     {"pinning", m.pinning}, {"date", m.date}};
}

}  // namespace

json verdict_json(const Comparison& c, const Report& base, const Report& head) {
  json checks = json::array(), regressions = json::array(), inconclusive = json::array();
  for (const auto& k : c.checks) {
    json j = {{"scene", k.scene},
              {"phase", k.phase},
              {"statistic", k.stat.name},
              {"unit", k.stat.misses ? "fraction of plans" : "ms"},
              {"base", k.base},
              {"head", k.head},
              {"change_kind", k.stat.misses ? "difference" : "ratio"},
              {"change", k.change.value},
              {"interval", {k.change.lo, k.change.hi}},
              {"threshold", k.threshold},
              {"noise", k.noise < 0 ? json(nullptr) : json(k.noise)},
              {"gated", k.gated},
              {"verdict", k.regression     ? "fail"
                          : k.inconclusive ? "inconclusive"
                          : k.slower       ? "slower-not-gated"
                          : k.improvement  ? "faster"
                                           : "pass"}};
    if (k.stat.misses) {
      j["base_misses"] = k.base_count;
      j["head_misses"] = k.head_count;
      j["base_plans"] = k.base_plans;
      j["head_plans"] = k.head_plans;
    }
    if (k.regression) regressions.push_back(k.label());
    if (k.inconclusive) inconclusive.push_back(k.label());
    checks.push_back(std::move(j));
  }
  return {{"schema", "dfp-bench-verdict/1"},
          {"verdict", c.regression() ? "fail" : c.inconclusive() ? "inconclusive" : "pass"},
          {"summary", c.summary()},
          {"regressions", regressions},
          {"inconclusive", inconclusive},
          {"paired", c.paired},
          {"confidence", c.confidence},
          {"resamples", c.resamples},
          {"deadline_ms", c.deadline_ms > 0 ? json(c.deadline_ms) : json(nullptr)},
          {"base", side_json(base.meta)},
          {"head", side_json(head.meta)},
          {"notes", c.notes},
          {"checks", checks}};
}

std::string verdict_markdown(const Comparison& c, const Report& base, const Report& head) {
  std::string o = c.regression()     ? "### dfp-bench latency gate: **REGRESSION**\n\n"
                  : c.inconclusive() ? "### dfp-bench latency gate: **INCONCLUSIVE**\n\n"
                                     : "### dfp-bench latency gate: pass\n\n";
  o += c.summary() + "\n\n";
  o += "base `" + base.meta.commit + "`, head `" + head.meta.commit + "`; model `" + head.meta.signature + "`; " +
       head.meta.cpu + ", " + head.meta.isa + ", " + std::to_string(head.meta.threads) + " threads, " +
       head.meta.pinning + ".  \n" + method_line(c) + ".\n\n";
  o += "| scene | phase | statistic | base | head | change | interval | threshold | A/A noise | verdict |\n";
  o += "|---|---|---|---:|---:|---:|---|---:|---:|---|\n";
  for (const auto& k : c.checks) {
    const std::string v = k.regression ? "**REGRESSION**" : k.inconclusive ? "**INCONCLUSIVE**" : k.verdict() + (k.gated ? "" : " (not gated)");
    o += "| " + k.scene + " | " + k.phase + " | " + k.stat.name + " | " + value_text(k, false) + " | " +
         value_text(k, true) + " | " + change_text(k.stat, k.change.value) + " | " + interval_text(k) + " | " +
         threshold_text(k) + " | " + noise_text(k) + " | " + v + " |\n";
  }
  if (!c.notes.empty()) {
    o += "\n";
    for (const auto& n : c.notes) o += "- " + n + "\n";
  }
  return o;
}

SvgVerdict svg_verdict(const Comparison& c) { return {c.regression(), c.summary()}; }

}  // namespace dfp::bench
