// The statistics, reports and regression gate of dfp-bench, as a library so
// the tests call them directly.
//
// A report is the latency of every phase of a plan (runtime/planner.h
// PhaseTimes) and of the whole plan, over N plans of one or more scenes,
// with the facts that make two reports comparable: commit, model signature,
// CPU, ISA path, threads and pinning, date.
//
// JSON schema ("schema": "dfp-bench/1"; docs/benchmarking.md has an example):
//
//   {
//     "schema": "dfp-bench/1",
//     "meta": {
//       "tool": "dfp-bench", "commit": "0123abcd4567" | "0123abcd4567+dirty" | "unknown",
//       "signature": "dfp-D192-H6-...",  "architecture": "dfp" | "dp", "model": "<path>",
//       "cpu": "<model name in /proc/cpuinfo>" | "unknown", "isa": "avx2", "threads": 2,
//       "pinning": "pinned to CPUs 0,1" | "not pinned", "date": "2026-12-12T08:00:00Z",
//       "runs": 1000, "warmup": 20, "steps": 10, "seed": 0,
//       "deadline_ms": 50.0 | null, "scene": "worst-case"
//     },
//     "phases": {                    // the first scene
//       "<phase>": { "samples": n, "min_ms", "p50_ms", "p90_ms", "p99_ms", "max_ms",
//                    "mean_ms", "stddev_ms", "samples_ms": [n numbers, in run order] },
//       ...                          // "plan" also has "deadline_misses" when meta.deadline_ms is set
//     },
//     "other_scenes": [ { "name": "typical.npz", "phases": { ... as above ... } }, ... ]
//   }
//
// Phases: "plan" (wall time of Planner::plan as the caller sees it),
// "normalise", "encoder", "caches", "denoiser" (one sample per denoiser call:
// steps + 1 per plan), "denoiser_sum" (their sum per plan), "solver",
// "stitch". Percentiles interpolate linearly between order statistics
// (numpy's default); stddev is the sample standard deviation (n - 1).
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "runtime/planner.h"

namespace dfp::bench {

// The phases of a report, in report order.
inline constexpr const char* kPhases[] = {"plan",   "normalise",    "encoder", "caches",
                                          "denoiser", "denoiser_sum", "solver",  "stitch"};

struct Stats {
  std::size_t n = 0;
  double min = 0, p50 = 0, p90 = 0, p99 = 0, max = 0, mean = 0, stddev = 0;
};

// p in [0, 100] of ascending `sorted` (not empty), linear between ranks.
double percentile(const std::vector<double>& sorted, double p);
// Zeros for no samples.
Stats summarize(std::vector<double> samples);

struct Phase {
  std::string name;
  std::vector<double> samples_ms;
};

struct SceneRun {
  std::string name;
  std::vector<Phase> phases;  // kPhases order
  long deadline_misses = -1;  // -1: no deadline given
  const Phase* find(const std::string& phase) const;
};

struct Meta {
  std::string tool = "dfp-bench", commit = "unknown", signature, architecture, model, cpu = "unknown", isa,
              pinning = "not pinned", date;
  int threads = 0;
  long runs = 0, warmup = 0;
  int steps = 0;
  std::uint64_t seed = 0;
  double deadline_ms = 0;  // 0: none
};

struct Report {
  Meta meta;
  std::vector<SceneRun> scenes;  // at least one
};

// Collects the PhaseTimes of `runs` plans of one scene. The constructor
// reserves the storage; add() allocates nothing.
class Recorder {
 public:
  Recorder(std::string scene, long runs, int calls_per_plan);
  void add(const PhaseTimes& t, double wall_ms);
  // Counts misses against deadline_ms (0: none) and hands the samples over.
  SceneRun finish(double deadline_ms);

 private:
  SceneRun run_;
};

// Facts about this build and machine.
std::string build_commit();  // baked at configure time, "unknown" outside git
std::string cpu_model();     // first "model name" of /proc/cpuinfo, or "unknown"
std::string cpu_model(const std::string& cpuinfo_text);
std::string utc_now();       // "2026-12-12T08:00:00Z"

// "pinned to CPUs 0,1" or "not pinned" (Planner::cores()).
std::string pinning_of(const Planner& planner);

// Reports.
nlohmann::json to_json(const Report& r);
// Throws dfp::Error naming the missing or mistyped field (`what` names the file).
Report from_json(const nlohmann::json& j, const std::string& what = "report");
void save_json(const Report& r, const std::string& path);
Report load_json(const std::string& path);
// One row per (scene, phase) with the meta on every row; header:
// scene,phase,samples,min_ms,p50_ms,p90_ms,p99_ms,max_ms,mean_ms,stddev_ms,deadline_ms,deadline_misses,
// commit,signature,cpu,isa,threads,pinning,date
std::string to_csv(const Report& r);
extern const char* const kCsvHeader;
// The readable table.
std::string table(const Report& r);

// The regression gate. For each phase of each scene present in both
// reports: the ratio head/base of the medians with a percentile-bootstrap
// confidence interval (each sample resampled with replacement,
// `resamples` times, a fixed-seed generator: the same reports always give
// the same verdict). A phase regressed when the interval's lower bound
// exceeds 1 + threshold and the medians differ by at least min_delta_ms.
struct CompareOptions {
  double threshold = 0.05;
  int resamples = 2000;
  double confidence = 0.95;
  std::uint64_t seed = 1;
  double min_delta_ms = 0;
  // Phases that can fail the gate (empty: all); the others are compared and
  // reported only. Work moved from one phase to another slows the one it
  // moved to: gate on "plan" alone to judge only the whole.
  std::vector<std::string> gate;
};

struct Interval {
  double ratio = 1, lo = 1, hi = 1;
};
// Ratio of medians median(head) / median(base) and its bootstrap interval.
Interval median_ratio(const std::vector<double>& base, const std::vector<double>& head, int resamples,
                      double confidence, std::uint64_t seed);

struct PhaseDiff {
  std::string scene, phase;
  Stats base, head;
  Interval ratio;
  bool regression = false;
  bool improvement = false;  // interval's upper bound below 1 - threshold
  bool gated = true;         // may fail the gate (CompareOptions::gate)
  bool slower = false;       // beyond the threshold, gated or not
};
struct Comparison {
  std::vector<PhaseDiff> phases;
  std::vector<std::string> notes;  // mismatched meta, phases or scenes only on one side
  bool regression() const;
};
Comparison compare(const Report& base, const Report& head, const CompareOptions& o = {});
// The side-by-side table with a verdict per phase.
std::string compare_table(const Comparison& c, const Report& base, const Report& head, const CompareOptions& o);

// The latency distribution per phase (a percentile plot per phase: x the
// percentile, y milliseconds), one line per scene; with `base`, its lines
// dashed under the head's.
std::string latency_svg(const Report& head, const Report* base = nullptr);

}  // namespace dfp::bench
