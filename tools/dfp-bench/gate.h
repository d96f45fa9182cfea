// dfp-bench's regression gate: two reports in, a verdict per statistic out.
//
// Each check is one statistic of one phase of one scene: a quantile (p50,
// p90, p99, any pQ) compared as the ratio head / base, or the deadline
// misses compared as the difference of the miss fractions head - base. Its
// confidence interval comes from resampling *blocks* of consecutive plans,
// never single samples: the plans of one block ran in the same seconds, so
// drift between blocks (another build starting, a throttled core) widens
// the interval instead of faking a difference. Reports made interleaved
// (dfp-bench --ab: base and head blocks alternating in the same minutes)
// are resampled in pairs, block i of the base with block i of the head;
// other reports are cut into runs of consecutive plans and resampled
// independently. Every generator has a fixed seed: the same two reports
// always give the same verdict.
//
// A check regresses when it is gated and the interval's lower bound exceeds
// 1 + threshold (quantiles) or the threshold (misses, a fraction). Each
// check also carries the head's own noise floor: the same interval between
// the head's even and odd blocks, an A/A comparison within the head run.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "tools/dfp-bench/bench_lib.h"

namespace dfp::bench {

// ---- the statistics --------------------------------------------------------

// A gate statistic: a quantile q in (0, 100) ("p99" -> 99), or the count of
// plans over the deadline ("misses").
struct Statistic {
  std::string name;  // "p50", "p99.9", "misses"
  double q = 50;     // the quantile (unused for misses)
  bool misses = false;
};
// "p50" / "p99.9" / "misses"; throws std::invalid_argument naming the text.
Statistic parse_statistic(const std::string& s);

// "5%" -> 0.05. A threshold is a finite percentage >= 0 written with its
// '%' (a bare 0.05 would silently mean 0.05 %): anything else throws
// std::invalid_argument naming `flag` and the text.
double parse_threshold(const std::string& text, const std::string& flag);

// One line of the gate: a statistic of a phase with its threshold (a
// fraction: 0.05 for quantiles means 5 % slower, for misses 5 percentage
// points more plans over the deadline).
struct GateItem {
  std::string phase;
  Statistic stat;
  double threshold = 0.05;
};

// The defaults (docs/benchmarking.md): every phase's p50 at `threshold`;
// "plan" also p90 and p99 at `tail_threshold` and, when there is a
// deadline, misses at `misses_threshold`.
struct GateDefaults {
  double threshold = 0.05, tail_threshold = 0.10, misses_threshold = 0.01;
};
std::vector<GateItem> default_items(const std::string& phase, const GateDefaults& d);

// --gate text: comma-separated items, each "phase" (its default
// statistics), "phase:stat" or "phase:stat=N%"; a bare statistic after a
// phase's item belongs to that phase: "plan:p50,p99=15%,misses,encoder".
// Unknown phases or statistics throw std::invalid_argument naming them.
std::vector<GateItem> parse_gate(const std::string& text, const GateDefaults& d);

// ---- block resampling -------------------------------------------------------

// The samples of one phase cut into blocks of consecutive samples, for the
// block bootstrap: quantile(weights, q) is the q-th percentile
// (stats::percentile's definition) of the multiset in which block b appears
// weights[b] times, computed without building it. The samples are sorted
// once with their block; a table of each block's count at every
// `stride`-th sorted position lets a probe cost O(B log(n / stride) +
// stride), so a resample of a 7 MB report costs little more than one of a
// small one.
class BlockSamples {
 public:
  // `sizes`: samples per block, in run order, summing to samples.size().
  BlockSamples(const std::vector<double>& samples, const std::vector<std::size_t>& sizes);
  std::size_t blocks() const { return sizes_.size(); }
  std::size_t size() const { return values_.size(); }
  std::size_t block_size(std::size_t b) const { return sizes_[b]; }
  double quantile(const std::vector<int>& weights, double q) const;
  // Samples above `limit`, per block.
  std::vector<std::size_t> above(double limit) const;

 private:
  // The sorted position of the k-th smallest (0-based) sample of the
  // weighted multiset, and how many of the multiset lie at or before it.
  std::pair<std::size_t, std::size_t> order_statistic(const std::vector<int>& w, std::size_t k) const;
  std::vector<std::size_t> sizes_;
  std::vector<double> values_;         // every sample, ascending
  std::vector<std::uint32_t> block_;   // the block of values_[i]
  std::size_t stride_ = 64;            // sorted positions between two rows of before_
  std::vector<std::uint32_t> before_;  // [c * B + b]: samples of block b among values_[0, c * stride_)
};

// Samples per block of one phase of `s`: its recorded blocks (interleaved
// runs), scaled by the phase's samples per plan; else runs of consecutive
// plans, about the cube root of the plan count long and at most 100 blocks.
std::vector<std::size_t> block_sizes(const SceneRun& s, const Phase& p);

struct Interval {
  double value = 1, lo = 1, hi = 1;  // ratio head / base, or difference head - base (misses)
};

// The interval of quantile(head) / quantile(base) by block bootstrap:
// `paired` draws one set of block weights for both sides (they must have
// as many blocks), else each side its own.
Interval quantile_ratio(const BlockSamples& base, const BlockSamples& head, double q, bool paired, int resamples,
                        double confidence, std::uint64_t seed);
// The same for the fraction of samples above `deadline` (head - base).
Interval miss_difference(const BlockSamples& base, const BlockSamples& head, double deadline, bool paired,
                         int resamples, double confidence, std::uint64_t seed);

// ---- comparing two reports -------------------------------------------------------

struct CompareOptions {
  GateDefaults defaults;
  // The gated items; empty: the defaults of every phase. Items not listed
  // are still compared and shown (the defaults of every phase), not gated.
  std::vector<GateItem> gate;
  bool gate_given = false;  // `gate` came from --gate
  int resamples = 2000;
  double confidence = 0.95;
  std::uint64_t seed = 1;
  // Quantiles: differences below this never fail. Phases of a few
  // microseconds move by more than the thresholds between two processes of
  // one build (code and buffer placement), which is not a regression.
  double min_delta_ms = 0.01;
  double deadline_ms = 0;   // misses: 0 = the head's meta.deadline_ms, else the base's
  // Reports of different model signatures or ISA paths are an error
  // (dfp::Error) unless this is set.
  bool allow_mismatch = false;
};

struct Check {
  std::string scene, phase;
  Statistic stat;
  double base = 0, head = 0;  // ms; misses: the fraction of plans over the deadline
  long base_count = 0, head_count = 0, base_plans = 0, head_plans = 0;  // misses only
  Interval change;            // ratio head / base; misses: head - base
  double threshold = 0;
  double noise = -1;          // the head's A/A half-width (as `change` is read: ratio - 1 or a fraction); -1 unknown
  bool gated = false;
  bool slower = false;        // beyond the threshold, gated or not
  bool regression = false;    // gated and slower
  bool improvement = false;   // quantiles: the interval's upper bound below 1 - threshold
  // Gated, not a regression, the threshold below the head's A/A noise and
  // the interval reaching past the threshold: this run cannot tell whether
  // the check got worse by more than its threshold.
  bool inconclusive = false;
  std::string label() const;  // "worst-case plan p99"
  std::string verdict() const;  // "ok", "REGRESSION", "INCONCLUSIVE", "slower (not gated)", "faster"
};

struct Comparison {
  std::vector<Check> checks;
  std::vector<std::string> notes;  // mismatched meta, phases or scenes only on one side
  bool paired = false;             // interleaved reports, resampled in block pairs
  double deadline_ms = 0;
  int resamples = 0;
  double confidence = 0;
  bool regression() const;
  // No regression, and at least one gated check this run could not resolve
  // (Check::inconclusive): dfp-bench exits 3, not 0.
  bool inconclusive() const;
  // "REGRESSION: worst-case plan p99 +103.2%, ...", "INCONCLUSIVE: ..." or
  // "no regression beyond the thresholds".
  std::string summary() const;
};

// Throws dfp::Error when the models or ISA paths differ (unless
// o.allow_mismatch) or when no scene and phase is in both reports.
Comparison compare(const Report& base, const Report& head, const CompareOptions& o = {});
// The side-by-side table with a verdict per check.
std::string compare_table(const Comparison& c, const Report& base, const Report& head);
// {"schema": "dfp-bench-verdict/1", "verdict": "pass" | "fail" | "inconclusive", "regressions": [...],
//  "inconclusive": [...],
//  "checks": [{"scene", "phase", "statistic", "base", "head", "unit", "change",
//  "interval", "threshold", "noise", "gated", "verdict"}], ...} (docs/benchmarking.md).
nlohmann::json verdict_json(const Comparison& c, const Report& base, const Report& head);
// The same as a Markdown summary a CI job can post.
std::string verdict_markdown(const Comparison& c, const Report& base, const Report& head);
SvgVerdict svg_verdict(const Comparison& c);

}  // namespace dfp::bench
