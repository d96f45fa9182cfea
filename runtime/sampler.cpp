// Sampling (MODEL.md sections 5 and 6): encode once, then the DPM-Solver++
// loop over the denoiser calls, the noise (tape or seeded generator), the
// stitching of the future chunks and the de-normalised output.
#include <chrono>
#include <cmath>
#include <cstring>

#include <dfp/error.h>
#include "runtime/executor.h"
#include "runtime/input_checks.h"
#include "runtime/session_buffers.h"
#include "runtime/session_util.h"

namespace dfp {

using session_util::ms_since;
using session_util::Clock;

namespace {
template <class V>
void record(std::vector<std::vector<float>>& dst, const V* src, std::size_t n) {
  dst.emplace_back(src, src + n);
}


}  // namespace

Clock::time_point Session::begin_encode(const Scene& scene, PhaseTimes* prof) {
  encoded_ = false;
  scene.validate(c_);
  auto t = Clock::now();
  keep_guidance_scene(scene);
  if (c_.arch == Arch::fp)
    fp_normalise(scene);
  else
    normalise(scene);
  if (prof) prof->normalise = ms_since(t);
  return t;
}

void Session::encode(const Scene& scene, const PlanOptions& opt) {
  block_trace_ = opt.trace;
  if (block_trace_) block_trace_->blocks.clear();
  if (c_.arch == Arch::fp) return fp_encode(scene, opt);
  const Config& c = c_;
  Buffers& b = *b_;
  PhaseTimes* prof = opt.profile;
  auto t = begin_encode(scene, prof);
  run_encoder();
  if (prof) prof->encoder = ms_since(t);
  // Cross-attention keys and values of every decoder block: once per plan,
  // shared by every denoiser call of both branches.
  const int D = c.hidden_dim, Nc = c.context_tokens();
  for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
  if (c.arch == Arch::dfp) {
    // The current chunk is the same clean token in every call of both branches.
    const int L = c.chunk_len;
    for (int p = 0; p < L; ++p) std::memcpy(b.px.data() + p * 4, b.cur.data(), 4 * sizeof(float));
    set_->preproj({&w_.preproj, 1, b.px.data(), b.phid.data(), b.hcur.data(), &team_});
  }
  if (prof) prof->caches = ms_since(t);
  if (Trace* trace = opt.trace) {
    trace->C.assign(b.C.data(), b.C.data() + std::size_t(Nc) * D);
    trace->token_invalid = b.invalid;
    trace->r.assign(b.r.data(), b.r.data() + D);
  }
  encoded_ = true;
}

void Session::trace_block(const std::string& name, const float* x, std::size_t n) {
  if (block_trace_) block_trace_->blocks.push_back({name, std::vector<float>(x, x + n)});
}

// ---- guidance (include/dfp/guidance.h, docs/guidance.md) ------------------------

void Session::set_guidance(const std::vector<Guidance*>& list) {
  if (list.size() > std::size_t(kMaxGuidances))
    throw Error("Planner::set_guidance: " + std::to_string(list.size()) + " guidances, expected at most " +
                std::to_string(kMaxGuidances));
  for (std::size_t i = 0; i < list.size(); ++i)
    if (!list[i]) throw Error("Planner::set_guidance: guidance[" + std::to_string(i) + "] is null");
  planner_guidance_.assign(list.begin(), list.end());  // reserved for kMaxGuidances: no allocation
}

void Session::keep_guidance_scene(const Scene& scene) {
  // The raw ego state (validated for DFP and DP; Flow Planner reads no ego
  // key, so its scene's is kept only when it has the shape and is finite)
  // and the raw route (validated for every architecture).
  const SceneArray* e = scene.find("ego_current_state");
  g_has_ego_ = e && e->data.size() == std::size_t(kEgoFeatures);
  for (int i = 0; g_has_ego_ && i < kEgoFeatures; ++i) g_has_ego_ = std::isfinite(e->data[std::size_t(i)]);
  if (g_has_ego_) std::memcpy(g_ego_.data(), e->data.data(), sizeof(float) * kEgoFeatures);
  const SceneArray* r = scene.find("route_lanes");
  std::memcpy(g_route_.data(), r->data.data(), sizeof(float) * g_route_.size());
}

void Session::begin_guidance(const PlanOptions& opt, Plan& out) {
  const std::size_t n = planner_guidance_.size() + opt.guidance.size();
  if (n > std::size_t(kMaxGuidances))
    throw Error("plan: " + std::to_string(planner_guidance_.size()) + " guidances of the planner and " +
                std::to_string(opt.guidance.size()) + " of the plan, expected at most " +
                std::to_string(kMaxGuidances) + " in all");
  guidance_count_ = 0;
  for (Guidance* g : planner_guidance_) guidance_[guidance_count_++] = g;
  for (std::size_t i = 0; i < opt.guidance.size(); ++i) {
    if (!opt.guidance[i]) throw Error("plan: PlanOptions::guidance[" + std::to_string(i) + "] is null");
    guidance_[guidance_count_++] = opt.guidance[i];
  }
  out.guidance.resize(std::size_t(guidance_count_));  // the same count as last time: no allocation
  for (int i = 0; i < guidance_count_; ++i) {
    GuidanceResult& r = out.guidance[std::size_t(i)];
    r.name = guidance_[i]->name();  // reuses the string's storage
    r.triggered = false;
    r.calls = 0;
  }
}

bool Session::run_guidance(int call, int calls, double t, double noise_level, Plan& out) {
  const int F = c_.future_len;
  const std::size_t F4 = std::size_t(F) * 4;
  const Normalizer& s = c_.state_normalizer[0];
  float* traj = g_traj_.data();
  float* delta = g_delta_.data();
  float* sum = g_sum_.data();
  for (std::size_t i = 0; i < F4; ++i) traj[i] = g_norm_[i] * s.std[i % 4] + s.mean[i % 4];
  GuidanceStep step;
  step.call = call, step.calls = calls, step.last = call == calls - 1;
  step.t = t, step.noise_level = noise_level;
  step.points = F, step.trajectory = traj;
  step.ego_current_state = g_has_ego_ ? g_ego_.data() : nullptr;
  step.route_lanes = g_route_.data(), step.route_num = c_.route_num, step.route_len = c_.route_len;
  bool any = false;
  for (int i = 0; i < guidance_count_; ++i) {
    Guidance* g = guidance_[i];
    if (step.last && !g->guides_last()) continue;
    std::memset(delta, 0, sizeof(float) * F4);
    if (!g->guide(step, delta)) continue;
    for (std::size_t j = 0; j < F4; ++j)
      if (!std::isfinite(delta[j]))
        throw Error(std::string("guidance '") + g->name() + "': delta of point " + std::to_string(j / 4) +
                    " feature " + std::to_string(j % 4) + " at evaluation " + std::to_string(call) +
                    " is not finite, expected a finite change");
    if (!any) std::memset(sum, 0, sizeof(float) * F4);
    for (std::size_t j = 0; j < F4; ++j) traj[j] += delta[j], sum[j] += delta[j];
    GuidanceResult& r = out.guidance[std::size_t(i)];
    r.triggered = true;
    ++r.calls;
    any = true;
  }
  if (!any) return false;
  for (std::size_t j = 0; j < F4; ++j) sum[j] /= s.std[j % 4];  // into normalised units
  return true;
}

Session::SamplerInputs Session::begin_denoise(const PlanOptions& opt) const {
  const Config& c = c_;
  if (!encoded_) throw Error("denoise: no encoded scene (call encode() first; a failed encode() clears it)");
  SamplerInputs in;
  in.steps = opt.steps.value_or(c.sampler.steps);
  if (in.steps < 1 || in.steps > max_steps_)
    throw Error("plan: steps = " + std::to_string(in.steps) + ": expected 1 .. " + std::to_string(max_steps_) +
                " (PlannerOptions::max_steps)");
  in.cfg_weight = opt.cfg_weight.value_or(c.sampler.cfg_weight);
  // Flow Planner anneals no history: PlanOptions' beta is ignored, the
  // model's (checked on load) stands in.
  in.history_anneal_beta =
      c.arch == Arch::fp ? c.sampler.history_anneal_beta : opt.history_anneal_beta.value_or(c.sampler.history_anneal_beta);
  in.init_noise_std = opt.init_noise_std.value_or(c.sampler.init_noise_std);
  check_plan_inputs(c, in.steps, in.cfg_weight, in.history_anneal_beta, in.init_noise_std, opt.noise);
  return in;
}

void Session::denoise(const PlanOptions& opt, Plan& out) {
  // Into the session's own plan, copied to the caller's only once it passed
  // check_plan_output: a plan that throws leaves the caller's Plan as it was.
  // The copy reuses the caller's storage (no allocation once it is sized).
  if (c_.arch == Arch::fp)
    fp_denoise(opt, staged_);
  else
    diffusion_denoise(opt, staged_);
  block_trace_ = nullptr;
  check_plan_output(staged_);
  out.ego = staged_.ego;
  out.neighbors = staged_.neighbors;
  out.ego_norm = staged_.ego_norm;
  out.guidance = staged_.guidance;
}

void Session::diffusion_denoise(const PlanOptions& opt, Plan& out) {
  const Config& c = c_;
  Buffers& b = *b_;
  const SamplerInputs in = begin_denoise(opt);
  const int steps = in.steps;
  const float w = in.cfg_weight, beta = in.history_anneal_beta, sigma = in.init_noise_std;
  Trace* trace = opt.trace;
  PhaseTimes* prof = opt.profile;
  begin_guidance(opt, out);
  auto clock = Clock::now();
  if (prof) {
    prof->calls = 0;
    prof->solver = 0;
    prof->guidance = 0;
  }

  const int F = c.future_len;
  const int tok = c.token_dim();
  const bool dfp = c.arch == Arch::dfp;
  const int NH = dfp ? c.history_chunks() : 0, NF = dfp ? c.future_chunks() : 0, N = c.denoiser_tokens();
  const int L = c.chunk_len;
  const int srows = dfp ? 1 + NF : c.dp_agents();  // solver state rows
  const std::size_t ssize = std::size_t(srows) * tok;

  // Noise: the tape, or the seeded generator (one stream per use, so the
  // plan does not depend on which branches run).
  const NoiseTape* tape = opt.noise;

  Schedule& sched = sched_;
  sched.reset(c.sampler.t_max, c.sampler.t_0, steps);
  if (trace) trace->eval_t.assign(sched.eval_t.begin(), sched.eval_t.end());

  // Every time of the known schedule, conditioned and modulated in one
  // batched pass: DFP table rows 0 = unguided history (t = 1), 1 = current
  // (t = 0), 2 + 2k = futures at call k, 3 + 2k = guided history t_k^beta;
  // DP row k = call k.
  double* times = b.times.data();
  if (!recompute_) {
    int n = 0;
    if (dfp) {
      times[n++] = 1.0;
      times[n++] = 0.0;
      for (int k = 0; k <= steps; ++k) {
        times[n++] = sched.eval_t[std::size_t(k)];
        times[n++] = std::pow(sched.eval_t[std::size_t(k)], double(beta));
      }
    } else {
      for (int k = 0; k <= steps; ++k) times[n++] = sched.eval_t[std::size_t(k)];
    }
    condition(n, times);
    modulation_tables(n);
    if (prof) prof->caches += ms_since(clock);
  }

  float* state = b.state.data();
  const float* cur = b.cur.data();
  // Initial state.
  if (dfp) {
    for (int p = 0; p < L; ++p) std::memcpy(state + p * 4, cur, 4 * sizeof(float));
    float* fut = state + tok;
    if (tape)
      std::memcpy(fut, tape->x_T.data(), sizeof(float) * std::size_t(NF) * tok);
    else
      gaussian(opt.seed, 0, std::size_t(NF) * tok, fut);
    for (std::size_t i = 0; i < std::size_t(NF) * tok; ++i) fut[i] *= sigma;
  } else {
    const int P = c.dp_agents();
    float* eps = b.noise_T.data();
    if (tape)
      std::memcpy(eps, tape->eps.data(), sizeof(float) * std::size_t(P) * F * 4);
    else
      gaussian(opt.seed, 0, std::size_t(P) * F * 4, eps);
    for (int p = 0; p < P; ++p) {
      float* row = state + std::size_t(p) * tok;
      std::memcpy(row, cur + p * 4, 4 * sizeof(float));
      for (int i = 0; i < F * 4; ++i) row[4 + i] = 0.5f * eps[std::size_t(p) * F * 4 + i];
    }
  }
  auto reset_current = [&]() {
    if (dfp) {
      for (int p = 0; p < L; ++p) std::memcpy(state + p * 4, cur, 4 * sizeof(float));
    } else {
      for (int p = 0; p < c.dp_agents(); ++p) std::memcpy(state + std::size_t(p) * tok, cur + p * 4, 4 * sizeof(float));
    }
  };

  const bool run_u = !dfp || w != 1.0f, run_g = dfp && w != 0.0f;
  float* x = b.dx.data();
  float* x0 = b.x0.data();  // fused x0 of the state rows
  float* prev[2] = {b.prev0.data(), b.prev1.data()};  // x0 at the last two grid points (prev[0] newest)
  double tprev[2] = {0, 0};
  int* rowt = b.rowt.data();
  double* rtimes = b.rtimes.data();  // per-row times (trace, recompute)

  for (int k = 0; k <= steps; ++k) {
    const double t = sched.eval_t[std::size_t(k)];
    if (trace) record(trace->state, state, ssize);
    if (dfp) {
      // Branch inputs: [history; current; futures] per branch.
      const int branches = int(run_u) + int(run_g);
      const std::size_t hsize = std::size_t(NH) * tok;
      float* eu = b.noise_u.data();
      float* eg = b.noise_g.data();
      if (tape) {
        std::memcpy(eu, tape->eps_u.data() + std::size_t(k) * hsize, sizeof(float) * hsize);
        std::memcpy(eg, tape->eps_g.data() + std::size_t(k) * hsize, sizeof(float) * hsize);
      } else {
        gaussian(opt.seed, 1 + 2 * std::uint64_t(k), hsize, eu);
        gaussian(opt.seed, 2 + 2 * std::uint64_t(k), hsize, eg);
      }
      const double th = std::pow(t, double(beta));
      const double ah = sched.alpha(th), sh = sched.sigma(th);
      int row = 0;
      for (int br = 0; br < 2; ++br) {
        if ((br == 0 && !run_u) || (br == 1 && !run_g)) continue;
        float* xb = x + std::size_t(row) * N * tok;
        double* tb = rtimes + row * N;
        int* rb = rowt + row * N;
        if (br == 0) {
          std::memcpy(xb, eu, sizeof(float) * hsize);
        } else {
          for (std::size_t i = 0; i < hsize; ++i) xb[i] = float(ah * double(b.hist.data()[i]) + sh * double(eg[i]));
        }
        std::memcpy(xb + hsize, state, sizeof(float) * ssize);
        for (int i = 0; i < NH; ++i) tb[i] = br == 0 ? 1.0 : th, rb[i] = br == 0 ? 0 : 3 + 2 * k;
        tb[NH] = 0.0, rb[NH] = 1;
        for (int i = NH + 1; i < N; ++i) tb[i] = t, rb[i] = 2 + 2 * k;
        ++row;
      }
      const int M = branches * N;
      if (prof) prof->solver += ms_since(clock);
      if (recompute_) {
        // Everything from scratch, row by row: the reference the caches
        // must equal bit for bit.
        for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
        condition(M, rtimes);
        modulation_tables(M);
        for (int r = 0; r < M; ++r) rowt[r] = r;
      }
      denoise_dfp(branches, x, rowt, b.dout.data());
      block_trace_ = nullptr;  // Trace::blocks: the first call's
      if (prof) prof->denoiser[prof->calls++] = ms_since(clock);
      const float* ou = b.dout.data();
      const float* og = b.dout.data() + (run_u ? std::size_t(N) * tok : 0);
      float* fused = b.fused.data();
      const std::size_t all = std::size_t(N) * tok;
      if (run_u && run_g)
        for (std::size_t i = 0; i < all; ++i) fused[i] = ou[i] + w * (og[i] - ou[i]);
      else
        std::memcpy(fused, run_u ? ou : og, sizeof(float) * all);
      std::memcpy(x0, fused + hsize, sizeof(float) * ssize);
      if (trace) {
        if (run_u) {
          record(trace->u_X, x, all);
          trace->u_t.emplace_back(rtimes, rtimes + N);
          record(trace->u_out, ou, all);
        }
        if (run_g) {
          const std::size_t go = run_u ? all : 0;
          record(trace->g_X, x + go, all);
          trace->g_t.emplace_back(rtimes + (run_u ? N : 0), rtimes + (run_u ? 2 * N : N));
          record(trace->g_out, og, all);
        }
        record(trace->x0_fused, fused, all);
      }
    } else {
      std::memcpy(x, state, sizeof(float) * ssize);
      if (prof) prof->solver += ms_since(clock);
      int tidx = k;
      if (recompute_) {
        for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
        condition(1, &t);
        modulation_tables(1);
        tidx = 0;
      }
      denoise_dp(x, tidx, x0);
      block_trace_ = nullptr;
      if (prof) prof->denoiser[prof->calls++] = ms_since(clock);
      if (trace) {
        record(trace->u_X, x, ssize);
        trace->u_t.push_back({float(t)});
        record(trace->u_out, x0, ssize);
        record(trace->x0_fused, x0, ssize);
      }
    }
    if (guidance_count_ > 0) {
      // The guidances on the ego's fused x0: DFP's future chunks stitched,
      // DP's row 0 after its current point. A point's delta goes to every
      // chunk that covers it, so the stitched point moves by it.
      if (prof) prof->solver += ms_since(clock);
      if (dfp)
        stitch(c, x0 + tok, g_norm_.data());
      else
        std::memcpy(g_norm_.data(), x0 + 4, sizeof(float) * std::size_t(F) * 4);
      if (run_guidance(k, steps + 1, t, Schedule::sigma(t), out)) {
        const float* d = g_sum_.data();
        if (dfp) {
          for (int j = 0; j < NF; ++j)
            for (int q = 0; q < L; ++q) {
              float* xq = x0 + std::size_t(1 + j) * tok + std::size_t(q) * 4;
              const float* dq = d + std::size_t(j * c.chunk_stride + q) * 4;
              for (int e = 0; e < 4; ++e) xq[e] += dq[e];
            }
        } else {
          for (int i = 0; i < F * 4; ++i) x0[4 + i] += d[i];
        }
      }
      if (prof) prof->guidance += ms_since(clock);
    }
    if (k == steps) break;

    // DPM-Solver++ (2M) update to grid point k + 1, coefficients in double.
    std::swap(prev[0], prev[1]);
    tprev[1] = tprev[0];
    std::memcpy(prev[0], x0, sizeof(float) * ssize);
    tprev[0] = sched.grid[std::size_t(k)];
    const int target = k + 1;
    int order = target == 1 ? 1 : 2;
    if (steps < 10) order = std::min(order, steps + 1 - target);
    sched.update(order, tprev[0], tprev[1], sched.grid[std::size_t(target)], prev[0], prev[1], state, ssize);
    reset_current();
  }
  if (prof) prof->solver += ms_since(clock);

  // Output: the final x0 (denoise-to-zero), stitched and de-normalised.
  out.ego.resize(std::size_t(F));
  out.ego_norm.resize(std::size_t(F) * 4);
  auto emit = [&](const float* pts, const Normalizer& s, std::vector<TrajectoryPoint>& dst, float* norm_out) {
    for (int i = 0; i < F; ++i) {
      const float* p = pts + std::size_t(i) * 4;
      if (norm_out) std::memcpy(norm_out + std::size_t(i) * 4, p, 4 * sizeof(float));
      TrajectoryPoint& q = dst[std::size_t(i)];
      q.t = 0.1f * float(i + 1);
      q.x = p[0] * s.std[0] + s.mean[0];
      q.y = p[1] * s.std[1] + s.mean[1];
      q.cos_h = p[2] * s.std[2] + s.mean[2];
      q.sin_h = p[3] * s.std[3] + s.mean[3];
      q.heading = std::atan2(q.sin_h, q.cos_h);
    }
  };
  if (dfp) {
    stitch(c, x0 + tok, b.stitched.data());
    emit(b.stitched.data(), c.state_normalizer[0], out.ego, out.ego_norm.data());
    out.neighbors.clear();
  } else {
    const int P = c.dp_agents();
    emit(x0 + 4, c.state_normalizer[0], out.ego, out.ego_norm.data());
    out.neighbors.resize(std::size_t(P - 1));
    for (int p = 1; p < P; ++p) {
      out.neighbors[std::size_t(p - 1)].resize(std::size_t(F));
      emit(x0 + std::size_t(p) * tok + 4, c.state_normalizer[std::size_t(p)], out.neighbors[std::size_t(p - 1)],
           nullptr);
    }
  }
  if (prof) prof->stitch = ms_since(clock);
}

}  // namespace dfp
