// dfp-bench: the latency distribution of a model's plans, per phase and
// whole, as a table, JSON, CSV and SVG; the regression gate against a
// stored baseline or, interleaved in the same minutes, against another
// build or model file. Reports live in bench_lib, the gate in gate, the
// running of plans in runner.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include <dfp/error.h>
#include "tools/common/cli.h"
#include "tools/dfp-bench/bench_lib.h"
#include "tools/dfp-bench/gate.h"
#include "tools/dfp-bench/runner.h"

namespace {

const char* kUsage = R"(usage: dfp-bench --model model.dfp [--scene scene.npz ...] [options]
       dfp-bench --ab --model head.dfp [--base-model base.dfp] [--base-bin other/dfp-bench] [options]
       dfp-bench --report head.json --compare base.json [gate options]

Runs W warm-up plans, then N timed plans, of every scene: the worst case
(every slot valid, Scene::worst_case) and each --scene given (repeatable).
  --runs N            timed plans per scene (default 100; with --ab per side)
  --warmup W          untimed plans first (default 10)
  --threads T         planner threads (default 2)
  --cores 0,1         CPUs to pin the threads to (default: the first T allowed)
  --no-pin            do not pin the planner threads
  --no-worst-case     only the --scene files
  --deadline-ms X     count plans slower than X ms (and gate on them)
  --steps K --w W --seed S   sampler overrides (default: the model's)
  --kernels K         generated | generic | auto (default auto: the generated
                      set when this build has one for the model)
  --guide SPEC        plan with this guidance (repeatable; docs/guidance.md): its cost is the guidance phase
  --candidates K      time plan_candidates(K) (one encoding; DFP, DP: the K candidates decoded together,
                      denoiser call k is their call k; Flow Planner: one after another, each phase
                      summed over the candidates) as each "plan"
  --json out.json     every sample and the summary (schema in docs/benchmarking.md)
  --csv out.csv       one row per scene and phase
  --svg out.svg       percentile plot per phase (comparing: base dashed, the verdict)
  --quiet             no table on stdout
  --list-phases       print the phases and what each measures
Interleaved A/B (base and head in the same minutes; no --base-*: A/A, the noise floor):
  --ab                run base and head alternately, one block each, and compare
  --base-model F      the base side's model file (default: --model)
  --base-bin F        the base side's dfp-bench, another build (default: this one)
  --base-kernels K    the base side's --kernels (generic vs generated in one run)
  --base-candidates K the base side's --candidates (0: one plan; K candidates against one plan in one run)
  --base-no-guide     the base side plans without the --guide list (a guidance's cost in one run)
  --head-bin F        the head side's dfp-bench (default: this one)
  --block-runs K      timed plans per block (default 10; --runs / K rounds)
  --base-json F       write the base side's report too (--json is the head's)
Regression gate (--compare base.json, or --ab):
  --gate ITEMS        what can fail: "plan:p50,p99=15%,misses,encoder" (a phase
                      alone: its defaults). Default: every phase's p50; plan's
                      p50, p90, p99 and, with a deadline, misses
  --threshold 5%      allowed slow-down of a p50 (the lower bound of its
                      interval of head/base must exceed 1 + threshold)
  --tail-threshold 10%   the same for higher quantiles (p90, p99)
  --misses-threshold 1%  allowed rise of the share of plans over the deadline
                      (percentage points)
  --confidence 0.95 --resamples 2000 --min-delta-ms 0.01   (the intervals, and an
                      absolute floor below which a difference never fails)
  --allow-mismatch    compare reports of different models or ISA paths
  --verdict-json F    the verdict per check, for CI (docs/benchmarking.md)
  --markdown F        the verdict as a Markdown summary a CI job can post
  --report head.json  compare this stored report instead of running
Exit status: 0 ok, 1 a gated check regressed, 2 usage or other error, 3 inconclusive (no
regression, but a gated check's threshold is below its A/A noise and its interval reaches
past the threshold: this run cannot tell; more --runs or a quieter machine).
A progress bar goes to stderr when it is a terminal.
DFP_ISA=<path> forces an ISA path (a name this CPU lacks is refused with the list of those it has).
)";

// Every "--scene X" / "--scene=X" in order (cli::Args keeps only the last).
std::vector<std::string> scene_args(int argc, char** argv) {
  std::vector<std::string> v;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--scene" && i + 1 < argc)
      v.push_back(argv[++i]);
    else if (a.rfind("--scene=", 0) == 0)
      v.push_back(a.substr(8));
  }
  return v;
}

dfp::KernelPath kernel_path(const std::string& v, const char* option) {
  if (v == "auto") return dfp::KernelPath::automatic;
  if (v == "generic") return dfp::KernelPath::generic;
  if (v == "generated") return dfp::KernelPath::generated;
  throw std::invalid_argument(std::string("option --") + option + " '" + v + "': expected generated, generic or auto");
}

dfp::bench::RunOptions run_options(const dfp::cli::Args& a, int argc, char** argv) {
  dfp::bench::RunOptions r;
  r.model = a.get("model");
  r.scenes = scene_args(argc, argv);
  r.worst_case = !a.has("no-worst-case");
  r.threads = int(a.integer("threads", 2, 1, 64));
  r.pin = !a.has("no-pin");
  if (a.has("cores")) r.cores = dfp::cli::parse_cpu_list(a.get("cores"), "option --cores");
  r.seed = std::uint64_t(a.integer("seed", 0, 0, dfp::cli::kMaxSeed));
  if (a.has("steps")) r.steps = int(a.integer("steps", 10, 1, 1000));
  if (a.has("w")) r.cfg_weight = float(a.number("w", 0, -dfp::cli::kFloatMax, dfp::cli::kFloatMax));
  r.kernels = kernel_path(a.get("kernels", "auto"), "kernels");
  r.guides = a.values("guide");
  for (const auto& g : r.guides) {
    try {
      (void)dfp::make_guidance(g);
    } catch (const dfp::Error& e) {
      throw std::invalid_argument(std::string("option --guide: ") + e.what());
    }
  }
  r.candidates = int(a.integer("candidates", 0, 1, dfp::kMaxCandidates));
  if (!r.worst_case && r.scenes.empty())
    throw std::invalid_argument("no scene: --no-worst-case needs at least one --scene");
  return r;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  if (!f) throw dfp::Error(path + ": write failed");
}

// This executable, for the children of --ab.
std::string self_path(const char* argv0) {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  return n > 0 ? std::string(buf, std::size_t(n)) : std::string(argv0);
}

}  // namespace

int main(int argc, char** argv) {
  namespace bench = dfp::bench;
  try {
    dfp::cli::Args a(argc, argv,
                     {"help", "no-worst-case", "no-pin", "quiet", "ab", "serve", "allow-mismatch", "list-phases",
                      "base-no-guide"});
    if (a.has("help") || argc == 1) {
      std::cout << kUsage;
      return a.has("help") ? 0 : 2;
    }
    a.only({"help", "model", "scene", "no-worst-case", "runs", "warmup", "threads", "cores", "no-pin", "deadline-ms",
            "steps", "w", "seed", "json", "csv", "svg", "quiet", "compare", "threshold", "tail-threshold",
            "misses-threshold", "confidence", "resamples", "min-delta-ms", "report", "gate", "ab", "base-model",
            "base-bin", "head-bin", "block-runs", "base-json", "serve", "allow-mismatch", "verdict-json", "markdown",
            "list-phases", "kernels", "base-kernels", "base-candidates", "base-no-guide", "guide", "candidates"});
    if (!a.positional().empty()) throw std::invalid_argument("unexpected argument '" + a.positional()[0] + "'");
    if (a.has("list-phases")) {
      for (const auto& p : bench::kPhaseInfo)
        std::printf("%-13s one sample per %-5s %s\n", p.name, p.per_call ? "call" : "plan", p.what);
      return 0;
    }
    if (a.has("serve")) {  // a child of --ab: commands on stdin, answers on stdout
      if (!a.has("model")) throw std::invalid_argument("--serve needs --model");
      return bench::serve(run_options(a, argc, argv), stdin, stdout);
    }

    bench::CompareOptions co;
    co.defaults.threshold = bench::parse_threshold(a.get("threshold", "5%"), "option --threshold");
    co.defaults.tail_threshold = bench::parse_threshold(a.get("tail-threshold", "10%"), "option --tail-threshold");
    co.defaults.misses_threshold =
        bench::parse_threshold(a.get("misses-threshold", "1%"), "option --misses-threshold");
    co.confidence = a.number("confidence", 0.95, 0.5, 0.9999);
    co.resamples = int(a.integer("resamples", 2000, 1, 1000000));
    co.min_delta_ms = a.number("min-delta-ms", co.min_delta_ms, 0, 1e6);
    co.allow_mismatch = a.has("allow-mismatch");
    const double deadline = a.number("deadline-ms", 0, 0, 1e6);
    co.deadline_ms = deadline;
    if (a.has("gate")) {
      co.gate = bench::parse_gate(a.get("gate"), co.defaults);
      co.gate_given = true;
    }
    const bool ab = a.has("ab");
    for (const char* f : {"base-model", "base-bin", "head-bin", "block-runs", "base-json", "base-kernels",
                          "base-candidates", "base-no-guide"})
      if (a.has(f) && !ab) throw std::invalid_argument(std::string("--") + f + " needs --ab");
    if (ab && (a.has("compare") || a.has("report")))
      throw std::invalid_argument("--ab compares its own two sides: no --compare or --report");
    const long runs = a.integer("runs", 100, 1, 10000000), warmup = a.integer("warmup", 10, 0, 10000000);

    bench::Report report, base;
    bool have_base = false;
    if (a.has("report")) {
      if (a.has("model")) throw std::invalid_argument("--report and --model exclude each other");
      report = bench::load_json(a.get("report"));
    } else if (ab) {
      if (!a.has("model")) throw std::invalid_argument("missing --model");
      bench::InterleaveOptions io;
      io.block_runs = a.integer("block-runs", 10, 1, 10000000);
      if (runs % io.block_runs != 0 || runs / io.block_runs < 2)
        throw std::invalid_argument("--ab: --runs " + std::to_string(runs) + " must be a multiple of --block-runs " +
                                    std::to_string(io.block_runs) + ", at least 2 blocks");
      io.rounds = runs / io.block_runs;
      io.warmup = warmup;
      io.deadline_ms = deadline;
      const std::string self = self_path(argv[0]);
      bench::Side head{a.get("head-bin", self), run_options(a, argc, argv)};
      bench::Side base_side = {a.get("base-bin", self), head.run};
      base_side.run.model = a.get("base-model", head.run.model);
      if (a.has("base-kernels")) base_side.run.kernels = kernel_path(a.get("base-kernels"), "base-kernels");
      if (a.has("base-candidates")) base_side.run.candidates = int(a.integer("base-candidates", 0, 0, dfp::kMaxCandidates));
      if (a.has("base-no-guide")) base_side.run.guides.clear();
      std::tie(base, report) = bench::run_interleaved(base_side, head, io);
      have_base = true;
      if (a.has("base-json")) bench::save_json(base, a.get("base-json"));
    } else {
      if (!a.has("model")) throw std::invalid_argument("missing --model (or --report)");
      bench::Bench b(run_options(a, argc, argv));
      b.probe_peak();
      report.meta = b.meta();
      report.meta.runs = runs;
      report.meta.warmup = warmup;
      report.meta.deadline_ms = deadline;
      dfp::cli::Progress progress(long(b.scene_names().size()) * (runs + warmup));
      long done = 0;
      for (std::size_t s = 0; s < b.scene_names().size(); ++s) {
        b.warmup(s, warmup);
        progress.update(b.scene_names()[s], done += warmup);
        report.scenes.push_back(b.run(s, runs, deadline, &progress, &done));
      }
      progress.done();
    }

    const bool quiet = a.has("quiet");
    if (!quiet && !a.has("report")) std::cout << bench::table(report);
    if (a.has("json")) bench::save_json(report, a.get("json"));
    if (a.has("csv")) write_text(a.get("csv"), bench::to_csv(report));
    if (a.has("compare")) {
      base = bench::load_json(a.get("compare"));
      have_base = true;
    }
    int status = 0;
    bench::Comparison cmp;
    if (have_base) {
      cmp = bench::compare(base, report, co);
      std::cout << (quiet || a.has("report") ? "" : "\n") << bench::compare_table(cmp, base, report);
      if (a.has("verdict-json")) write_text(a.get("verdict-json"), bench::verdict_json(cmp, base, report).dump(1) + "\n");
      if (a.has("markdown")) write_text(a.get("markdown"), bench::verdict_markdown(cmp, base, report));
      status = cmp.regression() ? 1 : cmp.inconclusive() ? 3 : 0;
    } else {
      if (a.has("verdict-json") || a.has("markdown"))
        throw std::invalid_argument("--verdict-json and --markdown need a comparison (--compare or --ab)");
      if (a.has("report")) std::cout << bench::table(report);
    }
    if (a.has("svg")) {
      const bench::SvgVerdict v = have_base ? bench::svg_verdict(cmp) : bench::SvgVerdict{};
      write_text(a.get("svg"), bench::latency_svg(report, have_base ? &base : nullptr, have_base ? &v : nullptr,
                                                  have_base ? cmp.deadline_ms : deadline));
    }
    return status;
  } catch (const std::invalid_argument& e) {
    std::cerr << "dfp-bench: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dfp-bench: " << e.what() << "\n";
    return 2;
  }
}
