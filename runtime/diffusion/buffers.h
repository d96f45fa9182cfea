// Every buffer of a planner session, as slices of its arena (runtime/
// arena.h), sized for the worst case (every slot valid, the largest step
// count the planner allows). Internal to runtime/*.cpp.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "kernels/kernels.h"
#include "model/config.h"
#include "runtime/core/arena.h"
#include "runtime/core/session.h"

namespace dfp {

struct Session::Buffers {
  // Normalised inputs.
  Buf ego, agents, statics, lanes, speed, has_speed, route;
  // Encoder.
  Buf feat;                   // per-item features of the items being encoded (route: its points)
  std::vector<Buf> mix;       // per team member: a mixer item's activations
  std::vector<float*> mix_ptrs;
  Buf pooled, side, emb, ehid;  // per item: mean-pooled, side features, embedding, emb_project hidden
  std::vector<int> index;
  Buf tokens, pos, pe, qkv, attn_o, hidden, C;
  std::vector<std::uint8_t> invalid, mask;
  std::vector<Buf> kv;        // per decoder block [Nc][3D]: columns [D, 3D) hold K and V of C
  std::vector<Buf> kt;        // per decoder block K^T [D][packed_ld(Nc)], zero past column Nc
  Buf r, rhid;
  // Denoiser.
  Buf dx, dout, h, y, sy, tfeat, ttmp, a, dqkv, dq, do_, dhidden, phid, fin;
  Buf mtab, ftab, gates, px, hp, hcur;  // modulation tables, per-row gates, preproj cache
  std::vector<int> rowt;                // table row of each denoiser row
  std::vector<double> rtimes;           // time of each denoiser row
  std::vector<std::uint8_t> dmask;
  std::vector<Buf> scratch;             // per team member: attention scores
  std::vector<float*> scratch_ptrs;
  // Sampler.
  Buf state, x0, prev0, prev1, hist, cur, noise_T, noise_u, noise_g, fused, stitched;
  std::vector<double> times;

  // Reserves every buffer for a model of config c on a team of `members`,
  // the denoiser's rows and the sampler's states for `candidates` candidates
  // decoded together (Session::plan_candidates; 1: plan() alone).
  // ehid_width, rhid_width: the hidden widths of the encoder's item MLPs
  // (emb_project, the static projection) and of the route's emb_project, as
  // the bound weights (the graph's ops) have them.
  void reserve(Arena& arena, const Config& c, int members, int candidates, int table_rows, int ada,
               std::vector<int> mixer_scratch, int ehid_width, int rhid_width) {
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
    add(qkv, Nc * 3 * D, "fusion qkv");
    add(attn_o, Nc * D, "fusion attention output");
    add(hidden, Nc * 4 * D, "fusion mlp hidden");
    add(C, Nc * D, "C");
    invalid.assign(Nc, 0);
    mask.assign(Nc, 0);
    const std::size_t ldkt = std::size_t(kernels::packed_ld(int(Nc)));
    const std::size_t cross = c.arch == Arch::fp ? 0 : std::size_t(c.decoder_depth);  // Flow Planner has none
    kv.resize(cross);
    kt.resize(cross);
    for (std::size_t i = 0; i < cross; ++i) {
      add(kv[std::size_t(i)], Nc * 3 * D, "cross-attention K/V");
      add(kt[std::size_t(i)], D * ldkt, "cross-attention K^T");  // zeroed: the padding columns stay 0
    }
    add(r, D, "r");
    add(rhid, std::size_t(rhid_width), "route emb_project hidden");

    // M1: the rows of one candidate's denoiser call (DFP both branches, DP its
    // agents); M: of `candidates` together.
    const std::size_t M1 = std::size_t(c.arch == Arch::dfp ? 2 * c.dfp_tokens() : c.dp_agents());
    const std::size_t M = M1 * std::size_t(std::max(candidates, 1));
    const std::size_t tok = std::size_t(c.token_dim()), TR = std::size_t(table_rows);
    add(dx, M * tok, "denoiser input");
    add(dout, M * tok, "denoiser output");
    add(h, M * D, "denoiser h");
    add(y, TR * D, "time conditioning");
    add(sy, TR * D, "SiLU(time conditioning)");
    add(tfeat, TR * kTimeFeatures, "timestep features");
    add(ttmp, TR * D, "timestep embedder hidden");
    add(mtab, std::size_t(c.decoder_depth) * TR * std::size_t(ada), "modulation tables");
    add(ftab, TR * 2 * D, "final layer modulation table");
    add(gates, M * 3 * D, "per-row gates");
    add(px, M * tok, "preproj input");
    add(hp, M * D, "preproj output");
    add(hcur, D, "current token preproj");
    add(a, M * D, "final layer A side");
    add(dqkv, M * 3 * D, "denoiser qkv");
    add(dq, M * D, "cross-attention queries");
    add(do_, M * D, "attention output");
    add(dhidden, M * 4 * D, "DiT mlp hidden");
    add(phid, M * kPreprojHidden, "preproj hidden");
    add(fin, M * 4 * D, "final layer hidden");
    rowt.assign(M, 0);
    rtimes.assign(M, 0.0);
    dmask.assign(M, 0);
    scratch.resize(std::size_t(members));
    for (Buf& s : scratch) add(s, std::max({Nc, M, M * ldkt}) + 16, "attention scores");

    add(state, M * tok, "sampler state");
    add(x0, M * tok, "x0");
    add(prev0, M * tok, "solver history");
    add(prev1, M * tok, "solver history");
    add(hist, std::size_t(std::max(1, c.history_len)) * 4, "ego history");
    add(cur, std::size_t(c.dp_agents()) * 4 + 4, "current states");
    add(noise_T, M1 * tok, "noise x_T");  // one candidate's at a time
    add(noise_u, M1 * tok, "noise eps_u");
    add(noise_g, M1 * tok, "noise eps_g");
    add(fused, M * tok, "fused x0");
    add(stitched, std::size_t(c.dp_agents()) * std::size_t(c.future_len) * 4 + std::size_t(c.future_len) * 4,
        "stitched trajectory");
    times.assign(TR, 0.0);
  }
  // After Arena::commit().
  void point() {
    for (Buf& m : mix) mix_ptrs.push_back(m.data());
    for (Buf& s : scratch) scratch_ptrs.push_back(s.data());
  }
};

}  // namespace dfp
