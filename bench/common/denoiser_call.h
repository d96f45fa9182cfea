// One denoiser call's time as both latency benchmarks (bench/runtime,
// bench/codegen) report it: plan the scene once, then per iteration rerun
// the denoiser loop on the encoded scene and report the median of its calls
// as the iteration's manual time.
#pragma once

#include <benchmark/benchmark.h>

#include <algorithm>
#include <vector>

#include <dfp/planner.h>

namespace dfp::bench {

inline void time_denoiser_calls(benchmark::State& st, Planner& p, const Scene& s) {
  PhaseTimes prof;
  PlanOptions o;
  o.profile = &prof;
  Plan plan;
  p.plan(s, o, plan);
  for (auto _ : st) {
    p.denoise(o, plan);
    std::vector<double> calls(prof.denoiser, prof.denoiser + prof.calls);
    std::nth_element(calls.begin(), calls.begin() + std::ptrdiff_t(calls.size() / 2), calls.end());
    st.SetIterationTime(calls[calls.size() / 2] / 1e3);
  }
}

}  // namespace dfp::bench
