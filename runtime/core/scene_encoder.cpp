// DP's sub-encoders (MODEL.md 3), which every architecture runs on the
// normalised scene (Flow Planner at its width E): the agents', static
// objects' and lanes' context tokens, their positions and invalid flags,
// pos_emb on the valid tokens, and the route condition r.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "runtime/core/session.h"
#include "runtime/core/session_util.h"

namespace dfp {

using session_util::any_nonzero;

namespace {

kernels::Epilogue accumulate() {
  kernels::Epilogue e;
  e.accumulate = true;
  return e;
}

}  // namespace

void Session::normalise_inputs(const Scene& scene, bool apply) {
  SceneBuffers& b = *b_;
  auto obs = [&](const char* key, float* out, int features) {
    session_util::normalise_observation(scene, c_, key, out, features, apply);
  };
  obs("neighbor_agents_past", b.agents.data(), kAgentFeatures);
  obs("static_objects", b.statics.data(), kStaticFeatures);
  obs("lanes", b.lanes.data(), kLaneFeatures);
  obs("lanes_speed_limit", b.speed.data(), 1);
  obs("lanes_has_speed_limit", b.has_speed.data(), 1);
  obs("route_lanes", b.route.data(), kLaneFeatures);
}

// The sub-encoders' context tokens (width c.encoder_width()), their
// positions and invalid flags, from cleared buffers: agents, statics, lanes.
void Session::scene_tokens() {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  const int W = c.encoder_width(), Nc = c.context_tokens();
  float* tokens = b.tokens.data();
  float* pos = b.pos.data();
  std::memset(tokens, 0, sizeof(float) * std::size_t(Nc) * W);
  std::memset(pos, 0, sizeof(float) * std::size_t(Nc) * 7);
  std::fill(b.invalid.begin(), b.invalid.end(), std::uint8_t(1));
  agents(tokens, pos);
  statics(tokens, pos + std::size_t(c.agent_num) * 7);
  lanes(tokens, pos + std::size_t(c.agent_num + c.static_objects_num) * 7);
  if (block_trace_) {  // each sub-encoder's token rows
    trace_block("encoder.agents", tokens, std::size_t(c.agent_num) * W);
    trace_block("encoder.statics", tokens + std::size_t(c.agent_num) * W, std::size_t(c.static_objects_num) * W);
    trace_block("encoder.lanes", tokens + std::size_t(c.agent_num + c.static_objects_num) * W,
                std::size_t(c.lane_num) * W);
  }
}

// Agents: step valid = any of the first 8 features non-zero; features = the
// first 8 and the step-valid flag; position = last step's x, y, cos, sin, (1, 0, 0).
void Session::agents(float* tokens, float* pos) {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  const int T = c.time_len, Ch = agent_sizes_.channels;
  int n = 0;
  for (int a = 0; a < c.agent_num; ++a) {
    const float* ag = b.agents.data() + std::size_t(a) * T * kAgentFeatures;
    bool valid = false;
    for (int t = 0; t < T; ++t) {
      const float* st = ag + std::size_t(t) * kAgentFeatures;
      const bool sv = any_nonzero(st, 8);
      valid |= sv;
      float* f = b.feat.data() + (std::size_t(n) * T + t) * 9;
      std::memcpy(f, st, 8 * sizeof(float));
      f[8] = sv ? 1.0f : 0.0f;
    }
    if (!valid) continue;
    const float* last = ag + std::size_t(T - 1) * kAgentFeatures;
    std::memcpy(b.side.data() + std::size_t(n) * 3, last + 8, 3 * sizeof(float));
    float* p = pos + std::size_t(a) * 7;
    std::memcpy(p, last, 4 * sizeof(float));
    p[4] = 1.0f;
    b.invalid[std::size_t(a)] = 0;
    b.index[std::size_t(n++)] = a;
  }
  if (n == 0) return;
  set_->agents({&w_.agents, &agent_sizes_, n, b.feat.data(), b.pooled.data(), b.mix_ptrs.data(), &team_});
  linear(n, b.side.data(), 3, w_.agents.type_emb, accumulate(), b.pooled.data(), Ch, 0, Ch);
  embed_items(w_.agents, Ch, n, tokens);
}

// The pooled items [n][channels] of a mixer encoder -> norm -> emb_project ->
// their token rows (b.index[i] from `tokens`).
void Session::embed_items(const rt::MixerEncoder& w, int channels, int n, float* tokens) {
  SceneBuffers& b = *b_;
  const int D = c_.encoder_width();
  const kernels::RowNorm norm{w.norm.w, w.norm.b};
  mlp(n, b.pooled.data(), channels, w.emb_project, b.ehid, "emb_project", b.emb.data(), D, &norm);
  for (int i = 0; i < n; ++i)
    std::memcpy(tokens + std::size_t(b.index[std::size_t(i)]) * D, b.emb.data() + std::size_t(i) * D,
                sizeof(float) * D);
}

// Static objects: valid = any of the 10 features non-zero; position x, y, cos, sin, (0, 1, 0).
void Session::statics(float* tokens, float* pos) {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  const int D = c.encoder_width(), s0 = c.agent_num;
  int n = 0;
  for (int i = 0; i < c.static_objects_num; ++i) {
    const float* o = b.statics.data() + std::size_t(i) * kStaticFeatures;
    if (!any_nonzero(o, kStaticFeatures)) continue;
    std::memcpy(b.feat.data() + std::size_t(n) * kStaticFeatures, o, sizeof(float) * kStaticFeatures);
    float* p = pos + std::size_t(i) * 7;
    std::memcpy(p, o, 4 * sizeof(float));
    p[5] = 1.0f;
    b.invalid[std::size_t(s0 + i)] = 0;
    b.index[std::size_t(n++)] = s0 + i;
  }
  if (n == 0) return;
  mlp(n, b.feat.data(), kStaticFeatures, w_.statics, b.ehid, "static objects' projection", b.emb.data(), D);
  for (int i = 0; i < n; ++i)
    std::memcpy(tokens + std::size_t(b.index[std::size_t(i)]) * D, b.emb.data() + std::size_t(i) * D,
                sizeof(float) * D);
}

// Lanes: step valid = any of the first 8 features non-zero; features = the
// first 8; + speed limit (or the unknown-speed embedding) + traffic light at
// step 0; position = the middle point's x, y and heading, (0, 0, 1).
void Session::lanes(float* tokens, float* pos) {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  const int D = c.encoder_width(), LL = c.lane_len, Ch = lane_sizes_.channels, l0 = c.agent_num + c.static_objects_num;
  int n = 0;
  for (int l = 0; l < c.lane_num; ++l) {
    const float* ln = b.lanes.data() + std::size_t(l) * LL * kLaneFeatures;
    bool valid = false;
    for (int t = 0; t < LL; ++t) {
      const float* st = ln + std::size_t(t) * kLaneFeatures;
      valid |= any_nonzero(st, 8);
      std::memcpy(b.feat.data() + (std::size_t(n) * LL + t) * 8, st, 8 * sizeof(float));
    }
    if (!valid) continue;
    std::memcpy(b.side.data() + std::size_t(n) * 4, ln + 8, 4 * sizeof(float));  // traffic light at step 0
    const float* mid = ln + std::size_t(LL / 2) * kLaneFeatures;
    float* p = pos + std::size_t(l) * 7;
    const double h = std::atan2(double(mid[3]), double(mid[2]));
    p[0] = mid[0], p[1] = mid[1], p[2] = float(std::cos(h)), p[3] = float(std::sin(h)), p[6] = 1.0f;
    b.invalid[std::size_t(l0 + l)] = 0;
    b.index[std::size_t(n++)] = l;
  }
  if (n == 0) return;
  set_->lanes({&w_.lanes, &lane_sizes_, n, b.feat.data(), b.pooled.data(), b.mix_ptrs.data(), &team_});
  const rt::Lin& sp = w_.lanes.speed_emb;
  for (int i = 0; i < n; ++i) {
    const int l = b.index[std::size_t(i)];
    float* p = b.pooled.data() + std::size_t(i) * Ch;
    if (b.has_speed.data()[l] != 0.0f) {
      // Linear(1 -> 128): the packed W^T is one row.
      const float v = b.speed.data()[l];
      for (int ch = 0; ch < Ch; ++ch) p[ch] += sp.p.wt[ch] * v + sp.p.bias[ch];
    } else {
      for (int ch = 0; ch < Ch; ++ch) p[ch] += w_.lanes.unknown_speed[ch];
    }
  }
  linear(n, b.side.data(), 4, w_.lanes.traffic_emb, accumulate(), b.pooled.data(), Ch, 0, Ch);
  embed_items(w_.lanes, Ch, n, tokens + std::size_t(l0) * D);
}

// The scene tokens + pos_emb(position) on the valid ones (every architecture,
// at c.encoder_width()).
void Session::add_pos_emb() {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  const int W = c.encoder_width(), Nc = c.context_tokens();
  float* tokens = b.tokens.data();
  linear(Nc, b.pos.data(), 7, w_.pos_emb, kernels::Epilogue{}, b.pe.data(), W, 0, W);
  for (int i = 0; i < Nc; ++i) {
    if (b.invalid[std::size_t(i)]) continue;
    float* t = tokens + std::size_t(i) * W;
    const float* e = b.pe.data() + std::size_t(i) * W;
    for (int d = 0; d < W; ++d) t[d] += e[d];
  }
}

// Route: the first 4 features of every route point as one item of the
// mixer encoder, then norm and emb_project; all points zero -> r = 0.
void Session::route() {
  const Config& c = c_;
  SceneBuffers& b = *b_;
  const int D = c.hidden_dim, RP = c.route_num * c.route_len, Ch = route_sizes_.channels;
  bool any = false;
  for (int i = 0; i < RP; ++i) {
    const float* src = b.route.data() + std::size_t(i) * kLaneFeatures;
    std::memcpy(b.feat.data() + std::size_t(i) * 4, src, 4 * sizeof(float));
    any |= any_nonzero(src, 4);
  }
  if (!any) {
    std::memset(b.r.data(), 0, sizeof(float) * D);
    return;
  }
  float* pooled = b.pooled.data();
  set_->route({&w_.route, &route_sizes_, 1, b.feat.data(), pooled, b.mix_ptrs.data(), &team_});
  const kernels::RowNorm norm{w_.route.norm.w, w_.route.norm.b};
  mlp(1, pooled, Ch, w_.route.emb_project, b.rhid, "route emb_project", b.r.data(), D, &norm);
}

}  // namespace dfp
