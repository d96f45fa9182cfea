// The reports of dfp-bench, as a library so the tests call them directly:
// recording, JSON, CSV, the table and the latency picture. The regression
// gate over two reports is tools/dfp-bench/gate.h; running plans (alone or
// interleaved with another build) is tools/dfp-bench/runner.h.
//
// A report is the latency of every phase of a plan (include/dfp/phases.inc, the
// fields of include/dfp/planner.h PhaseTimes) and of the whole plan, over N
// plans of one or more scenes, with the facts that make two reports
// comparable: commit, model signature, CPU, ISA path, threads and pinning,
// date.
//
// JSON schema ("schema": "dfp-bench/1"; fields are only ever added;
// docs/benchmarking.md has an example):
//
//   {
//     "schema": "dfp-bench/1",
//     "meta": {
//       "tool": "dfp-bench", "commit": "0123abcd4567" | "0123abcd4567+dirty" | "unknown",
//       "signature": "dfp-D192-H6-...",  "architecture": "dfp" | "dp", "model": "<path>",
//       "cpu": "<model name in /proc/cpuinfo>" | "unknown", "isa": "avx2", "threads": 2,
//       "pinning": "pinned to CPUs 0,1" | "not pinned", "date": "2026-12-12T08:00:00Z",
//       "runs": 1000, "warmup": 20, "steps": 10, "seed": 0,
//       "deadline_ms": 50.0 | null, "scene": "worst-case",
//       "interleave": null | { "id": "<run id>", "side": "base" | "head", "order": "ABBA" },
//       "kernels": "generated (dfp-codegen 3)" | "generic",
//       "precision": "fp32" | "bf16" | "encoder=bf16,decoder=fp32", "bf16_path": "none" | "avx512bf16" | "emulated",
//       "fma_peak_gflops": 412.3 | null,  // probed in this run, for meta.threads threads
//       "bf16_peak_gflops": 824.6 | null, // VDPBF16PS, probed for a bf16 model on avx512bf16
//       "peak": "fp32 fma" | "bf16 vdpbf16ps" | "none"  // what peak_fraction is against
//     },
//     "phases": {                    // the first scene
//       "<phase>": { "samples": n, "min_ms", "p50_ms", "p90_ms", "p99_ms", "max_ms",
//                    "mean_ms", "stddev_ms", "samples_ms": [n numbers, in run order],
//                    "gflop": 1.23, "peak_fraction": 0.61 },   // when counted (see below)
//       ...                          // "plan" also has "deadline_misses" when meta.deadline_ms is set
//     },
//     "blocks": [plans per block, in run order] | absent (one run: no block structure),
//     "other_scenes": [ { "name": "typical.npz", "phases": { ... }, "blocks": [...] }, ... ]
//   }
//
// Phases: "plan" (wall time of Planner::plan as the caller sees it), then
// include/dfp/phases.inc's in its order: a per-plan phase is one sample per plan,
// a per-call phase ("denoiser") one sample per call (steps + 1 per plan) and
// "<name>_sum", their sum per plan. Percentiles are tools/common/stats.h's.
//
// "gflop" is the floating-point work of one sample of the phase
// (runtime/core/flops.h: 2 x the multiply-adds of its linear layers and
// attention); "peak_fraction" = gflop / p50 / the peak meta.peak names
// (meta.bf16_peak_gflops when probed, else meta.fma_peak_gflops), the fraction
// of the in-run peak the phase's median reaches. A phase
// without counted work (normalise, solver, stitch) has neither.
#pragma once

#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include <dfp/planner.h>
#include "tools/common/stats.h"

namespace dfp::bench {

// The phases of a report, in report order: "plan", then every line of
// include/dfp/phases.inc (a per-call phase and its "_sum").
inline constexpr const char* kPhases[] = {
    "plan",
#define DFP_PLAN_PHASE(name, what) #name,
#define DFP_CALL_PHASE(name, what) #name, #name "_sum",
#include <dfp/phases.inc>
};
// What each of kPhases measures, and whether it has one sample per
// denoiser call (else one per plan).
struct PhaseInfo {
  const char* name;
  const char* what;
  bool per_call;
};
inline constexpr PhaseInfo kPhaseInfo[] = {
    {"plan", "wall time of Planner::plan as the caller sees it (deadline misses count this)", false},
#define DFP_PLAN_PHASE(name, what) {#name, what, false},
#define DFP_CALL_PHASE(name, what) {#name, what, true}, {#name "_sum", "the sum of one plan's " #name " calls", false},
#include <dfp/phases.inc>
};
// "plan, normalise, ..." for messages.
std::string phase_list();
bool known_phase(const std::string& name);

using Stats = stats::Summary;

struct Phase {
  std::string name;
  std::vector<double> samples_ms;
  double gflop = 0;  // work per sample; 0: not counted
};
// gflop / p50 / peak_gflops; 0 when either is not known.
double peak_fraction(const Phase& p, double peak_gflops);

struct SceneRun {
  std::string name;
  std::vector<Phase> phases;  // kPhases order
  long deadline_misses = -1;  // -1: no deadline given
  // Plans per block in run order (sums to the plan count), when the run was
  // made in blocks (interleaved A/B); empty: one run, no block structure.
  std::vector<long> blocks;
  const Phase* find(const std::string& phase) const;
  Phase* find(const std::string& phase);
  // Number of plans: the samples of "plan" (or of the first phase).
  std::size_t plans() const;
  // Appends `more`'s samples phase by phase (same phases) as one more block.
  void append_block(const SceneRun& more);
};

struct Meta {
  std::string tool = "dfp-bench", commit = "unknown", signature, architecture, model, cpu = "unknown", isa,
              pinning = "not pinned", date;
  int threads = 0;
  long runs = 0, warmup = 0;
  int steps = 0;
  std::uint64_t seed = 0;
  double deadline_ms = 0;  // 0: none
  // Interleaved A/B: the run's id (the same in both sides' reports), this
  // side, and the block order. Empty id: not interleaved.
  std::string interleave_id, interleave_side, interleave_order;
  std::string kernels;         // Planner::kernel_path(); empty: not recorded
  // Model::precision() ("fp32", "bf16", "fp16", "encoder=bf16,decoder=fp32")
  // and, with bf16 / fp16 layers, the path of their GEMMs
  // (Model::bf16_path(), Model::fp16_path()).
  std::string precision = "fp32", bf16_path = "none", fp16_path = "none";
  double fma_peak_gflops = 0;  // the in-run FMA peak for `threads`; 0: not probed
  // The in-run VDPBF16PS peak for `threads`, probed for a bf16 model whose GEMMs
  // run on avx512bf16; 0: not probed. peak_fraction is against it then.
  double bf16_peak_gflops = 0;
  double plan_peak_gflops() const { return bf16_peak_gflops > 0 ? bf16_peak_gflops : fma_peak_gflops; }
  // meta.peak: what peak_fraction is against ("fp32 fma", "bf16 vdpbf16ps"; "none").
  const char* peak_name() const {
    return bf16_peak_gflops > 0 ? "bf16 vdpbf16ps" : fma_peak_gflops > 0 ? "fp32 fma" : "none";
  }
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

// Plans slower than deadline_ms among the "plan" samples of `s`.
long count_misses(const SceneRun& s, double deadline_ms);

// Facts about this build and machine.
std::string build_commit();  // baked at configure time, "unknown" outside git
std::string cpu_model();     // first "model name" of /proc/cpuinfo (aarch64: CPU implementer and part), or "unknown"
std::string cpu_model(const std::string& cpuinfo_text);
std::string utc_now();       // "2026-12-12T08:00:00Z"

// "pinned to CPUs 0,1" or "not pinned" (Planner::cores()).
std::string pinning_of(const Planner& planner);

// Reports.
nlohmann::json meta_json(const Meta& m);
Meta meta_from_json(const nlohmann::json& m, const std::string& what);
nlohmann::json to_json(const Report& r);
// The phases of one scene, {"<phase>": {"samples_ms": [...], ...}};
// peak_fraction per counted phase when peak_gflops > 0.
nlohmann::json phases_json(const SceneRun& s, double peak_gflops = 0);
// Throws dfp::Error naming the file, the scene, the phase and the field
// when a field is missing or mistyped, a phase has no samples, a sample is
// negative or not finite, or the blocks do not add up (`what` names the file).
Report from_json(const nlohmann::json& j, const std::string& what = "report");
SceneRun scene_from_json(const nlohmann::json& phases, const std::string& name, const std::string& what);
void save_json(const Report& r, const std::string& path);
Report load_json(const std::string& path);
// One row per (scene, phase) with the meta on every row; header:
// scene,phase,samples,min_ms,p50_ms,p90_ms,p99_ms,max_ms,mean_ms,stddev_ms,deadline_ms,deadline_misses,
// commit,signature,cpu,isa,threads,pinning,date
std::string to_csv(const Report& r);
extern const char* const kCsvHeader;
// The readable table.
std::string table(const Report& r);
// "commit ...  date ...\nmodel ...\ncpu ... isa ... threads ...\n".
std::string meta_lines(const Meta& m);
// printf into a std::string.
std::string format(const char* fmt, double v);

// What the latency picture shows above the panels when it is a comparison.
struct SvgVerdict {
  bool regression = false;
  std::string text;  // "no regression" or "REGRESSION: worst-case plan p99 +103%"
};
// The latency distribution per phase (a percentile plot per phase: x the
// percentile, y milliseconds), one line per scene; with `base`, its lines
// dashed under the head's; with `verdict`, the verdict in its colour; a
// deadline (deadline_ms > 0, else the head's meta.deadline_ms) as a
// horizontal line in the "plan" panel.
std::string latency_svg(const Report& head, const Report* base = nullptr, const SvgVerdict* verdict = nullptr,
                        double deadline_ms = 0);

}  // namespace dfp::bench
