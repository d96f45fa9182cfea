// dfp-bench: the latency distribution of a model's plans, per phase and
// whole, as a table, JSON, CSV and SVG; and the regression gate against a
// stored baseline. The statistics and formats live in bench_lib.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "kernels/kernels.h"
#include "model/io/error.h"
#include "runtime/planner.h"
#include "tools/common/cli.h"
#include "tools/dfp-bench/bench_lib.h"

namespace {

const char* kUsage = R"(usage: dfp-bench --model model.dfp [--scene scene.npz ...] [options]
       dfp-bench --report head.json --compare base.json [--threshold 5%] [--svg out.svg]

Runs W warm-up plans, then N timed plans, of every scene: the worst case
(every slot valid, Scene::worst_case) and each --scene given (repeatable).
  --runs N            timed plans per scene (default 100)
  --warmup W          untimed plans first (default 10)
  --threads T         planner threads (default 2)
  --cores 0,1         CPUs to pin the threads to (default: the first T allowed)
  --no-pin            do not pin the planner threads
  --no-worst-case     only the --scene files
  --deadline-ms X     count plans slower than X ms
  --steps K --w W --seed S   sampler overrides (default: the model's)
  --json out.json     every sample and the summary (schema in docs/benchmarking.md)
  --csv out.csv       one row per scene and phase
  --svg out.svg       percentile plot per phase (with --compare: base dashed)
  --quiet             no table on stdout
Regression gate:
  --compare base.json compare with a stored report; side-by-side table
  --threshold 5%      a phase regressed when the lower bound of the bootstrap
                      interval of median(head)/median(base) exceeds 1 + threshold
  --confidence 0.95 --resamples 2000 --min-delta-ms 0   (the interval, and an
                      absolute floor below which a difference never fails)
  --gate plan,encoder only these phases can fail the gate (default: all); the
                      others are still compared and shown
  --report head.json  compare this stored report instead of running
Exit status: 0 ok, 1 a phase regressed, 2 usage or other error.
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

std::vector<int> int_list(const std::string& s, const char* option) {
  std::vector<int> v;
  std::size_t i = 0;
  while (i < s.size()) {
    std::size_t j = s.find(',', i);
    if (j == std::string::npos) j = s.size();
    const std::string item = s.substr(i, j - i);
    v.push_back(int(dfp::cli::parse_integer(item, std::string("option --") + option + " (CPU numbers like 0,1)", 0, 1023)));
    i = j + 1;
  }
  return v;
}

// "a,b" -> {"a", "b"}.
std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> v;
  std::size_t i = 0;
  while (i <= s.size()) {
    std::size_t j = s.find(',', i);
    if (j == std::string::npos) j = s.size();
    if (j > i) v.push_back(s.substr(i, j - i));
    i = j + 1;
  }
  return v;
}

// "5%", "5" -> 0.05.
double percent(const std::string& s) {
  std::string t = s;
  if (!t.empty() && t.back() == '%') t.pop_back();
  return dfp::cli::parse_number(t, "option --threshold (a percentage like 5%)", 0, 1000) / 100;
}

std::string base_name(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

class Progress {
 public:
  explicit Progress(long total) : total_(total), on_(isatty(fileno(stderr)) != 0) {}
  void update(const std::string& label, long done) {
    if (!on_ || total_ <= 0) return;
    const int pct = int(100 * done / total_);
    if (pct == last_ && done != total_) return;
    last_ = pct;
    const int width = 30, fill = int(width * done / total_);
    std::fprintf(stderr, "\r%-16.16s [%s%s] %3d%% %ld/%ld", label.c_str(), std::string(std::size_t(fill), '#').c_str(),
                 std::string(std::size_t(width - fill), '-').c_str(), pct, done, total_);
    std::fflush(stderr);
  }
  void done() {
    if (on_) std::fprintf(stderr, "\r%*s\r", 80, "");
  }

 private:
  long total_;
  bool on_;
  int last_ = -1;
};

}  // namespace

int main(int argc, char** argv) {
  namespace bench = dfp::bench;
  try {
    dfp::cli::Args a(argc, argv, {"help", "no-worst-case", "no-pin", "quiet"});
    if (a.has("help") || argc == 1) {
      std::cout << kUsage;
      return a.has("help") ? 0 : 2;
    }
    a.only({"help", "model", "scene", "no-worst-case", "runs", "warmup", "threads", "cores", "no-pin", "deadline-ms",
            "steps", "w", "seed", "json", "csv", "svg", "quiet", "compare", "threshold", "confidence", "resamples",
            "min-delta-ms", "report", "gate"});
    if (!a.positional().empty()) throw std::invalid_argument("unexpected argument '" + a.positional()[0] + "'");
    bench::CompareOptions co;
    co.threshold = percent(a.get("threshold", "5%"));
    co.confidence = a.number("confidence", 0.95, 0, 1);
    co.resamples = int(a.integer("resamples", 2000, 1, 1000000));
    co.min_delta_ms = a.number("min-delta-ms", 0, 0, 1e6);
    if (a.has("gate")) {
      for (const std::string& g : split(a.get("gate"))) {
        if (std::find(std::begin(bench::kPhases), std::end(bench::kPhases), g) == std::end(bench::kPhases))
          throw std::invalid_argument("--gate: unknown phase '" + g + "' (phases: plan, normalise, encoder, caches, denoiser, denoiser_sum, solver, stitch)");
        co.gate.push_back(g);
      }
    }
    if (!(co.confidence > 0 && co.confidence < 1)) throw std::invalid_argument("--confidence must be in (0, 1)");
    if (co.resamples < 1) throw std::invalid_argument("--resamples must be at least 1");

    bench::Report report;
    if (a.has("report")) {
      if (a.has("model")) throw std::invalid_argument("--report and --model exclude each other");
      report = bench::load_json(a.get("report"));
    } else {
      if (!a.has("model")) throw std::invalid_argument("missing --model (or --report)");
      const long runs = a.integer("runs", 100, 1, 10000000), warmup = a.integer("warmup", 10, 0, 10000000);
      if (runs < 1 || warmup < 0) throw std::invalid_argument("--runs must be >= 1 and --warmup >= 0");
      const double deadline = a.number("deadline-ms", 0, 0, 1e6);
      if (deadline < 0) throw std::invalid_argument("--deadline-ms must be positive");

      auto model = dfp::Model::load(a.get("model"));
      const dfp::Config& c = model->config();
      std::vector<std::pair<std::string, dfp::Scene>> scenes;
      if (!a.has("no-worst-case")) scenes.emplace_back("worst-case", dfp::Scene::worst_case(c));
      for (const auto& path : scene_args(argc, argv)) {
        std::string name = base_name(path);
        for (const auto& [n, s] : scenes)
          if (n == name) name += '#' + std::to_string(scenes.size());
        scenes.emplace_back(name, dfp::Scene::from_npz(path, c));
      }
      if (scenes.empty()) throw std::invalid_argument("no scene: --no-worst-case needs at least one --scene");

      dfp::PlannerOptions po;
      po.threads = int(a.integer("threads", 2, 1, 64));
      po.pin = !a.has("no-pin");
      po.pin_caller = po.pin;  // the measuring thread too, as the stored baselines ran
      if (a.has("cores")) po.cores = int_list(a.get("cores"), "cores");
      dfp::Planner planner(model, po);

      dfp::PlanOptions opt;
      opt.seed = std::uint64_t(a.integer("seed", 0, 0, dfp::cli::kMaxSeed));
      if (a.has("steps")) opt.steps = int(a.integer("steps", 10, 1, 1000));
      if (a.has("w")) opt.cfg_weight = float(a.number("w", 0, -dfp::cli::kFloatMax, dfp::cli::kFloatMax));
      dfp::PhaseTimes times;
      opt.profile = &times;

      bench::Meta& m = report.meta;
      m.commit = bench::build_commit();
      m.signature = c.signature();
      m.architecture = dfp::arch_name(c.arch);
      m.model = a.get("model");
      m.cpu = bench::cpu_model();
      m.isa = dfp::kernels::isa_name(dfp::kernels::active_isa());
      m.threads = planner.threads();
      m.pinning = bench::pinning_of(planner);
      m.date = bench::utc_now();
      m.runs = runs;
      m.warmup = warmup;
      m.steps = opt.steps.value_or(c.sampler.steps);
      m.seed = opt.seed;
      m.deadline_ms = deadline;

      Progress progress(long(scenes.size()) * (runs + warmup));
      long done = 0;
      dfp::Plan plan;
      for (const auto& [name, scene] : scenes) {
        for (long i = 0; i < warmup; ++i) {
          planner.plan(scene, opt, plan);
          progress.update(name, ++done);
        }
        bench::Recorder rec(name, runs, m.steps + 1);
        for (long i = 0; i < runs; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          planner.plan(scene, opt, plan);
          const auto t1 = std::chrono::steady_clock::now();
          rec.add(times, std::chrono::duration<double, std::milli>(t1 - t0).count());
          progress.update(name, ++done);
        }
        report.scenes.push_back(rec.finish(deadline));
      }
      progress.done();
    }

    if (!a.has("quiet") && !a.has("report")) std::cout << bench::table(report);
    if (a.has("json")) bench::save_json(report, a.get("json"));
    if (a.has("csv")) {
      std::ofstream f(a.get("csv"));
      f << bench::to_csv(report);
      if (!f) throw dfp::Error(a.get("csv") + ": write failed");
    }
    int status = 0;
    bench::Report base;
    if (a.has("compare")) {
      base = bench::load_json(a.get("compare"));
      const bench::Comparison cmp = bench::compare(base, report, co);
      std::cout << (a.has("quiet") || a.has("report") ? "" : "\n") << bench::compare_table(cmp, base, report, co);
      status = cmp.regression() ? 1 : 0;
    } else if (a.has("report")) {
      std::cout << bench::table(report);
    }
    if (a.has("svg")) {
      std::ofstream f(a.get("svg"));
      f << bench::latency_svg(report, a.has("compare") ? &base : nullptr);
      if (!f) throw dfp::Error(a.get("svg") + ": write failed");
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
