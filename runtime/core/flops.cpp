#include "runtime/core/flops.h"

#include <cstddef>

namespace dfp {

namespace {

// Rows of `key` (rows x per_row x features) with any of the first `check`
// features of any of their per_row steps non-zero: the valid items.
int valid_rows(const Scene& s, const char* key, int rows, int per_row, int check) {
  const SceneArray* a = s.find(key);
  if (!a || a->shape.empty()) return 0;
  const std::size_t f = std::size_t(a->shape.back());
  int n = 0;
  for (int r = 0; r < rows; ++r) {
    bool any = false;
    for (int i = 0; i < per_row && !any; ++i)
      for (int k = 0; k < check && !any; ++k) any = a->data[(std::size_t(r) * per_row + i) * f + std::size_t(k)] != 0;
    n += any;
  }
  return n;
}

// Multiply-adds of a mixer block on T tokens x C channels.
double mixer(double T, double C) { return 2 * T * T * C + 2 * T * C * C; }

// Multiply-adds of one item of a mixer encoder up to the mean-pool.
double item(double steps, double features, double T, double C, int depth) {
  return steps * (features * C + C * C) + T * steps * C + T * T * C + depth * mixer(T, C);
}

// The sub-encoders of every architecture on the scene's valid items (each
// sub-encoder skips the invalid ones: Session::agents, lanes, statics), their
// embeddings at the encoder's width, pos_emb on the context tokens, and the
// route encoder when any route point is set (Session::route).
double sub_encoders(const Config& c, const Scene& s) {
  const double W = c.encoder_width(), D = c.hidden_dim, Nc = c.context_tokens();
  const auto am = agent_mixer(c), lm = lane_mixer(c), rm = route_mixer(c);
  const int agents = valid_rows(s, "neighbor_agents_past", c.agent_num, c.time_len, 8);
  const int statics = valid_rows(s, "static_objects", c.static_objects_num, 1, kStaticFeatures);
  const int lanes = valid_rows(s, "lanes", c.lane_num, c.lane_len, 8);
  double e = agents * (item(c.time_len, 9, am.tokens, am.channels, am.depth) + 3 * am.channels + am.channels * W + W * W);
  e += lanes * (item(c.lane_len, 8, lm.tokens, lm.channels, lm.depth) + 4 * lm.channels + lm.channels * W + W * W);
  e += statics * (kStaticFeatures * W + W * W);
  e += Nc * 7 * W;
  if (valid_rows(s, "route_lanes", c.route_num, c.route_len, 4) > 0) {
    const double RP = double(c.route_num) * c.route_len;
    e += item(RP, 4, rm.tokens, rm.channels, 1) + rm.channels * D + D * D;
  }
  return e;
}

// Flow Planner (FLOW_PLANNER.md): the encode of the scene's valid items, the
// per-plan condition and modulation tables, and one evaluation of the
// velocity field per branch as a "denoiser call" (the decoder runs every
// token slot, padding masked, so its count does not depend on the scene).
PhaseFlops fp_flops(const Config& c, const Scene& s, const PlanOptions& o) {
  const double D = c.hidden_dim, E = c.encoder_dim, I = D, K = c.fp_chunks(), N = c.fp_tokens(), H = c.num_heads;
  const double n0 = c.agent_num + c.static_objects_num, n1 = c.lane_num, tok = c.token_dim();
  const int steps = o.steps.value_or(c.sampler.steps);
  const float w = o.cfg_weight.value_or(c.sampler.cfg_weight);
  PhaseFlops f;
  f.branches = w != 0.0f && w != 1.0f ? 2 : 1;
  f.calls = steps * (c.sampler.ode_method == OdeMethod::midpoint ? 2 : 1);
  // The scene is encoded once: the unconditional context is the conditional
  // one with the dropped tokens made padding (runtime/flow/encoder.cpp).
  f.encoder = 2 * sub_encoders(c, s);
  const double rows_w = n0 * E + n1 * E + K * D, rows_w2 = n0 * E * E + n1 * E * E + K * D * D;
  const double block = rows_w * 3 * I + N * I * N * H + 2 * N * N * I + rows_w * I + 8 * rows_w2;
  const double tail = (n0 + n1) * E * D + N * 12 * D * D + 2 * N * N * D + 2 * D * kFpPoolHidden;
  // preproj of the chunks once per evaluation (both branches read the same x).
  const double preproj = K * (tok * kFpPreprojHidden + kFpPreprojHidden * D);
  const double eval = c.decoder_depth * block + tail + K * (4 * D * D + 4 * D * tok);
  f.caches = 2 * f.calls *
             (kTimeFeatures * D + D * D + c.decoder_depth * (2 * 6 * E * D + 2 * K * 6 * D * D) + 2 * K * 2 * D * D);
  f.denoiser = 2 * (preproj + f.branches * eval);
  return f;
}

}  // namespace

PhaseFlops plan_flops(const Config& c, const Scene& s, const PlanOptions& o) {
  if (c.arch == Arch::fp) return fp_flops(c, s, o);
  const double D = c.hidden_dim, Nc = c.context_tokens();
  const bool dfp = c.arch == Arch::dfp;
  const int steps = o.steps.value_or(c.sampler.steps);
  const float w = o.cfg_weight.value_or(c.sampler.cfg_weight);
  PhaseFlops f;
  f.branches = dfp && w != 0.0f && w != 1.0f ? 2 : 1;
  f.calls = steps + 1;

  // Encoder: the valid items of each sub-encoder, the route, the fusion blocks.
  f.encoder = 2 * (sub_encoders(c, s) + c.encoder_depth * (Nc * 12 * D * D + 2 * Nc * Nc * D));

  // Caches: cross-attention K/V of C per block, the time embeddings and
  // modulations of every time of the schedule, the current token's preproj.
  const double tok = c.token_dim(), pre = tok * kPreprojHidden + kPreprojHidden * D;
  const double times = dfp ? 2.0 * (steps + 1) + 2 : steps + 1;
  const double ada = (dfp ? 9 : 6) * D * c.decoder_depth + 2 * D;
  f.caches = 2 * (c.decoder_depth * Nc * 2 * D * D + times * (kTimeFeatures * D + D * D + D * ada) + (dfp ? pre : 0));

  // One denoiser call with every active branch.
  if (dfp) {
    const double N = c.dfp_tokens(), M = f.branches * N;
    const double P = f.branches * c.history_chunks() + c.future_chunks();
    const double blocks = c.decoder_depth * (M * 14 * D * D + 2 * f.branches * N * N * D + 2 * M * Nc * D);
    f.denoiser = 2 * (P * pre + blocks + M * (4 * D * D + 4 * D * tok));
  } else {
    const double M = c.dp_agents();
    const double blocks = c.decoder_depth * (M * 22 * D * D + 2 * M * M * D + 2 * M * Nc * D);
    f.denoiser = 2 * (M * pre + blocks + M * (4 * D * D + 4 * D * tok));
  }
  return f;
}

}  // namespace dfp
