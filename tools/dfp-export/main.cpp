// dfp-export: a PyTorch checkpoint (DFP/DP: args.json + .pth or .safetensors;
// Flow Planner: the run's .hydra/config.yaml + .pth or .safetensors) or
// random weights of any sizes -> a verified .dfp model file. No Python.
#include <cstdio>
#include <iostream>

#include "model/export.h"
#include "model/format.h"
#include "model/fp_config.h"
#include <dfp/error.h>
#include "model/model_file.h"
#include "tools/common/cli.h"

namespace {

// The sizes come from include/dfp/sizes.inc, with their limits.
std::string usage() {
  std::string u = R"(usage:
  dfp-export --args args.json --weights model.pth|model.safetensors -o model.dfp
  dfp-export --config run/.hydra/config.yaml --weights model.pth|model.safetensors [--obs_normalized false] -o model.dfp
  dfp-export --random [--args args.json | --config config.yaml | --arch dfp|dp|fp] [--<size> N ...] [--seed S] -o model.dfp
  any of them [--precision fp32|bf16|fp16|encoder=bf16,decoder=fp32]

--precision stores the linear layers' weights in bf16 or fp16 (rounded to
nearest even), per part or for the whole network, everything else fp32
(default fp32: the file of earlier versions, schema version 1; bf16 writes
version 2, fp16 version 3; a weight past 65504 cannot be fp16: an error).
docs/precision.md says which layers and what it costs.

--config reads a Flow Planner run (FLOW_PLANNER.md; checkpoints of upstream
DiffusionAD/Flow-Planner 2325849: ema_state_dict, else model, keys 'module.'
stripped). --obs_normalized false: a checkpoint trained before upstream
5e8a46e, which saw raw observations (default true).

Sizes (override args.json or the defaults, DP's published configuration):
)";
  char line[160];
  for (const dfp::SizeField& f : dfp::size_fields()) {
    std::snprintf(line, sizeof line, "  --%-24s %d .. %d, default %d%s\n", f.name, f.min, f.max, f.dflt,
                  f.arch == dfp::SizeArch::dfp      ? " (DFP)"
                  : f.arch == dfp::SizeArch::dp     ? " (DP)"
                  : f.arch == dfp::SizeArch::fp     ? " (FP)"
                  : f.arch == dfp::SizeArch::dfp_dp ? " (DFP, DP)"
                                                    : "");
    u += line;
  }
  std::snprintf(line, sizeof line, "  --%-24s 1 .. %d, default 10\n", "diffusion_steps", dfp::kMaxSteps);
  u += line;
  u += "Random weights plan nonsense trajectories: they are for timing and testing\n"
       "(a trained demo checkpoint, synthetic scenes, not a driving model: examples/models/dfp_demo/).\n";
  return u;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    dfp::cli::Args a(argc, argv, {"random", "help"});
    if (a.has("help") || argc == 1) {
      std::cout << usage();
      return a.has("help") ? 0 : 2;
    }
    const std::string out = a.has("o") ? a.get("o") : a.get("output");
    if (out.empty()) throw std::invalid_argument("missing -o model.dfp");
    dfp::Config c;
    dfp::Weights w;
    std::string producer = "dfp-export 1 ";
    std::vector<std::string> ignored;
    // --obs_normalized true|false (Flow Planner's raw-observation switch).
    dfp::FpConfigOptions fp_options;
    if (a.has("obs_normalized")) {
      const std::string v = a.get("obs_normalized");
      if (v != "true" && v != "false")
        throw std::invalid_argument("--obs_normalized: '" + v + "', expected true or false");
      fp_options.obs_normalized = v == "true";
    }
    if (a.has("args") && a.has("config")) throw std::invalid_argument("--args and --config exclude each other");
    if (a.has("random")) {
      if (a.has("weights")) throw std::invalid_argument("--random and --weights exclude each other");
      if (a.has("args")) {
        c = dfp::read_args_json(a.get("args"));
      } else if (a.has("config")) {
        c = dfp::read_fp_config(a.get("config"), fp_options);
      } else {
        const std::string arch = a.get("arch", "dfp");
        if (arch == "dfp" || arch == "dp" || arch == "fp")
          c = dfp::default_config(arch == "dfp" ? dfp::Arch::dfp : arch == "dp" ? dfp::Arch::dp : dfp::Arch::fp);
        else
          throw dfp::Error("--arch: unknown architecture '" + arch + "' (expected 'dfp', 'dp' or 'fp')");
        c.sampler.obs_normalized = fp_options.obs_normalized;
      }
      for (auto& [k, v] : a.all()) {
        if (const dfp::SizeField* f = dfp::find_size(k)) c.*f->member = int(a.integer(k, 0, f->min, f->max));
        else if (k == "diffusion_steps") c.sampler.steps = int(a.integer(k, 0, 1, dfp::kMaxSteps));
        else if (k != "random" && k != "args" && k != "config" && k != "arch" && k != "seed" && k != "o" &&
                 k != "output" && k != "obs_normalized" && k != "precision")
          throw std::invalid_argument("unknown option --" + k);
      }
      if (c.arch == dfp::Arch::dfp) c.chunk_stride = a.has("chunk_stride") ? c.chunk_stride : c.chunk_len;
      if (!a.has("args") && !a.has("config")) dfp::set_default_normalizers(c);
      c.validate();
      const auto seed = std::uint64_t(a.integer("seed", 1, 0, dfp::cli::kMaxSeed));
      w = dfp::random_weights(c, seed);
      producer += "--random --seed " + std::to_string(seed);
    } else {
      a.only({"args", "config", "obs_normalized", "weights", "o", "output", "precision"});
      if ((!a.has("args") && !a.has("config")) || !a.has("weights"))
        throw std::invalid_argument("need --args (DFP, DP) or --config (Flow Planner), and --weights (or --random)");
      if (a.has("obs_normalized") && !a.has("config"))
        throw std::invalid_argument("--obs_normalized is Flow Planner's (with --config)");
      c = a.has("config") ? dfp::read_fp_config(a.get("config"), fp_options) : dfp::read_args_json(a.get("args"));
      const auto sd = dfp::read_checkpoint(a.get("weights"), c);
      w = dfp::weights_from_state_dict(c, sd, a.get("weights"), &ignored);
      producer += "from " + a.get("weights");
    }
    dfp::WriteOptions wo;
    if (a.has("precision")) {
      try {
        wo.precision = dfp::parse_precision(a.get("precision"));
      } catch (const dfp::Error& e) {
        throw std::invalid_argument(e.what());  // a usage error: exit 2 with the usage
      }
      if (wo.precision.any_reduced()) producer += " --precision " + dfp::precision_name(wo.precision);
    }
    auto bytes = dfp::build_model_file(c, w, producer, nullptr, wo);
    // Never write a file the loader would reject.
    dfp::ModelFile::from_bytes(bytes.data(), bytes.size(), out);
    dfp::write_model_file(out, bytes);
    std::cout << "wrote " << out << ": " << dfp::arch_name(c.arch) << " " << c.signature() << ", " << w.size()
              << " tensors, " << bytes.size() << " bytes, precision " << dfp::precision_name(wo.precision) << "\n";
    if (!ignored.empty()) {
      std::cout << "ignored " << ignored.size() << " checkpoint entries the architecture does not use:";
      for (std::size_t i = 0; i < ignored.size() && i < 8; ++i) std::cout << " " << ignored[i];
      std::cout << (ignored.size() > 8 ? " ...\n" : "\n");
    }
    return 0;
  } catch (const std::invalid_argument& e) {
    std::cerr << "dfp-export: " << e.what() << "\n" << usage();
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "dfp-export: " << e.what() << "\n";
    return 1;
  }
}
