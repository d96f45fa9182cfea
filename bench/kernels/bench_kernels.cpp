// Kernel speed per ISA path (Google Benchmark). Each row is named
// <kernel>/<isa>/<shape>; FLOP/s (or B/s) counters are rates over CPU time
// (wall time for the 2-thread rows). Shapes are the default model's (D = 192):
// decoder GEMMs M = 12 x K = 192 x N = 768 / 1728 / 2304 (weight-bandwidth
// bound), encoder GEMM 2048 x 128 x 128 (compute bound).
#include <benchmark/benchmark.h>
#include <omp.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "bench/kernels/fma-peak-probes.h"
#include "kernels/bf16.h"
#include "kernels/kernels.h"

namespace {

using namespace dfp::kernels;

// 64-byte aligned floats, filled with uniform [-1, 1).
struct Buffer {
  float* p = nullptr;
  explicit Buffer(std::size_t n, unsigned seed = 1) {
    p = static_cast<float*>(std::aligned_alloc(64, (n * sizeof(float) + 63) / 64 * 64));
    std::mt19937 g(seed);
    std::uniform_real_distribution<float> u(-1, 1);
    for (std::size_t i = 0; i < n; ++i) p[i] = u(g);
  }
  ~Buffer() { std::free(p); }
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
};

bool use_isa(benchmark::State& state, Isa isa) {
  if (!isa_supported(isa)) {
    state.SkipWithError("ISA path not supported here");
    return false;
  }
  force_isa(isa);
  return true;
}

// `streamed`: cycle through enough copies of the weights (64 MiB) that each
// call reads them from DRAM/L3, as a model whose weights outgrow the caches
// does; otherwise one copy stays in L2 across iterations. `threads` > 1 splits
// the columns [0, N) (decoder) or the rows (M >= 256) between OpenMP threads.
void gemm_bench(benchmark::State& state, Isa isa, int m, int k, int n, Act act, bool streamed, int threads) {
  if (!use_isa(state, isa)) return;
  Buffer x(std::size_t(m) * k), w(std::size_t(n) * k, 2), bias(static_cast<std::size_t>(n), 3), y(std::size_t(m) * n);
  const std::size_t wbytes = packed_size(n, k) * sizeof(float);
  const int copies = streamed ? int((64u << 20) / wbytes + 1) : 1;
  std::vector<float*> wts;
  for (int c = 0; c < copies; ++c) {
    wts.push_back(static_cast<float*>(std::aligned_alloc(64, wbytes)));
    pack_linear(w.p, n, k, wts.back());
  }
  Epilogue e;
  e.act = act;
  int c = 0;
  for (auto _ : state) {
    const PackedLinear pw = panels(wts[c], bias.p, k, n);
    c = c + 1 == copies ? 0 : c + 1;
    if (threads == 1) {
      gemm(m, x.p, k, pw, e, y.p, n, 0, n);
    } else {
#pragma omp parallel num_threads(threads)
      {
        const int t = omp_get_thread_num(), nt = omp_get_num_threads();
        if (m >= 256) {
          const int r0 = m * t / nt, r1 = m * (t + 1) / nt;
          gemm(r1 - r0, x.p + std::size_t(r0) * k, k, pw, e, y.p + std::size_t(r0) * n, n, 0, n);
        } else {
          const int c0 = n * t / nt / 16 * 16, c1 = t + 1 == nt ? n : n * (t + 1) / nt / 16 * 16;
          gemm(m, x.p, k, pw, e, y.p, n, c0, c1);
        }
      }
    }
    benchmark::ClobberMemory();
  }
  for (float* p : wts) std::free(p);
  state.counters["FLOP/s"] = benchmark::Counter(2.0 * m * n * k, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["weights_KiB"] = double(packed_size(n, k)) * 4 / 1024;
}

void layernorm_bench(benchmark::State& state, Isa isa, int m, int n) {
  if (!use_isa(state, isa)) return;
  Buffer x(std::size_t(m) * n), g(std::size_t(n), 2), b(std::size_t(n), 3), sh(std::size_t(m) * n, 4),
      sc(std::size_t(m) * n, 5), y(std::size_t(m) * n);
  for (auto _ : state) {
    layernorm(m, n, x.p, n, g.p, b.p, 1e-5f, sh.p, sc.p, n, y.p, n);
    benchmark::ClobberMemory();
  }
  // x, shift, scale read, y written
  state.counters["B/s"] = benchmark::Counter(16.0 * m * n, benchmark::Counter::kIsIterationInvariantRate,
                                             benchmark::Counter::kIs1024);
}

// In-place activation of n floats in [-6, 6) (the range GELU inputs take).
void activate_bench(benchmark::State& state, Isa isa, Act act, int n) {
  if (!use_isa(state, isa)) return;
  Buffer src(static_cast<std::size_t>(n)), x(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) src.p[i] *= 6.0f;
  for (auto _ : state) {
    state.PauseTiming();
    std::memcpy(x.p, src.p, sizeof(float) * std::size_t(n));
    state.ResumeTiming();
    activate(act, n, x.p);
    benchmark::ClobberMemory();
  }
  state.counters["elements/s"] = benchmark::Counter(double(n), benchmark::Counter::kIsIterationInvariantRate);
}

void attention_bench(benchmark::State& state, Isa isa, int seqs, int l, int heads, int dh) {
  if (!use_isa(state, isa)) return;
  const int d = heads * dh;
  Buffer q(std::size_t(seqs) * l * d), k(std::size_t(seqs) * l * d, 2), v(std::size_t(seqs) * l * d, 3),
      o(std::size_t(seqs) * l * d), scratch(static_cast<std::size_t>(l));
  std::vector<std::uint8_t> mask(std::size_t(l), 0);
  mask.back() = 1;
  const float scale = 1.0f / std::sqrt(float(dh));
  for (auto _ : state) {
    for (int s = 0; s < seqs; ++s) {
      const std::size_t at = std::size_t(s) * l * d;
      attention(l, l, heads, dh, scale, q.p + at, d, k.p + at, d, v.p + at, d, mask.data(), o.p + at, d, 0, heads,
                scratch.p);
    }
    benchmark::ClobberMemory();
  }
  // QK^T and PV: 2 * l * l * dh each, per head and sequence
  state.counters["FLOP/s"] =
      benchmark::Counter(4.0 * seqs * l * l * dh * heads, benchmark::Counter::kIsIterationInvariantRate);
}

// The decoder's cross-attention: lq queries over lk keys, all heads, by
// attention() (keys as rows) or attention_kt() (keys transposed once per plan).
void cross_attention_bench(benchmark::State& state, Isa isa, bool transposed, int lq, int lk, int heads, int dh) {
  if (!use_isa(state, isa)) return;
  const int d = heads * dh, ldkt = packed_ld(lk);
  Buffer q(std::size_t(lq) * d), kv(std::size_t(lk) * 2 * d, 2), kt(std::size_t(d) * ldkt, 3),
      o(std::size_t(lq) * d), scratch(std::size_t(lq) * ldkt + 16);
  transpose(lk, d, kv.p, 2 * d, kt.p, ldkt);
  const float scale = 1.0f / std::sqrt(float(dh));
  for (auto _ : state) {
    if (transposed) {
      attention_kt(lq, lk, dh, scale, q.p, d, kt.p, ldkt, kv.p + d, 2 * d, o.p, d, 0, heads, scratch.p);
    } else {
      attention(lq, lk, heads, dh, scale, q.p, d, kv.p, 2 * d, kv.p + d, 2 * d, nullptr, o.p, d, 0, heads, scratch.p);
    }
    benchmark::ClobberMemory();
  }
  state.counters["FLOP/s"] =
      benchmark::Counter(4.0 * lq * lk * dh * heads, benchmark::Counter::kIsIterationInvariantRate);
}

void fma_peak_bench(benchmark::State& state, Isa isa, dfp::kernels::bench::FmaPeakProbe probe, int threads) {
  if (!isa_supported(isa)) {
    state.SkipWithError("ISA path not supported here");
    return;
  }
  constexpr std::int64_t kIters = 1 << 20;
  float sink = 0;
  for (auto _ : state) {
#pragma omp parallel num_threads(threads) reduction(+ : sink)
    sink += probe.run(kIters);
  }
  benchmark::DoNotOptimize(sink);
  state.counters["FLOP/s"] = benchmark::Counter(2.0 * kIters * probe.lanes * threads,
                                                benchmark::Counter::kIsIterationInvariantRate);
}

std::string row(const char* kernel, Isa isa, const std::string& shape) {
  return std::string(kernel) + "/" + isa_name(isa) + "/" + shape;
}

}  // namespace


// The bf16 GEMM (kernels/bf16.h) on the same shapes: `path` avx512bf16 (the
// k-pair panels, VDPBF16PS) or emulated (the bf16 values' fp32 panels, the
// rows rounded into a stack tile, then the avx512 or best fp32 gemm).
void gemm_bf16_bench(benchmark::State& state, Bf16Path path, int m, int k, int n) {
  if (path == Bf16Path::avx512bf16 && !cpu_has_avx512bf16()) {
    state.SkipWithError("no AVX512-BF16 here");
    return;
  }
  force_isa(best_isa());
  Buffer x(std::size_t(m) * k), w(std::size_t(n) * k, 2), bias(static_cast<std::size_t>(n), 3), y(std::size_t(m) * n);
  std::vector<std::uint16_t> wb(std::size_t(n) * k), k16(packed_size_bf16(n, k));
  for (std::size_t i = 0; i < wb.size(); ++i) wb[i] = bf16_from_float(w.p[i]);
  Buffer f32(packed_size(n, k));
  PackedLinear pw = panels(f32.p, bias.p, k, n);
  if (path == Bf16Path::avx512bf16) {
    pack_linear_bf16(wb.data(), n, k, k16.data());
    pw.wt = nullptr;
    pw.wt_bf16 = k16.data();
  } else {
    pack_linear_bf16_as_f32(wb.data(), n, k, f32.p);
  }
  pw.bf16_input = true;
  for (auto _ : state) {
    gemm(m, x.p, k, pw, Epilogue{}, y.p, n, 0, n);
    benchmark::ClobberMemory();
  }
  state.counters["FLOP/s"] = benchmark::Counter(2.0 * m * n * k, benchmark::Counter::kIsIterationInvariantRate);
}

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  benchmark::AddCustomContext("dfp_best_isa", isa_name(best_isa()));
  benchmark::AddCustomContext("dfp_threads", "1 unless the row says threads:2 (OpenMP, wall-clock rates)");
  struct Shape {
    int m, k, n;
    const char* what;
  };
  const Shape gemms[] = {
      {12, 192, 768, "decoder_mlp_up"}, {12, 192, 2304, "decoder_qkv_x4"}, {12, 192, 1728, "decoder_adaln_x9"},
      {12, 768, 192, "decoder_mlp_down"}, {1, 192, 768, "m1"}, {2048, 128, 128, "encoder"},
      // Flow Planner at its published sizes: the context modalities' QKV
      // and FFN down projection (37 + 70 rows of width 192), the taus, one
      // head's scores and values (dh 32) of the joint attention.
      {107, 192, 768, "fp_ctx_qkv"}, {107, 768, 192, "fp_ctx_ffn_down"}, {114, 256, 912, "fp_taus"},
      {114, 32, 114, "fp_attn_qk"}, {114, 114, 32, "fp_attn_pv"},
  };
  for (int i = 0; i < kIsaCount; ++i) {
    const Isa isa = Isa(i);
    if (!isa_supported(isa)) continue;
    for (const Shape& s : gemms) {
      const std::string shape = std::string(s.what) + "/M:" + std::to_string(s.m) + "/K:" + std::to_string(s.k) +
                                "/N:" + std::to_string(s.n);
      benchmark::RegisterBenchmark(row("gemm", isa, shape).c_str(), gemm_bench, isa, s.m, s.k, s.n, Act::none, false, 1);
      if ((s.m <= 12 && s.m > 1) || s.k * s.n >= 192 * 768) {
        benchmark::RegisterBenchmark(row("gemm", isa, shape + "/streamed").c_str(), gemm_bench, isa, s.m, s.k, s.n,
                                     Act::none, true, 1);
      }
      if (isa == best_isa() && (s.m == 2048 || s.n == 768)) {
        benchmark::RegisterBenchmark(row("gemm", isa, shape + "/threads:2").c_str(), gemm_bench, isa, s.m, s.k,
                                     s.n, Act::none, false, 2)
            ->UseRealTime();
      }
    }
    benchmark::RegisterBenchmark(row("gemm", isa, "decoder_mlp_up_gelu_tanh/M:12/K:192/N:768").c_str(), gemm_bench,
                                 isa, 12, 192, 768, Act::gelu_tanh, false, 1);
    for (Act act : {Act::gelu_erf, Act::gelu_tanh, Act::silu}) {
      const char* name = act == Act::gelu_erf ? "gelu_erf" : act == Act::gelu_tanh ? "gelu_tanh" : "silu";
      benchmark::RegisterBenchmark(row("activate", isa, std::string(name) + "/n:9216").c_str(), activate_bench, isa,
                                   act, 9216);
    }
    benchmark::RegisterBenchmark(row("layernorm", isa, "adaln/M:2048/N:128").c_str(), layernorm_bench, isa, 2048,
                                 128);
    benchmark::RegisterBenchmark(row("layernorm", isa, "adaln/M:12/N:192").c_str(), layernorm_bench, isa, 12, 192);
    benchmark::RegisterBenchmark(row("attention", isa, "encoder/seqs:64/L:32/heads:4/dh:32").c_str(),
                                 attention_bench, isa, 64, 32, 4, 32);
    benchmark::RegisterBenchmark(row("attention", isa, "decoder/seqs:1/L:12/heads:6/dh:32").c_str(),
                                 attention_bench, isa, 1, 12, 6, 32);
    for (int lq : {6, 12}) {
      const std::string shape = "decoder_cross/Lq:" + std::to_string(lq) + "/Lk:107/heads:6/dh:32";
      benchmark::RegisterBenchmark(row("attention", isa, shape).c_str(), cross_attention_bench, isa, false, lq, 107,
                                   6, 32);
      benchmark::RegisterBenchmark(row("attention_kt", isa, shape).c_str(), cross_attention_bench, isa, true, lq,
                                   107, 6, 32);
    }
  }
  for (const Shape& s : gemms)
    for (Bf16Path path : {Bf16Path::avx512bf16, Bf16Path::emulated}) {
      const std::string name = std::string("gemm_bf16/") + bf16_path_name(path) + "/" + s.what + "/M:" +
                               std::to_string(s.m) + "/K:" + std::to_string(s.k) + "/N:" + std::to_string(s.n);
      benchmark::RegisterBenchmark(name.c_str(), gemm_bf16_bench, path, s.m, s.k, s.n);
    }
  for (int i = 0; i < kIsaCount; ++i) {
    const Isa isa = Isa(i);
    const auto probe = dfp::kernels::bench::fma_peak_probe(isa);
    if (!probe.run || !isa_supported(isa)) continue;
    for (int threads : {1, 2}) {
      auto* b = benchmark::RegisterBenchmark(row("fma_peak", isa, "threads:" + std::to_string(threads)).c_str(),
                                             fma_peak_bench, isa, probe, threads);
      if (threads > 1) b->UseRealTime();  // one thread: CPU time, robust to a shared machine
    }
  }
  // The VDPBF16PS peak beside them (the bf16 kernels' and plans' ceiling).
  if (const auto probe = dfp::kernels::bench::bf16_peak_probe(); probe.run)
    for (int threads : {1, 2}) {
      auto* b = benchmark::RegisterBenchmark(("bf16_peak/avx512bf16/threads:" + std::to_string(threads)).c_str(),
                                             fma_peak_bench, Isa::avx512, probe, threads);
      if (threads > 1) b->UseRealTime();
    }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
