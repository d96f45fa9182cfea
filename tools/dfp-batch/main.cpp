// dfp-batch: plans many scenes with one model (an evaluation over a data
// set, a parity check after an export) and writes one JSON Lines record per
// scene; --shard splits the set over the jobs of a job array, --jobs runs
// several one-thread planners for throughput. docs/batch.md.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "kernels/kernels.h"
#include <dfp/error.h>
#include <dfp/planner.h>
#include "tools/common/cli.h"
#include "tools/common/progress.h"
#include "tools/dfp-batch/batch_lib.h"

namespace {

const char* kUsage = R"(usage: dfp-batch --model model.dfp [SCENE.npz | DIR | @LIST]... [options]

Plans every scene and writes one JSON Lines record per scene, in input
order: the trajectory and timings, or the error of a scene that failed to
load or plan (the others go on).
  SCENE.npz           a scene file; DIR: every *.npz in it, sorted by name;
  @LIST, --list LIST  a file with one scene path per line (# comments)
  --worst-case N      also N synthetic worst-case scenes ("worst-case:1" ..)
  --out out.jsonl     the records (default: stdout)
  --shard i/n         plan only the scenes at positions i, i+n, i+2n, ... of
                      the whole list (job i of n; 0 <= i < n)
  --jobs J            J planners of one thread each (default 1)
  --cores 0,1         CPUs for the jobs, job j on the j-th (default: the allowed ones)
  --no-pin            do not pin the jobs
  --seed S --w W --beta B --steps K --sigma-init S   sampler settings (as dfp-plan)
  --summary-json F    scenes, failures, seconds and plans per second
  --quiet             no summary on stderr
Exit status: 0 every scene planned, 1 some scene failed, 2 usage or other error.
A progress bar goes to stderr when it is a terminal.
)";

}  // namespace

int main(int argc, char** argv) {
  namespace batch = dfp::batch;
  try {
    dfp::cli::Args a(argc, argv, {"help", "no-pin", "quiet"});
    if (a.has("help") || argc == 1) {
      std::cout << kUsage;
      return a.has("help") ? 0 : 2;
    }
    a.only({"help", "model", "list", "worst-case", "out", "shard", "jobs", "cores", "no-pin", "seed", "w", "beta",
            "steps", "sigma-init", "summary-json", "quiet"});
    if (!a.has("model")) throw std::invalid_argument("missing --model");

    std::vector<std::string> inputs = a.positional();
    if (a.has("list")) inputs.push_back("@" + a.get("list"));
    std::vector<std::string> scenes = batch::expand_inputs(inputs);
    for (auto& w : batch::worst_case_names(long(a.integer("worst-case", 0, 0, 100000000)))) scenes.push_back(w);
    if (scenes.empty()) throw std::invalid_argument("no scenes: give scene files, directories, @lists or --worst-case N");
    const batch::Shard shard = a.has("shard") ? batch::parse_shard(a.get("shard")) : batch::Shard{};
    const std::vector<std::size_t> positions = batch::shard_positions(scenes.size(), shard);

    batch::Options o;
    o.jobs = int(a.integer("jobs", 1, 1, 256));
    o.pin = !a.has("no-pin");
    if (a.has("cores")) o.cores = dfp::cli::parse_cpu_list(a.get("cores"), "option --cores");
    const double fmax = dfp::cli::kFloatMax;
    o.plan.seed = std::uint64_t(a.integer("seed", 0, 0, dfp::cli::kMaxSeed));
    if (a.has("w")) o.plan.cfg_weight = float(a.number("w", 0, -fmax, fmax));
    if (a.has("beta")) o.plan.history_anneal_beta = float(a.number("beta", 0, -fmax, fmax));
    if (a.has("sigma-init")) o.plan.init_noise_std = float(a.number("sigma-init", 0, 0, fmax));
    if (a.has("steps")) o.plan.steps = int(a.integer("steps", 10, 1, 1000));

    auto model = dfp::Model::load(a.get("model"));
    std::ofstream file;
    if (a.has("out")) {
      file.open(a.get("out"));
      if (!file) throw dfp::Error(a.get("out") + ": cannot write");
    }
    std::ostream& out = a.has("out") ? static_cast<std::ostream&>(file) : std::cout;

    dfp::cli::Progress progress(long(positions.size()));
    const auto result = batch::run(model, scenes, positions, o, out, [&](long done, long, double seconds) {
      char rate[48];
      std::snprintf(rate, sizeof rate, "%.1f plans/s", seconds > 0 ? double(done) / seconds : 0.0);
      progress.update("planning", done, rate);
    });
    progress.done();

    const std::string shard_text = std::to_string(shard.index) + "/" + std::to_string(shard.count);
    if (!a.has("quiet"))
      std::fprintf(stderr, "dfp-batch: %zu of %zu scenes (shard %s): %ld planned, %ld failed; %d jobs x 1 thread, "
                   "%.2f s, %.2f plans/s (%s path)\n",
                   positions.size(), scenes.size(), shard_text.c_str(), result.ok, result.failed, o.jobs,
                   result.seconds, result.plans_per_second(), dfp::kernels::isa_name(dfp::kernels::active_isa()));
    if (a.has("summary-json")) {
      const nlohmann::json s = {{"model", a.get("model")},
                                {"signature", model->config().signature()},
                                {"isa", dfp::kernels::isa_name(dfp::kernels::active_isa())},
                                {"scenes_total", scenes.size()},
                                {"shard", shard_text},
                                {"scenes", positions.size()},
                                {"ok", result.ok},
                                {"failed", result.failed},
                                {"jobs", o.jobs},
                                {"seconds", result.seconds},
                                {"plans_per_second", result.plans_per_second()}};
      std::ofstream f(a.get("summary-json"));
      f << s.dump(1) << "\n";
      if (!f) throw dfp::Error(a.get("summary-json") + ": write failed");
    }
    return result.failed > 0 ? 1 : 0;
  } catch (const std::invalid_argument& e) {
    std::cerr << "dfp-batch: " << e.what() << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dfp-batch: " << e.what() << "\n";
    return 2;
  }
}
