// Flow Planner's sampling (FLOW_PLANNER.md 5): the flow-matching ODE from
// t = 0 (noise) to t = 1 (data) on torchdiffeq's float32 grid, midpoint
// (default) or Euler; the network's x1 prediction turned into the velocity
// v = (x1 - x_t) / (1 - t); classifier-free guidance v = (1 - w) v_u + w v_c
// over the two encoded scenes; the chunks averaged (or feathered) into the
// future and de-normalised. Both CFG branches of an evaluation run
// together on the whole team, each step doing its share of both.
#include <chrono>
#include <cmath>
#include <cstring>

#include "runtime/flow/pipeline.h"
#include "runtime/core/session_util.h"

namespace dfp {

using session_util::ms_since;
using session_util::Clock;

namespace {

// The chunks [K][L][4] assembled into the future [F][4] (FLOW_PLANNER.md 5,
// "Assembly"): averaged, or feathered with linear ramps.
void assemble(const Config& c, int K, const float* x, float* traj) {
  const int F = c.future_len, L = c.action_len, O = c.action_overlap, S = L - O;
  std::memset(traj, 0, sizeof(float) * std::size_t(F) * 4);
  if (c.sampler.assembly == Assembly::average) {
    for (int p = 0; p < F; ++p) {
      int count = 0;
      for (int j = 0; j < K; ++j) {
        const int q = p - j * S;
        if (q < 0 || q >= L) continue;
        ++count;
        for (int d = 0; d < 4; ++d) traj[p * 4 + d] += x[(std::size_t(j) * L + q) * 4 + d];
      }
      for (int d = 0; d < 4; ++d) traj[p * 4 + d] /= float(count);
    }
  } else {
    // torch.linspace(0, 1, O) on a chunk's first O points (all but the
    // first chunk), linspace(1, 0, O) on its last O (all but the last); a
    // weighted sum.
    for (int j = 0; j < K; ++j)
      for (int q = 0; q < L; ++q) {
        float wt = 1.0f;
        const float ramp = O > 1 ? float(q) / float(O - 1) : 0.0f;
        if (j > 0 && q < O) wt = ramp;
        if (j < K - 1 && q >= L - O) wt = O > 1 ? float(L - 1 - q) / float(O - 1) : 1.0f;
        const int p = j * S + q;
        for (int d = 0; d < 4; ++d) traj[p * 4 + d] += wt * x[(std::size_t(j) * L + q) * 4 + d];
      }
  }
}

}  // namespace

void FlowPipeline::sample(const PlanOptions& opt, Plan& out) {
  const Config& c = c_;
  FlowBuffers& f = *f_;
  const SamplerInputs in = begin_denoise(opt);  // the tape's values and size checked too
  const int n = in.steps;
  const float w = in.cfg_weight, temperature = in.init_noise_std;
  const bool midpoint = c.sampler.ode_method == OdeMethod::midpoint;
  Trace* trace = opt.trace;
  PhaseTimes* prof = opt.profile;
  begin_guidance(opt, out);
  auto clock = Clock::now();
  if (prof) prof->calls = 0, prof->solver = 0, prof->guidance = 0;
  const int K = f.K, tok = f.tok;
  const std::size_t size = std::size_t(K) * tok;

  // The grid, float32 as torchdiffeq makes it: t_k = k * (1/n) for k < n,
  // t_n = 1; the evaluation times (midpoint: t_k and t_k + dt/2).
  float grid[PhaseTimes::kMaxCalls];
  const float step = float(1.0 / n);
  for (int k = 0; k < n; ++k) grid[k] = float(k) * step;
  grid[n] = 1.0f;
  int evals = 0;
  for (int k = 0; k < n; ++k) {
    const float dt = grid[k + 1] - grid[k];
    f.times[std::size_t(evals++)] = grid[k];
    if (midpoint) f.times[std::size_t(evals++)] = grid[k] + dt * 0.5f;
  }
  if (trace) trace->eval_t.assign(f.times.begin(), f.times.begin() + evals);
  if (!recompute_) plan_tables(0, evals);
  if (prof) prof->caches += ms_since(clock);

  // The branches: conditional (flag 1) unless w = 0, unconditional (flag 0) unless w = 1.
  const bool run_c = w != 0.0f, run_u = w != 1.0f;
  float* x = f.state.data();
  if (opt.noise)
    std::memcpy(x, opt.noise->x_T.data(), sizeof(float) * size);
  else
    gaussian(opt.seed, 0, size, x);
  for (std::size_t i = 0; i < size; ++i) x[i] *= temperature;

  // v(x, t) at evaluation slot e into f.v.
  auto velocity = [&](const float* xt, int e) {
    const float t = f.times[std::size_t(e)];
    int slot = e;
    if (recompute_) {
      // Every cache from scratch for this one time: the reference the
      // cached tables must equal bit for bit.
      const float t0 = f.times[0];
      f.times[0] = t;
      plan_tables(0, 1);
      f.times[0] = t0;
      slot = 0;
    }
    if (prof) prof->solver += ms_since(clock);
    int brs[2], nb = 0;
    if (run_c) brs[nb++] = 0;
    if (run_u) brs[nb++] = 1;
    evaluate(brs, nb, slot, xt);
    if (block_trace_) trace_block("decoder.x1", f.br[brs[0]].x1.data(), size);
    block_trace_ = nullptr;  // Trace::blocks: the first call's
    if (prof) prof->denoiser[prof->calls++] = ms_since(clock);
    const float one_minus_t = 1.0f - t;
    for (int br = 0; br < 2; ++br) {
      if ((br == 0 && !run_c) || (br == 1 && !run_u)) continue;
      const float* x1 = f.br[br].x1.data();
      float* vb = f.vb[br].data();
      for (std::size_t i = 0; i < size; ++i) vb[i] = (x1[i] - xt[i]) / one_minus_t;
    }
    float* v = f.v.data();
    const float* vc = f.vb[0].data();
    const float* vu = f.vb[1].data();
    if (run_c && run_u) {
      for (std::size_t i = 0; i < size; ++i) v[i] = (1.0f - w) * vu[i] + w * vc[i];
    } else {
      std::memcpy(v, run_c ? vc : vu, sizeof(float) * size);
    }
    if (trace) {
      trace->state.emplace_back(xt, xt + size);
      if (run_c) {
        trace->g_t.push_back({t});
        trace->g_out.emplace_back(f.br[0].x1.data(), f.br[0].x1.data() + size);
        trace->g_v.emplace_back(vc, vc + size);
      }
      if (run_u) {
        trace->u_t.push_back({t});
        trace->u_out.emplace_back(f.br[1].x1.data(), f.br[1].x1.data() + size);
        trace->u_v.emplace_back(vu, vu + size);
      }
      trace->x0_fused.emplace_back(v, v + size);
    }
    if (guidance_count_ > 0) {
      // The guidances on the predicted endpoint x1 = (1 - w) x1_u + w x1_c,
      // assembled into the future; a point's delta d goes to every chunk
      // that covers it, on x1, so on the velocity as d / (1 - t).
      if (prof) prof->solver += ms_since(clock);
      float* x1 = guided_x1_.data();
      const float* xc = f.br[0].x1.data();
      const float* xu = f.br[1].x1.data();
      if (run_c && run_u) {
        for (std::size_t i = 0; i < size; ++i) x1[i] = (1.0f - w) * xu[i] + w * xc[i];
      } else {
        std::memcpy(x1, run_c ? xc : xu, sizeof(float) * size);
      }
      assemble(c, K, x1, g_norm_.data());
      if (run_guidance(e, evals, double(t), double(one_minus_t), out)) {
        const int L = c.action_len, S = L - c.action_overlap;
        const float* d = g_sum_.data();
        for (int j = 0; j < K; ++j)
          for (int q = 0; q < L; ++q)
            for (int k = 0; k < 4; ++k)
              v[(std::size_t(j) * L + q) * 4 + k] += d[std::size_t(j * S + q) * 4 + k] / one_minus_t;
      }
      if (prof) prof->guidance += ms_since(clock);
    }
  };

  int e = 0;
  float* mid = f.mid.data();
  const float* v = f.v.data();
  for (int k = 0; k < n; ++k) {
    const float dt = grid[k + 1] - grid[k];
    velocity(x, e++);
    if (midpoint) {
      const float half = dt * 0.5f;
      for (std::size_t i = 0; i < size; ++i) mid[i] = x[i] + v[i] * half;
      velocity(mid, e++);
    }
    for (std::size_t i = 0; i < size; ++i) x[i] = x[i] + dt * v[i];
  }
  if (prof) prof->solver += ms_since(clock);

  // Assembly of the chunks into the future, then de-normalisation.
  const int F = c.future_len;
  float* traj = f.traj.data();
  assemble(c, K, x, traj);
  const Normalizer& s = c.state_normalizer[0];
  out.ego.resize(std::size_t(F));
  out.ego_norm.resize(std::size_t(F) * 4);
  out.neighbors.clear();
  session_util::emit_trajectory(traj, F, s, out.ego, out.ego_norm.data());
  if (trace) trace->chunks.assign(x, x + size);
  if (prof) prof->stitch = ms_since(clock);
}

}  // namespace dfp
