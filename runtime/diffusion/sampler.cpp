// Sampling (MODEL.md sections 5 and 6): encode once, then the DPM-Solver++
// loop over the denoiser calls, the noise (tape or seeded generator), the
// stitching of the future chunks and the de-normalised output.
#include <chrono>
#include <cmath>
#include <cstring>

#include <dfp/error.h>
#include "runtime/diffusion/pipeline.h"
#include "runtime/core/input_checks.h"
#include "runtime/core/session_util.h"

namespace dfp {

using session_util::ms_since;
using session_util::Clock;

namespace {
template <class V>
void record(std::vector<std::vector<float>>& dst, const V* src, std::size_t n) {
  dst.emplace_back(src, src + n);
}


}  // namespace

void DiffusionPipeline::encode(const Scene& scene, const PlanOptions& opt) {
  const Config& c = c_;
  Buffers& b = *d_;
  PhaseTimes* prof = opt.profile;
  auto t = begin_encode(scene, opt);
  run_encoder();
  if (prof) prof->encoder = ms_since(t);
  // Cross-attention keys and values of every decoder block: once per plan,
  // shared by every denoiser call of both branches.
  const int D = c.hidden_dim, Nc = c.context_tokens();
  for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
  if (c.arch == Arch::dfp) {
    // The current chunk is the same clean token in every call of both branches.
    const int L = c.chunk_len;
    for (int p = 0; p < L; ++p) std::memcpy(b.preproj_in.data() + p * 4, b.cur.data(), 4 * sizeof(float));
    set_->preproj({&w_.preproj, 1, b.preproj_in.data(), b.preproj_hidden.data(), b.current_preproj.data(), &team_});
  }
  if (prof) prof->caches = ms_since(t);
  if (Trace* trace = opt.trace) {
    trace->C.assign(b.C.data(), b.C.data() + std::size_t(Nc) * D);
    trace->token_invalid = b.invalid;
    trace->r.assign(b.r.data(), b.r.data() + D);
  }
  encoded_ = true;
}

void DiffusionPipeline::sample(const PlanOptions& opt, Plan& out) { sample_batch(opt, 1, nullptr, &out); }

bool DiffusionPipeline::sample_candidates(const PlanOptions& opt, int count, const NoiseTape* tapes, Plan* outs) {
  if (recompute_) return false;  // one candidate after another
  sample_batch(opt, count, tapes, outs);
  return true;
}

void DiffusionPipeline::sample_batch(const PlanOptions& opt, int count, const NoiseTape* tapes, Plan* outs) {
  const Config& c = c_;
  Buffers& b = *d_;
  const SamplerInputs in = begin_denoise(opt);
  const int steps = in.steps;
  const float w = in.cfg_weight, beta = in.history_anneal_beta, sigma = in.init_noise_std;
  Trace* trace = opt.trace;  // count 1 only (plan_candidates takes none)
  PhaseTimes* prof = opt.profile;
  // Candidate i's noise: tapes[i], or the plan's tape, or seed + i.
  auto tape_of = [&](int i) { return tapes ? &tapes[i] : opt.noise; };
  auto seed_of = [&](int i) { return opt.seed + std::uint64_t(i); };
  for (int i = 0; i < count; ++i) begin_guidance(opt, outs[i]);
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
  const int srows = dfp ? 1 + NF : c.dp_agents();  // solver state rows of a candidate
  const std::size_t ssize = std::size_t(srows) * tok;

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

  // Candidate i's solver state, x0 and history at offset i * ssize.
  float* states = b.state.data();
  const float* cur = b.cur.data();
  // Initial states.
  for (int i = 0; i < count; ++i) {
    float* state = states + std::size_t(i) * ssize;
    const NoiseTape* tape = tape_of(i);
    if (dfp) {
      for (int p = 0; p < L; ++p) std::memcpy(state + p * 4, cur, 4 * sizeof(float));
      float* fut = state + tok;
      if (tape)
        std::memcpy(fut, tape->x_T.data(), sizeof(float) * std::size_t(NF) * tok);
      else
        gaussian(seed_of(i), 0, std::size_t(NF) * tok, fut);
      for (std::size_t j = 0; j < std::size_t(NF) * tok; ++j) fut[j] *= sigma;
    } else {
      const int P = c.dp_agents();
      float* eps = b.noise_T.data();
      if (tape)
        std::memcpy(eps, tape->eps.data(), sizeof(float) * std::size_t(P) * F * 4);
      else
        gaussian(seed_of(i), 0, std::size_t(P) * F * 4, eps);
      for (int p = 0; p < P; ++p) {
        float* row = state + std::size_t(p) * tok;
        std::memcpy(row, cur + p * 4, 4 * sizeof(float));
        for (int j = 0; j < F * 4; ++j) row[4 + j] = 0.5f * eps[std::size_t(p) * F * 4 + j];
      }
    }
  }
  auto reset_current = [&](float* state) {
    if (dfp) {
      for (int p = 0; p < L; ++p) std::memcpy(state + p * 4, cur, 4 * sizeof(float));
    } else {
      for (int p = 0; p < c.dp_agents(); ++p) std::memcpy(state + std::size_t(p) * tok, cur + p * 4, 4 * sizeof(float));
    }
  };

  const bool run_u = !dfp || w != 1.0f, run_g = dfp && w != 0.0f;
  const int branches = dfp ? int(run_u) + int(run_g) : 1;
  const std::size_t rows1 = std::size_t(branches) * N;  // denoiser rows of a candidate
  float* x = b.denoiser_in.data();
  float* x0s = b.x0.data();  // fused x0 of the state rows
  float* prev[2] = {b.prev0.data(), b.prev1.data()};  // x0 at the last two grid points (prev[0] newest)
  double tprev[2] = {0, 0};
  int* rowt = b.rowt.data();
  double* rtimes = b.rtimes.data();  // per-row times (trace, recompute)

  for (int k = 0; k <= steps; ++k) {
    const double t = sched.eval_t[std::size_t(k)];
    if (trace) record(trace->state, states, ssize);
    if (dfp) {
      // Branch inputs: [history; current; futures] per branch of each candidate.
      const std::size_t hsize = std::size_t(NH) * tok;
      float* eu = b.noise_u.data();
      float* eg = b.noise_g.data();
      const double th = std::pow(t, double(beta));
      const double ah = sched.alpha(th), sh = sched.sigma(th);
      for (int i = 0; i < count; ++i) {
        if (const NoiseTape* tape = tape_of(i)) {
          std::memcpy(eu, tape->eps_u.data() + std::size_t(k) * hsize, sizeof(float) * hsize);
          std::memcpy(eg, tape->eps_g.data() + std::size_t(k) * hsize, sizeof(float) * hsize);
        } else {
          gaussian(seed_of(i), 1 + 2 * std::uint64_t(k), hsize, eu);
          gaussian(seed_of(i), 2 + 2 * std::uint64_t(k), hsize, eg);
        }
        int row = int(std::size_t(i) * branches);
        for (int br = 0; br < 2; ++br) {
          if ((br == 0 && !run_u) || (br == 1 && !run_g)) continue;
          float* xb = x + std::size_t(row) * N * tok;
          double* tb = rtimes + row * N;
          int* rb = rowt + row * N;
          if (br == 0) {
            std::memcpy(xb, eu, sizeof(float) * hsize);
          } else {
            for (std::size_t j = 0; j < hsize; ++j)
              xb[j] = float(ah * double(b.hist.data()[j]) + sh * double(eg[j]));
          }
          std::memcpy(xb + hsize, states + std::size_t(i) * ssize, sizeof(float) * ssize);
          for (int j = 0; j < NH; ++j) tb[j] = br == 0 ? 1.0 : th, rb[j] = br == 0 ? 0 : 3 + 2 * k;
          tb[NH] = 0.0, rb[NH] = 1;
          for (int j = NH + 1; j < N; ++j) tb[j] = t, rb[j] = 2 + 2 * k;
          ++row;
        }
      }
      const int M = branches * N;  // one candidate's rows (recompute runs one candidate)
      if (prof) prof->solver += ms_since(clock);
      if (recompute_) {
        // Everything from scratch, row by row: the reference the caches
        // must equal bit for bit.
        for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
        condition(M, rtimes);
        modulation_tables(M);
        for (int r = 0; r < M; ++r) rowt[r] = r;
      }
      denoise_dfp(count, branches, x, rowt, b.denoiser_out.data());
      block_trace_ = nullptr;  // Trace::blocks: the first call's
      if (prof) prof->denoiser[prof->calls++] = ms_since(clock);
      const std::size_t all = std::size_t(N) * tok;
      for (int i = 0; i < count; ++i) {
        const float* ou = b.denoiser_out.data() + std::size_t(i) * rows1 * tok;
        const float* og = ou + (run_u ? all : 0);
        float* fused = b.fused.data() + std::size_t(i) * all;
        if (run_u && run_g)
          for (std::size_t j = 0; j < all; ++j) fused[j] = ou[j] + w * (og[j] - ou[j]);
        else
          std::memcpy(fused, run_u ? ou : og, sizeof(float) * all);
        std::memcpy(x0s + std::size_t(i) * ssize, fused + hsize, sizeof(float) * ssize);
      }
      if (trace) {
        const float* ou = b.denoiser_out.data();
        const float* og = ou + (run_u ? all : 0);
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
        record(trace->x0_fused, b.fused.data(), all);
      }
    } else {
      std::memcpy(x, states, sizeof(float) * ssize * count);
      if (prof) prof->solver += ms_since(clock);
      int tidx = k;
      if (recompute_) {
        for (std::size_t i = 0; i < w_.dit.size(); ++i) cross_kv(i);
        condition(1, &t);
        modulation_tables(1);
        tidx = 0;
      }
      denoise_dp(count, x, tidx, x0s);
      block_trace_ = nullptr;
      if (prof) prof->denoiser[prof->calls++] = ms_since(clock);
      if (trace) {
        record(trace->u_X, x, ssize);
        trace->u_t.push_back({float(t)});
        record(trace->u_out, x0s, ssize);
        record(trace->x0_fused, x0s, ssize);
      }
    }
    if (guidance_count_ > 0) {
      // The guidances on each candidate's fused x0 of the ego: DFP's future
      // chunks stitched, DP's row 0 after its current point. A point's delta
      // goes to every chunk that covers it, so the stitched point moves by it.
      if (prof) prof->solver += ms_since(clock);
      for (int i = 0; i < count; ++i) {
        float* x0 = x0s + std::size_t(i) * ssize;
        if (dfp)
          stitch(c, x0 + tok, g_norm_.data());
        else
          std::memcpy(g_norm_.data(), x0 + 4, sizeof(float) * std::size_t(F) * 4);
        if (!run_guidance(k, steps + 1, t, Schedule::sigma(t), outs[i])) continue;
        const float* d = g_sum_.data();
        if (dfp) {
          for (int j = 0; j < NF; ++j)
            for (int q = 0; q < L; ++q) {
              float* xq = x0 + std::size_t(1 + j) * tok + std::size_t(q) * 4;
              const float* dq = d + std::size_t(j * c.chunk_stride + q) * 4;
              for (int e = 0; e < 4; ++e) xq[e] += dq[e];
            }
        } else {
          for (int j = 0; j < F * 4; ++j) x0[4 + j] += d[j];
        }
      }
      if (prof) prof->guidance += ms_since(clock);
    }
    if (k == steps) break;

    // DPM-Solver++ (2M) update to grid point k + 1, coefficients in double.
    std::swap(prev[0], prev[1]);
    tprev[1] = tprev[0];
    std::memcpy(prev[0], x0s, sizeof(float) * ssize * count);
    tprev[0] = sched.grid[std::size_t(k)];
    const int target = k + 1;
    int order = target == 1 ? 1 : 2;
    if (steps < 10) order = std::min(order, steps + 1 - target);
    for (int i = 0; i < count; ++i) {
      const std::size_t o = std::size_t(i) * ssize;
      sched.update(order, tprev[0], tprev[1], sched.grid[std::size_t(target)], prev[0] + o, prev[1] + o, states + o,
                   ssize);
      reset_current(states + o);
    }
  }
  if (prof) prof->solver += ms_since(clock);

  // Output: each candidate's final x0 (denoise-to-zero), stitched and de-normalised.
  auto emit = [&](const float* pts, const Normalizer& s, std::vector<TrajectoryPoint>& dst, float* norm_out) {
    session_util::emit_trajectory(pts, F, s, dst, norm_out);
  };
  for (int i = 0; i < count; ++i) {
    Plan& out = outs[i];
    const float* x0 = x0s + std::size_t(i) * ssize;
    out.ego.resize(std::size_t(F));
    out.ego_norm.resize(std::size_t(F) * 4);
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
  }
  if (prof) prof->stitch = ms_since(clock);
}

}  // namespace dfp
