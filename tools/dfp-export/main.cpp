// dfp-export: a PyTorch checkpoint (args.json + .pth or .safetensors) or
// random weights of any sizes -> a verified .dfp model file. No Python.
#include <cstdio>
#include <iostream>

#include "model/export.h"
#include "model/format.h"
#include "model/io/error.h"
#include "model/model_file.h"
#include "tools/common/cli.h"

namespace {

// The sizes come from model/sizes.inc, with their limits.
std::string usage() {
  std::string u = R"(usage:
  dfp-export --args args.json --weights model.pth|model.safetensors -o model.dfp
  dfp-export --random [--args args.json | --arch dfp|dp] [--<size> N ...] [--seed S] -o model.dfp

Sizes (override args.json or the defaults, DP's published configuration):
)";
  char line[160];
  for (const dfp::SizeField& f : dfp::size_fields()) {
    std::snprintf(line, sizeof line, "  --%-24s %d .. %d, default %d%s\n", f.name, f.min, f.max, f.dflt,
                  f.arch == dfp::SizeArch::dfp ? " (DFP)" : f.arch == dfp::SizeArch::dp ? " (DP)" : "");
    u += line;
  }
  std::snprintf(line, sizeof line, "  --%-24s 1 .. %d, default 10\n", "diffusion_steps", dfp::kMaxSteps);
  u += line;
  u += "Random weights plan nonsense trajectories: they are for timing and testing.\n";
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
    if (a.has("random")) {
      if (a.has("weights")) throw std::invalid_argument("--random and --weights exclude each other");
      if (a.has("args")) {
        c = dfp::read_args_json(a.get("args"));
      } else {
        const std::string arch = a.get("arch", "dfp");
        if (arch == "dp")
          c.arch = dfp::Arch::dp;
        else if (arch != "dfp")
          throw dfp::Error("--arch: unknown architecture '" + arch + "' (expected 'dfp' or 'dp')");
        if (c.arch == dfp::Arch::dfp) c.predicted_neighbor_num = 0;
      }
      for (auto& [k, v] : a.all()) {
        if (const dfp::SizeField* f = dfp::find_size(k)) c.*f->member = int(a.integer(k, 0, f->min, f->max));
        else if (k == "diffusion_steps") c.sampler.steps = int(a.integer(k, 0, 1, dfp::kMaxSteps));
        else if (k != "random" && k != "args" && k != "arch" && k != "seed" && k != "o" && k != "output")
          throw std::invalid_argument("unknown option --" + k);
      }
      if (c.arch == dfp::Arch::dfp) c.chunk_stride = a.has("chunk_stride") ? c.chunk_stride : c.chunk_len;
      if (!a.has("args")) dfp::set_default_normalizers(c);
      c.validate();
      const auto seed = std::uint64_t(a.integer("seed", 1, 0, dfp::cli::kMaxSeed));
      w = dfp::random_weights(c, seed);
      producer += "--random --seed " + std::to_string(seed);
    } else {
      a.only({"args", "weights", "o", "output"});
      if (!a.has("args") || !a.has("weights")) throw std::invalid_argument("need --args and --weights (or --random)");
      c = dfp::read_args_json(a.get("args"));
      const auto sd = dfp::read_checkpoint(a.get("weights"), c);
      w = dfp::weights_from_state_dict(c, sd, a.get("weights"), &ignored);
      producer += "from " + a.get("weights");
    }
    auto bytes = dfp::build_model_file(c, w, producer);
    // Never write a file the loader would reject.
    dfp::ModelFile::from_bytes(bytes.data(), bytes.size(), out);
    dfp::write_model_file(out, bytes);
    std::cout << "wrote " << out << ": " << dfp::arch_name(c.arch) << " " << c.signature() << ", " << w.size()
              << " tensors, " << bytes.size() << " bytes\n";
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
