// Timing plans for dfp-bench: one side in this process, a side served to
// a coordinating dfp-bench over a pipe (--serve), and two sides interleaved
// in blocks (--ab), each a child process, so that two builds, two model
// files or one build against itself (A/A) run in the same minutes.
#pragma once

#include <cstdint>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <dfp/planner.h>
#include "tools/common/progress.h"
#include "tools/dfp-bench/bench_lib.h"

namespace dfp::bench {

// What defines one side's plans.
struct RunOptions {
  std::string model;
  std::vector<std::string> scenes;  // .npz files, in order
  bool worst_case = true;           // Scene::worst_case first
  int threads = 2;
  bool pin = true;
  std::vector<int> cores;
  std::optional<int> steps;
  std::optional<float> cfg_weight;
  std::uint64_t seed = 0;
  KernelPath kernels = KernelPath::automatic;  // --kernels generic|generated
  std::vector<std::string> guides;             // --guide SPEC, in order (docs/guidance.md)
  int candidates = 0;                          // --candidates K: each timed "plan" is plan_candidates(K)
  // The same as dfp-bench flags, for a child: "--model", m, "--threads", ...
  std::vector<std::string> flags() const;
};

// A planner and its scenes, ready to time.
class Bench {
 public:
  explicit Bench(const RunOptions& o);
  ~Bench();
  // The facts of this side (runs, warm-up and deadline left to the caller),
  // with the FMA peak of probe_peak() (0 before it).
  Meta meta() const;
  // Probes the FMA peak of the planner's ISA path on its CPUs and thread
  // count (bench/kernels/fma-peak-probes.h); the caller makes sure nothing
  // else of its own runs meanwhile (--ab probes one side at a time).
  double probe_peak();
  const std::vector<std::string>& scene_names() const { return names_; }
  void warmup(std::size_t scene, long plans);
  // `plans` timed plans of one scene.
  SceneRun run(std::size_t scene, long plans, double deadline_ms, cli::Progress* progress = nullptr,
               long* done = nullptr);

 private:
  RunOptions o_;
  std::shared_ptr<const Model> model_;
  std::unique_ptr<Planner> planner_;
  std::vector<Scene> scenes_;
  std::vector<std::string> names_;
  PlanOptions opt_;
  double peak_gflops_ = 0;
  double bf16_peak_gflops_ = 0;  // probe_peak() for a bf16 model on avx512bf16
  PhaseTimes times_;
  Plan plan_;
  std::vector<std::unique_ptr<Guidance>> guides_;
  Candidates cands_;
  void plan_once(const Scene& s);
};

// dfp-bench --serve: builds a Bench from `o`, writes a hello line and then
// answers the coordinator's commands on `in`, one JSON line each, until
// end of input. Returns the exit status. Protocol (docs/benchmarking.md):
//   -> {"meta": {...}, "scenes": ["worst-case", ...], "commands": ["warmup", "run", "peak"]}
//   <- "peak 0 1"     -> {"fma_peak_gflops": 412.3}   (only to a side whose hello lists it)
//   <- "warmup S N"   -> {"ok": true}
//   <- "run S N"      -> {"samples": {"plan": [...], "normalise": [...], ...}}
//   on failure        -> {"error": "..."} and exit status 2
int serve(const RunOptions& o, std::FILE* in, std::FILE* out);

// One side of an interleaved run: the dfp-bench executable that runs it
// and its plans.
struct Side {
  std::string bin;  // a dfp-bench that knows --serve
  RunOptions run;
};

struct InterleaveOptions {
  long rounds = 20;      // base/head block pairs per scene
  long block_runs = 10;  // timed plans per block
  long warmup = 10;      // untimed plans per side and scene before the first block
  double deadline_ms = 0;
};

// Starts both sides as child processes (`bin --serve ...`), warms each up,
// then runs `rounds` rounds per scene, each one block of base and one of
// head, alternating which goes first (ABBA, so a drift within a round
// biases neither). Returns the base and the head report, their blocks
// recorded and their meta marked with one interleave id. Throws dfp::Error
// naming the side when a child fails.
std::pair<Report, Report> run_interleaved(const Side& base, const Side& head, const InterleaveOptions& o);

}  // namespace dfp::bench
