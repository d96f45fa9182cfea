// The kernel sets side by side, block by block, through the one interface
// the executor calls them by (blocks::KernelSet): the generic set and the
// generated set of every ISA path this machine runs, at the default DFP
// size, on 1 and 2 threads; then a whole denoiser call and the encoder
// through the planner on each set.
//
//   bench_codegen --benchmark_min_time=0.5 --benchmark_repetitions=5
//                 --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only=true
//
// Counters: GFLOP/s (2 x the multiply-adds of the block's linear layers and
// attention) and the label of the set.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstring>
#include <random>
#include <stdexcept>

#include "bench/common/denoiser_call.h"
#include "kernels/kernels.h"
#include "model/format.h"
#include "runtime/blocks/blocks.h"
#include "runtime/core/session.h"
#include "runtime/core/kernel_registry.h"
#include "runtime/core/model_access.h"
#include <dfp/planner.h>
#include "runtime/core/team.h"

using namespace dfp;

namespace {

std::shared_ptr<const Model> model_of(Arch arch) {
  static std::shared_ptr<const Model> m[2];
  auto& p = m[arch == Arch::dp];
  if (!p) {
    Config c;
    c.arch = arch;
    if (arch == Arch::dfp) c.predicted_neighbor_num = 0;
    set_default_normalizers(c);
    auto bytes = build_model_file(c, random_weights(c, 1), "bench_codegen");
    p = Model::from_bytes(bytes.data(), bytes.size(), "random");
  }
  return p;
}

std::vector<float> randn(std::size_t n, float s, unsigned seed) {
  std::mt19937 g(seed);
  std::normal_distribution<float> d(0.0f, s);
  std::vector<float> v(n);
  for (auto& x : v) x = d(g);
  return v;
}

// The sets to compare: 0 generic, then the generated sets of the model's
// signature this machine runs, in the registry's order (the build's
// kernel_sets.inc).
const blocks::KernelSet* set_number(const Config& c, int i) {
  if (i == 0) return &blocks::generic_set();
  const gen::Registry r = gen::registry();
  for (int k = 0; k < r.count; ++k) {
    kernels::Isa isa;
    if (c.signature() != r.sets[k]->signature || !kernels::parse_isa(r.sets[k]->isa, &isa) ||
        !kernels::isa_supported(isa))
      continue;
    if (--i == 0) return r.sets[k];
  }
  return nullptr;
}

// Runs `body` with the set (and, for the generic set, the dispatched path
// of the same ISA as the best generated one).
template <class F>
void with_set(benchmark::State& st, const Config& c, F&& body) {
  const blocks::KernelSet* k = set_number(c, int(st.range(0)));
  if (!k) {
    st.SkipWithError("no such kernel set here");
    return;
  }
  body(*k);
  st.SetLabel(k->generator);
}



void flops(benchmark::State& st, double per_iteration) {
  st.counters["GFLOP/s"] =
      benchmark::Counter(per_iteration * 1e-9 * double(st.iterations()), benchmark::Counter::kIsRate);
}

// args: set, threads, branches
void BM_dit_block(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const Config& c = m->config();
  const int D = c.hidden_dim, Nc = c.context_tokens(), N = c.dfp_tokens(), rows = int(st.range(2)) * N;
  Team team(int(st.range(1)), {});
  const blocks::Dims dims = blocks::dims_of(c);
  std::vector<float> h = randn(std::size_t(rows) * D, 1, 1), table = randn(4 * std::size_t(9 * D), 0.3f, 2);
  const std::vector<float> h0 = h, kv = randn(std::size_t(Nc) * 3 * D, 1, 3), gates = randn(std::size_t(rows) * 3 * D, 0.3f, 4);
  std::vector<float> kt(std::size_t(D) * kernels::packed_ld(Nc), 0.0f);
  kernels::transpose(Nc, D, kv.data() + D, 3 * D, kt.data(), kernels::packed_ld(Nc));
  AlignedFloats qkv(std::size_t(rows) * 3 * D), q(std::size_t(rows) * D), o(std::size_t(rows) * D),
      hid(std::size_t(rows) * 4 * D);
  std::vector<int> rowt(static_cast<std::size_t>(rows));
  for (int r = 0; r < rows; ++r) rowt[std::size_t(r)] = std::min(3, r % N);
  PerMember sc(team.size(), std::size_t(std::max(Nc, rows * kernels::packed_ld(Nc))) + 16);
  const blocks::DitCall call{&model_weights(*m).dit[0], &dims, int(st.range(2)), N, rows, h.data(), table.data(),
                             9 * D, rowt.data(), kv.data(), kt.data(), kernels::packed_ld(Nc), nullptr, qkv.data(),
                             q.data(), o.data(), hid.data(), gates.data(), sc.ptrs.data(), &team};
  with_set(st, c, [&](const blocks::KernelSet& k) {
    for (auto _ : st) {
      std::memcpy(h.data(), h0.data(), h0.size() * sizeof(float));  // h stays bounded
      k.dit_block(call);
      benchmark::DoNotOptimize(h.data());
    }
  });
  // in_proj 3D, out D, cross Q D, cross out D, fc1 4D, fc2 4D; attention: self N x N, cross N x Nc.
  flops(st, 2.0 * rows * D * (3.0 * D + D + D + D + 4.0 * D + 4.0 * D) + 4.0 * rows * D * (N + Nc));
}

void BM_final_layer(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const Config& c = m->config();
  const int D = c.hidden_dim, rows = int(st.range(2)) * c.dfp_tokens();
  Team team(int(st.range(1)), {});
  const blocks::Dims dims = blocks::dims_of(c);
  const std::vector<float> h = randn(std::size_t(rows) * D, 1, 1), table = randn(4 * std::size_t(2 * D), 0.3f, 2);
  std::vector<int> rowt(static_cast<std::size_t>(rows), 1);
  AlignedFloats a(std::size_t(rows) * D), hid(std::size_t(rows) * 4 * D), out(std::size_t(rows) * c.token_dim());
  const blocks::FinalCall call{&model_weights(*m).final_layer, &dims, rows, h.data(), table.data(), rowt.data(),
                               a.data(), hid.data(), out.data(), &team};
  with_set(st, c, [&](const blocks::KernelSet& k) {
    for (auto _ : st) {
      k.final_layer(call);
      benchmark::DoNotOptimize(out.data());
    }
  });
  flops(st, 2.0 * rows * 4 * D * (D + c.token_dim()));
}

// The agents' or the lanes' per-item stack over every item (args: set, threads, 0 agents / 1 lanes).
void BM_mixer(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const Config& c = m->config();
  Team team(int(st.range(1)), {});
  const bool lanes = st.range(2) != 0;
  blocks::MixerSizes s;
  s.steps = lanes ? c.lane_len : c.time_len, s.features = lanes ? 8 : 9;
  s.tokens = kMixerTokens, s.channels = kMixerChannels;
  const int items = lanes ? c.lane_num : c.agent_num;
  const rt::MixerEncoder& w = lanes ? model_weights(*m).lanes : model_weights(*m).agents;
  const std::vector<float> feat = randn(std::size_t(items) * s.steps * s.features, 1, 5);
  std::vector<float> pooled(std::size_t(items) * s.channels);
  PerMember sc(team.size(), std::size_t(s.scratch()));
  const blocks::MixerCall call{&w, &s, items, feat.data(), pooled.data(), sc.ptrs.data(), &team};
  with_set(st, c, [&](const blocks::KernelSet& k) {
    for (auto _ : st) {
      (lanes ? k.lanes : k.agents)(call);
      benchmark::DoNotOptimize(pooled.data());
    }
  });
  const double T = s.tokens, C = s.channels, S = s.steps;
  const double per_item = S * C * (s.features + C) + T * C * (S + T) +
                          double(w.blocks.size()) * (2 * T * T * C + 2 * T * C * C);
  flops(st, 2.0 * items * per_item);
}

// One encoder fusion block on Nc = agents + statics + lanes tokens, some keys masked.
void BM_fusion_block(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const Config& c = m->config();
  Team team(int(st.range(1)), {});
  const int D = c.hidden_dim, Nc = c.context_tokens();
  const blocks::Dims dims = blocks::dims_of(c);
  const std::vector<float> x0 = randn(std::size_t(Nc) * D, 1, 6);
  std::vector<float> x = x0;
  AlignedFloats qkv(std::size_t(Nc) * 3 * D), o(std::size_t(Nc) * D), hid(std::size_t(Nc) * 4 * D);
  std::vector<std::uint8_t> mask(std::size_t(Nc), 0);
  for (int j = 1; j < Nc; ++j) mask[std::size_t(j)] = std::uint8_t(j % 5 == 4);
  PerMember sc(team.size(), std::size_t(Nc) + 16);
  const blocks::FusionCall call{&model_weights(*m).fusion[0], &dims, Nc, x.data(), mask.data(), qkv.data(), o.data(),
                                hid.data(), sc.ptrs.data(), &team};
  with_set(st, c, [&](const blocks::KernelSet& k) {
    for (auto _ : st) {
      std::memcpy(x.data(), x0.data(), x0.size() * sizeof(float));  // x stays bounded
      k.fusion_block(call);
      benchmark::DoNotOptimize(x.data());
    }
  });
  flops(st, 2.0 * Nc * D * (3.0 * D + D + 8.0 * D) + 4.0 * Nc * Nc * D);
}

PlannerOptions opts(const blocks::KernelSet* k, int threads) {
  PlannerOptions o;
  o.kernels = k == &blocks::generic_set() ? KernelPath::generic : KernelPath::generated;
  o.threads = threads;
  return o;
}

// Generated sets are chosen by the active path: force the set's.
struct ForcedIsa {
  explicit ForcedIsa(const blocks::KernelSet* k) {
    if (*k->isa) {
      kernels::Isa isa;
      if (kernels::parse_isa(k->isa, &isa)) kernels::force_isa(isa);
    }
  }
  ~ForcedIsa() { kernels::force_isa(kernels::best_isa()); }
};

// One denoiser call (median of a plan's calls, as bench/runtime does): args set, threads, arch (0 dfp, 1 dp).
void BM_denoiser_call(benchmark::State& st) {
  auto m = model_of(st.range(2) ? Arch::dp : Arch::dfp);
  const blocks::KernelSet* k = set_number(m->config(), int(st.range(0)));
  if (!k) return st.SkipWithError("no such kernel set here");
  ForcedIsa f(k);
  Planner p(m, opts(k, int(st.range(1))));
  dfp::bench::time_denoiser_calls(st, p, Scene::worst_case(m->config(), 1));
  st.SetLabel(std::string(p.kernel_path()) + (st.range(2) ? " dp" : " dfp"));
}

// The encoder on the worst-case scene: args set, threads.
void BM_encoder(benchmark::State& st) {
  auto m = model_of(Arch::dfp);
  const blocks::KernelSet* k = set_number(m->config(), int(st.range(0)));
  if (!k) return st.SkipWithError("no such kernel set here");
  ForcedIsa f(k);
  Planner p(m, opts(k, int(st.range(1))));
  const Scene s = Scene::worst_case(m->config(), 1);
  for (auto _ : st) p.encode(s, {});
  st.SetLabel(p.kernel_path());
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::AddCustomContext("best_isa", kernels::isa_name(kernels::best_isa()));
  for (int threads : {1, 2})
    for (int set : {0, 1, 2}) {
      for (int branches : {1, 2})
        benchmark::RegisterBenchmark("dit_block/dfp_default", BM_dit_block)
            ->Args({set, threads, branches})
            ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark("final_layer/dfp_default", BM_final_layer)
          ->Args({set, threads, 2})
          ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark("fusion_block/dfp_default", BM_fusion_block)
          ->Args({set, threads})
          ->Unit(benchmark::kMicrosecond);
      for (int lanes : {0, 1})
        benchmark::RegisterBenchmark("mixer_items/dfp_default", BM_mixer)
            ->Args({set, threads, lanes})
            ->Unit(benchmark::kMicrosecond);
      for (int arch : {0, 1})
        benchmark::RegisterBenchmark("denoiser_call", BM_denoiser_call)
            ->Args({set, threads, arch})
            ->UseManualTime()
            ->Unit(benchmark::kMicrosecond);
      benchmark::RegisterBenchmark("encoder/worst_case", BM_encoder)->Args({set, threads})->Unit(benchmark::kMillisecond);
    }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
