// The buffers every pipeline shares, slices of the session's arena: the
// scene's inputs as normalised, and the sub-encoders' working set and
// outputs (DP's mixer encoders, which Flow Planner reuses at its width E),
// the route condition r. Sized for the worst case (every slot valid).
// The pipelines' own buffers (runtime/diffusion/buffers.h,
// runtime/flow/buffers.h) are reserved beside them. Internal to runtime/.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "model/config.h"
#include "runtime/core/arena.h"

namespace dfp {

struct SceneBuffers {
  // Normalised inputs.
  Buf ego, agents, statics, lanes, speed, has_speed, route;
  // Sub-encoders.
  Buf feat;                   // per-item features of the items being encoded (route: its points)
  std::vector<Buf> mix;       // per team member: a mixer item's activations
  std::vector<float*> mix_ptrs;
  Buf pooled, side, emb, ehid;  // per item: mean-pooled, side features, embedding, emb_project hidden
  std::vector<int> index;
  Buf tokens, pos, pe;        // context tokens [Nc][W], their positions [Nc][7], position embeddings
  std::vector<std::uint8_t> invalid;  // [Nc] 1 = padding
  Buf r, rhid;                // route condition [D], its emb_project hidden

  // Reserves every buffer for a model of config c on a team of `members`.
  // ehid_width, rhid_width: the hidden widths of the encoder's item MLPs
  // (emb_project, the static projection) and of the route's emb_project, as
  // the bound weights (the graph's ops) have them.
  void reserve_scene(Arena& arena, const Config& c, int members, std::vector<int> mixer_scratch, int ehid_width,
                     int rhid_width) {
    const std::size_t D = std::size_t(c.hidden_dim), Nc = std::size_t(c.context_tokens()),
                      T = std::size_t(c.time_len);
    const std::size_t A = std::size_t(c.agent_num), Ln = std::size_t(c.lane_num), S = std::size_t(c.static_objects_num);
    const std::size_t LL = std::size_t(c.lane_len), RP = std::size_t(c.route_num) * std::size_t(c.route_len);
    auto add = [&](Buf& b, std::size_t n, const char* what) { arena.reserve(b, n, what); };
    add(ego, kEgoFeatures, "ego_current_state");
    add(agents, A * T * kAgentFeatures, "neighbor_agents_past");
    add(statics, S * kStaticFeatures + 1, "static_objects");
    add(lanes, Ln * LL * kLaneFeatures, "lanes");
    add(speed, Ln, "lanes_speed_limit");
    add(has_speed, Ln, "lanes_has_speed_limit");
    add(route, RP * kLaneFeatures, "route_lanes");
    const std::size_t items = std::max({A, Ln, S, std::size_t(1)});
    // The encoder's token width (Flow Planner's E, else D) and the mixers' channels.
    const std::size_t W = std::max(D, std::size_t(c.encoder_width()));
    const std::size_t Ch = std::size_t(std::max({agent_mixer(c).channels, lane_mixer(c).channels, route_mixer(c).channels}));
    add(feat, std::max({A * T * 9, Ln * LL * 8, S * kStaticFeatures, RP * 4}), "encoder features");
    mix.resize(std::size_t(members));
    const int per_member = *std::max_element(mixer_scratch.begin(), mixer_scratch.end());
    for (Buf& m : mix) add(m, std::size_t(per_member), "mixer item scratch");
    add(pooled, items * Ch, "pooled items");
    add(side, items * 4, "item side features");
    add(emb, items * W, "item embeddings");
    add(ehid, items * std::size_t(ehid_width), "emb_project hidden");
    index.assign(items, 0);
    add(tokens, Nc * W, "encoder tokens");
    add(pos, Nc * 7, "token positions");
    add(pe, Nc * W, "position embeddings");
    invalid.assign(Nc, 0);
    add(r, D, "r");
    add(rhid, std::size_t(rhid_width), "route emb_project hidden");
  }
  // After Arena::commit().
  void point_scene() {
    for (Buf& m : mix) mix_ptrs.push_back(m.data());
  }
};

}  // namespace dfp
