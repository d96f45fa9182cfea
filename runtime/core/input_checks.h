// What a planner is given besides the model, checked: the limits of reading
// a scene file, the sampler parameters (from PlanOptions or the model's
// defaults) and a noise tape; and what it returns. Session::denoise checks
// the plan's values before it plans and the trajectory after, for every
// architecture; dfp-plan checks a tape as soon as it has read it, to name the
// file.
#pragma once

#include "model/config.h"
#include "model/io/readers.h"
#include <dfp/planner.h>

namespace dfp {

// What Scene::from_npz reads of an .npz: the model's keys only (the other
// members are listed, never decompressed), together at most their f64 size
// and a 10000-byte .npy header each.
io::ReadLimits scene_read_limits(const Config& c);

// Each tape entry of the size MODEL.md section 5 gives for `steps` (Flow
// Planner: x_T alone, its x_init [K, L, 4] of FLOW_PLANNER.md 5, whatever
// the steps) and every value finite within kMaxAbsNoise: "noise tape: 'eps_u'
// has 879 values, expected 880"; "noise tape: 'x_T' value nan at flat index 3
// is not finite"; "noise tape: 'x_T' (Flow Planner's x_init) value nan at
// flat index 3 is not finite".
void check_noise_tape(const Config& c, int steps, const NoiseTape& tape);

// The sampler parameters in their ranges (model/values.h: "plan:
// history_anneal_beta = -1e+30: expected 0 .. 100"), then the tape if given.
// Allocates nothing unless it throws (plan() allocates nothing).
void check_plan_inputs(const Config& c, int steps, float cfg_weight, float history_anneal_beta, float init_noise_std,
                       const NoiseTape* tape);

// The last check of every plan (Session::denoise, all architectures): every
// point the planner returns is finite, else "plan: the network's output is
// not finite (ego point 3: x = nan, y = 1.5, cos = 1, sin = 0): no plan"
// (a DP neighbour: "neighbour 1 point 3"). The checked inputs and weights
// keep a network far from fp32's range; this stands between a case they miss
// and a NaN trajectory.
// Allocates nothing unless it throws.
void check_plan_output(const Plan& plan);

}  // namespace dfp
