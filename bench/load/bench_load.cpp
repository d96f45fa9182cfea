// bench_load: what loading a model file costs, and how much of it is the
// integrity checks (the weights checksum and the finiteness/range scan of
// every weight, docs/reliability.md). For a model of each size it times, in
// interleaved rounds, a whole ModelFile::open (mmap of a warm file, verify,
// every check), ModelFile::from_bytes (the same on a copy) and Model::load
// (open, then the runtime packs the weights for its kernels), then the two
// checks alone over the same weights, and prints medians.
//
//   bench_load [--rounds N] [--dir DIR]     (default 31 rounds, DIR /tmp)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "model/format.h"
#include "model/model_file.h"
#include "model/values.h"
#include "model/weights_hash.h"
#include <dfp/planner.h>
#include "tools/common/cli.h"

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  try {
    dfp::cli::Args a(argc, argv, {});
    a.only({"rounds", "dir"});
    const int rounds = int(a.integer("rounds", 31, 1, 100000));
    const std::string dir = a.get("dir", "/tmp");
    struct Size {
      const char* name;
      dfp::Config c;
    };
    std::vector<Size> sizes;
    sizes.push_back({"DFP default (D192, 3+3 blocks)", dfp::Config{}});
    dfp::Config dp;
    dp.arch = dfp::Arch::dp;
    sizes.push_back({"DP default (D192, 3+3 blocks)", dp});
    dfp::Config big;
    big.hidden_dim = 512, big.num_heads = 8, big.encoder_depth = 4, big.decoder_depth = 6;
    sizes.push_back({"DFP D512, 4+6 blocks", big});
    std::printf("%-32s %7s %9s %9s %9s %9s %9s %7s %7s\n", "model", "MB", "open ms", "bytes ms", "Model ms", "xxh3 ms",
                "values ms", "/open", "/Model");
    for (auto& s : sizes) {
      dfp::set_default_normalizers(s.c);
      const auto bytes = dfp::build_model_file(s.c, dfp::random_weights(s.c, 1), "bench_load");
      const std::string path = dir + "/bench_load.dfp";
      dfp::write_model_file(path, bytes);
      std::vector<double> open_ms, bytes_ms, model_ms, hash_ms, values_ms;
      for (int r = 0; r < rounds; ++r) {
        auto t0 = Clock::now();
        auto f = dfp::ModelFile::open(path);
        open_ms.push_back(ms_since(t0));
        t0 = Clock::now();
        auto g = dfp::ModelFile::from_bytes(bytes.data(), bytes.size(), "m.dfp");
        bytes_ms.push_back(ms_since(t0));
        t0 = Clock::now();
        auto m = dfp::Model::load(path);
        model_ms.push_back(ms_since(t0));
        t0 = Clock::now();
        dfp::WeightsHash h;
        for (const auto& t : f->tensors()) h.add(t.data, t.bytes);
        volatile std::uint64_t sink = h.digest();
        (void)sink;
        hash_ms.push_back(ms_since(t0));
        t0 = Clock::now();
        for (const auto& t : f->tensors()) dfp::check_values(t.data, t.bytes / 4, dfp::kMaxAbsWeight, "t");
        values_ms.push_back(ms_since(t0));
      }
      const double o = median(open_ms), b = median(bytes_ms), m = median(model_ms), h = median(hash_ms),
                   v = median(values_ms);
      std::printf("%-32s %7.1f %9.3f %9.3f %9.3f %9.3f %9.3f %6.0f%% %6.0f%%\n", s.name, double(bytes.size()) / 1e6, o, b,
                  m, h, v, 100.0 * (h + v) / o, 100.0 * (h + v) / m);
      std::remove(path.c_str());
    }
    std::printf("(medians of %d interleaved rounds; the last two columns: (xxh3 + values) / open, / Model::load)\n",
                rounds);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_load: %s\n", e.what());
    return 1;
  }
}
