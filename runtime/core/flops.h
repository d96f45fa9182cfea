// The floating-point work of a plan, per latency phase (include/dfp/phases.inc):
// 2 x the multiply-adds of every linear layer and attention the planner runs
// for this model, scene and sampler settings (elementwise work, LayerNorms
// and softmaxes are not counted). What the benchmarks divide by the time of
// a phase and by an FMA peak to report the fraction of the machine's fp32
// limit (bench/runtime, dfp-bench).
#pragma once

#include "model/config.h"
#include <dfp/planner.h>
#include <dfp/scene.h>

namespace dfp {

struct PhaseFlops {
  double normalise = 0, encoder = 0, caches = 0, denoiser = 0, solver = 0, stitch = 0;  // denoiser: per call
  double guidance = 0;  // no linear layer or attention: 0
  int calls = 0;                                                                        // denoiser calls per plan
  int branches = 0;                                                                     // CFG branches per call
  double plan() const { return normalise + encoder + caches + calls * denoiser + solver + stitch; }
};

// The flops of planning `scene` with `options` (steps, w) on the cached path
// (PlannerOptions::recompute false). The scene must be valid for the model.
PhaseFlops plan_flops(const Config& c, const Scene& scene, const PlanOptions& options = {});

}  // namespace dfp
