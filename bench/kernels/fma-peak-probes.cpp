// fma_peak_probe(): the per-path probes by Isa (baseline code, no ISA flags).
#include "bench/kernels/fma-peak-probes.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "kernels/bf16.h"
#include "kernels/isa.h"

namespace dfp::kernels::bench {

#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(float f32_fma_peak__##id(std::int64_t iters); int f32_fma_peak_lanes__##id();)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH

FmaPeakProbe fma_peak_probe(Isa isa) {
  switch (isa) {
#define DFP_ISA_PATH(id, name, family, arch, flags, ...) \
  DFP_ISA_SIMD_##family(case Isa::id: return FmaPeakProbe{f32_fma_peak__##id, f32_fma_peak_lanes__##id()};)
#include "kernels/isa.inc"
#undef DFP_ISA_PATH
    default: break;
  }
  return {};
}

#if DFP_BF16_PEAK_PROBE
float bf16_dot_peak__avx512bf16(std::int64_t iters);
int bf16_dot_peak_lanes__avx512bf16();
#endif

FmaPeakProbe bf16_peak_probe() {
#if DFP_BF16_PEAK_PROBE
  if (cpu_has_avx512bf16()) return FmaPeakProbe{bf16_dot_peak__avx512bf16, bf16_dot_peak_lanes__avx512bf16()};
#endif
  return {};
}

namespace {

double probe_gflops(const FmaPeakProbe& probe, int threads, const std::vector<int>& cpus, std::int64_t iters, int reps) {
  if (!probe.run || threads < 1) return 0;
  if (iters <= 0) {
    // Warm the unit up for 10 ms first (wide vector units come up to speed
    // after a first burst), timing each short run; size the runs from the last.
    constexpr std::int64_t kFirst = 200'000;
    const auto start = std::chrono::steady_clock::now();
    double s = 0;
    volatile float first = 0;
    do {
      const auto t0 = std::chrono::steady_clock::now();
      first = first + probe.run(kFirst);
      const auto t1 = std::chrono::steady_clock::now();
      s = std::chrono::duration<double>(t1 - t0).count();
      if (std::chrono::duration<double>(t1 - start).count() > 10e-3) break;
    } while (true);
    iters = std::clamp<std::int64_t>(std::int64_t(double(kFirst) * 3e-3 / std::max(s, 1e-9)), kFirst, 20'000'000);
  }
  double best = 0;
  std::vector<float> sink(static_cast<std::size_t>(threads));
  for (int rep = 0; rep < reps; ++rep) {
    // Each probe thread pins itself, then waits until every one has; the
    // clock starts when all are in place. Pinned from here through its
    // handle instead, a thread that had already finished (its kernel thread
    // id zeroed in the handle) made sched_setaffinity pin THIS thread, which
    // left dfp-bench's planning thread on the worker's CPU for a whole run;
    // and a thread created on a busy CPU (the caller's) and moved later
    // starts late, which read the peak low.
    std::atomic<int> ready{0};
    std::atomic<bool> go{false};
    std::vector<std::thread> ts;
    for (int i = 0; i < threads; ++i) {
      const int cpu = std::size_t(i) < cpus.size() ? cpus[std::size_t(i)] : -1;
      ts.emplace_back([&, i, cpu] {
        if (cpu >= 0) {
          cpu_set_t set;
          CPU_ZERO(&set);
          CPU_SET(cpu, &set);
          // Best effort: a refused pin leaves the inherited affinity.
          (void)pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
        }
        ready.fetch_add(1, std::memory_order_acq_rel);
        while (!go.load(std::memory_order_acquire)) std::this_thread::yield();
        sink[std::size_t(i)] = probe.run(iters);
      });
    }
    while (ready.load(std::memory_order_acquire) < threads) std::this_thread::yield();
    const auto t0 = std::chrono::steady_clock::now();
    go.store(true, std::memory_order_release);
    for (auto& t : ts) t.join();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    best = std::max(best, 2.0 * double(iters) * probe.lanes * threads / s / 1e9);
  }
  // The checksums feed a volatile so the probes' work is not dead code.
  volatile float keep = 0;
  for (float v : sink) keep = keep + v;
  (void)keep;
  return best;
}

}  // namespace

double fma_peak_gflops(Isa isa, int threads, const std::vector<int>& cpus, std::int64_t iters, int reps) {
  if (!isa_supported(isa)) return 0;
  return probe_gflops(fma_peak_probe(isa), threads, cpus, iters, reps);
}

double bf16_peak_gflops(int threads, const std::vector<int>& cpus, std::int64_t iters, int reps) {
  return probe_gflops(bf16_peak_probe(), threads, cpus, iters, reps);
}

}  // namespace dfp::kernels::bench
