// Latency of the planner on the default DFP size (or --model / DFP_BENCH_MODEL):
// the fp32 FMA peak of this machine on every ISA path, 1 and 2 threads,
// measured in the same binary (rates are fractions of the peak of the path
// the planner runs, active_isa(); DFP_ISA forces one), the
// encoder, one denoiser call with both CFG branches, the full plan with
// w = 0.2, the unguided plan, on a worst-case scene (every slot valid) and
// a typical one (golden scene_0), for 1 and 2 threads, with the cached
// planner against the recompute-everything baseline and the generated
// kernels against the generic path. Counters: GFLOP/s, the fraction of the
// in-run FMA peak of the row's thread count ("peak_frac"; the 1-thread peak
// for 1-thread rows), and for plans the median encoder,
// caches and denoiser-call time of the iterations (the per-phase profile).
// A Flow Planner model (--model=fp.dfp, or --arch=fp: its published sizes
// with random weights) gets its own rows: the full plan with CFG (one
// encode, 4 midpoint steps = 8 evaluations x 2 branches) and without, 1 and 2
// threads, cached and recomputed, on the worst-case scene (its FLOP count
// assumes every slot valid).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

#include "bench/common/denoiser_call.h"
#include "bench/kernels/fma-peak-probes.h"
#include "kernels/kernels.h"
#include "model/format.h"
#include "model/io/readers.h"
#include "model/model_file.h"
#include "runtime/core/flops.h"
#include <dfp/planner.h>

namespace {

using namespace dfp;

std::shared_ptr<const Model> g_model;
Scene g_worst, g_typical;
// GFLOP/s of the fp32 probe per ISA path and thread count (index threads - 1);
// g_peak1 / g_peak2: those of the path the planner runs (active_isa()).
double g_peaks[kernels::kIsaCount][2] = {};
double g_peak1 = 0, g_peak2 = 0;

// The rate and its fraction of the in-run peak of the row's thread count
// (a 1-thread row against the 1-thread peak).
void counters(benchmark::State& st, double flops, int threads) {
  const double peak = threads == 1 ? g_peak1 : g_peak2;
  st.counters["GFLOP/s"] = benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
  st.counters["peak_GFLOP/s"] = peak;
  if (peak > 0)
    st.counters["peak_frac"] = benchmark::Counter(flops / 1e9 / peak, benchmark::Counter::kIsIterationInvariantRate);
}

// args: ISA path, threads
void BM_peak(benchmark::State& st) {
  const double peak = g_peaks[st.range(0)][st.range(1) - 1];
  for (auto _ : st) benchmark::DoNotOptimize(peak);
  st.counters["GFLOP/s"] = peak;
  st.SetLabel(std::string(kernels::isa_name(kernels::Isa(st.range(0)))) +
              (kernels::Isa(st.range(0)) == kernels::active_isa() ? " (the planner's path)" : ""));
}

const Scene& scene_of(int which) { return which == 0 ? g_worst : g_typical; }
const char* scene_name(int which) { return which == 0 ? "worst" : "typical"; }

// args: scene (0 worst, 1 typical), threads, recompute
void BM_encoder(benchmark::State& st) {
  PlannerOptions po;
  po.threads = int(st.range(1));
  Planner p(g_model, po);
  const Scene& s = scene_of(int(st.range(0)));
  for (auto _ : st) p.encode(s);
  const double f = plan_flops(g_model->config(), s).encoder;
  counters(st, f, po.threads);
  st.SetLabel(scene_name(int(st.range(0))));
}

// One denoiser call with both branches: median call time of full plans,
// reported as manual time.
void BM_denoiser_call(benchmark::State& st) {
  PlannerOptions po;
  po.threads = int(st.range(1));
  po.recompute = st.range(2) != 0;
  Planner p(g_model, po);
  dfp::bench::time_denoiser_calls(st, p, scene_of(int(st.range(0))));
  counters(st, plan_flops(g_model->config(), scene_of(int(st.range(0)))).denoiser, po.threads);
  st.SetLabel(po.recompute ? "recompute" : "cached");
}

// args: scene, threads, recompute, w*10, generic kernels (0: the generated
// ones when the build has them, 1: the generic path)
void BM_plan(benchmark::State& st) {
  PlannerOptions po;
  po.threads = int(st.range(1));
  po.recompute = st.range(2) != 0;
  if (st.range(4) != 0) po.kernels = KernelPath::generic;
  Planner p(g_model, po);
  const Scene& s = scene_of(int(st.range(0)));
  PlanOptions o;
  o.cfg_weight = float(st.range(3)) / 10.0f;
  PhaseTimes prof;
  o.profile = &prof;
  Plan plan;
  // Per-phase medians over the iterations (the profile of the plans timed).
  std::vector<double> enc, caches, den;
  for (auto _ : st) {
    p.plan(s, o, plan);
    enc.push_back(prof.encoder);
    caches.push_back(prof.caches);
    double sum = 0;
    for (int i = 0; i < prof.calls; ++i) sum += prof.denoiser[i];
    den.push_back(sum);
  }
  auto median = [](std::vector<double>& v) {
    std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
    return v.empty() ? 0.0 : v[v.size() / 2];
  };
  st.counters["encoder_ms"] = median(enc);
  st.counters["caches_ms"] = median(caches);
  st.counters["denoiser_ms"] = median(den);
  const int branches = st.range(3) == 0 || st.range(3) == 10 ? 1 : 2;
  counters(st, plan_flops(g_model->config(), s, o).plan(), po.threads);
  st.SetLabel(std::string(scene_name(int(st.range(0)))) + (po.recompute ? " recompute" : " cached") +
              (branches == 1 ? " unguided" : " cfg") + " " + p.kernel_path());
}

}  // namespace

int main(int argc, char** argv) {
  std::string model = std::getenv("DFP_BENCH_MODEL") ? std::getenv("DFP_BENCH_MODEL") : "";
  std::string typical = std::string(DFP_SOURCE_DIR) + "/tests/data/dfp_small/scene_0.npz";
  std::vector<char*> rest;
  bool fp = false;
  for (int i = 0; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--arch=fp") fp = true;
    else if (a.rfind("--model=", 0) == 0) model = a.substr(8);
    else if (a.rfind("--scene=", 0) == 0) typical = a.substr(8);
    else rest.push_back(argv[i]);
  }
  if (model.empty() && fp) {
    Config c = default_config(Arch::fp);
    set_default_normalizers(c);
    auto bytes = build_model_file(c, random_weights(c, 1), "bench_plan");
    g_model = Model::from_bytes(bytes.data(), bytes.size(), "default fp");
  } else if (model.empty()) {
    // The default DFP size with random weights (timing does not depend on them).
    Config c;
    set_default_normalizers(c);
    c.predicted_neighbor_num = 0;
    auto bytes = build_model_file(c, random_weights(c, 1), "bench_plan");
    g_model = Model::from_bytes(bytes.data(), bytes.size(), "default");
  } else {
    g_model = Model::load(model);
  }
  const Config& c = g_model->config();
  g_worst = Scene::worst_case(c);
  // The typical scene is golden scene_0 (a small case): its agents and lanes
  // fill the first slots of the default size, the rest stays padding.
  {
    const io::TensorMap small = io::read_npz(typical);
    for (const auto& [key, arr] : g_worst.arrays()) {
      SceneArray dst = arr;
      std::fill(dst.data.begin(), dst.data.end(), 0.0f);
      if (auto it = small.find(key); it != small.end()) {
        // The leading rows that fit (the trailing dimensions agree).
        const std::vector<float> src = it->second.to_f32();
        const std::size_t n = std::min(src.size(), dst.data.size());
        std::copy(src.begin(), src.begin() + std::ptrdiff_t(n), dst.data.begin());
      }
      g_typical.set(key, dst.data, dst.shape);
    }
  }
  for (int isa = 0; isa < kernels::kIsaCount; ++isa)
    for (int threads : {1, 2}) g_peaks[isa][threads - 1] = kernels::bench::fma_peak_gflops(kernels::Isa(isa), threads);
  g_peak1 = g_peaks[int(kernels::active_isa())][0];
  g_peak2 = g_peaks[int(kernels::active_isa())][1];
  std::fprintf(stderr, "model %s, ISA %s, FMA peak %.1f GFLOP/s (1 thread), %.1f (2 threads)\n",
               c.signature().c_str(), kernels::isa_name(kernels::active_isa()), g_peak1, g_peak2);

  for (int isa = 0; isa < kernels::kIsaCount; ++isa)
    if (g_peaks[isa][0] > 0)
      for (int threads : {1, 2})
        benchmark::RegisterBenchmark("fma_peak", BM_peak)->Args({isa, threads})->Iterations(1);
  if (c.arch == Arch::fp) {
    // Flow Planner: w = 1.8 (both branches) and w = 1 (the conditional one).
    for (int threads : {1, 2}) {
      for (int rec : {0, 1})
        benchmark::RegisterBenchmark("fp_plan_cfg", BM_plan)->Args({0, threads, rec, 18, 0})->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark("fp_plan_nocfg", BM_plan)->Args({0, threads, 0, 10, 0})->Unit(benchmark::kMillisecond);
    }
  }
  for (int threads : {1, 2}) {
    if (c.arch == Arch::fp) break;
    for (int sc : {0, 1}) benchmark::RegisterBenchmark("encoder", BM_encoder)->Args({sc, threads})->Unit(benchmark::kMillisecond);
    for (int rec : {0, 1})
      benchmark::RegisterBenchmark("denoiser_call_both_branches", BM_denoiser_call)
          ->Args({0, threads, rec})
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond);
    for (int sc : {0, 1})
      for (int rec : {0, 1})
        benchmark::RegisterBenchmark("plan_cfg", BM_plan)->Args({sc, threads, rec, 2, 0})->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("plan_cfg_generic_kernels", BM_plan)
        ->Args({0, threads, 0, 2, 1})
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark("plan_unguided", BM_plan)->Args({0, threads, 0, 0, 0})->Unit(benchmark::kMillisecond);
  }
  int n = int(rest.size());
  benchmark::Initialize(&n, rest.data());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
