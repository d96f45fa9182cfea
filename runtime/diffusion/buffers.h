// The buffers of a DFP or DP session beside the scene's (runtime/core/
// scene_buffers.h), slices of its arena, sized for the worst case (every
// slot valid, the largest step count the planner allows): the fusion
// encoder and C, the cross-attention caches, the denoiser, the sampler.
// Internal to runtime/diffusion/.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "kernels/kernels.h"
#include "model/config.h"
#include "runtime/core/arena.h"
#include "runtime/core/scene_buffers.h"

namespace dfp {

struct DiffusionBuffers : SceneBuffers {
  // Fusion encoder.
  Buf qkv, attn_o, hidden, C;
  std::vector<std::uint8_t> mask;
  std::vector<Buf> kv;        // per decoder block [Nc][3D]: columns [D, 3D) hold K and V of C
  std::vector<Buf> kt;        // per decoder block K^T [D][packed_ld(Nc)], zero past column Nc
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

  // The scene's buffers (SceneBuffers::reserve_scene) and these: the
  // denoiser's rows and the sampler's states for `candidates` candidates
  // decoded together (Session::plan_candidates; 1: plan() alone);
  // table_rows: rows of the modulation tables, ada: a block's adaLN width.
  void reserve(Arena& arena, const Config& c, int members, int candidates, int table_rows, int ada,
               std::vector<int> mixer_scratch, int ehid_width, int rhid_width) {
    reserve_scene(arena, c, members, std::move(mixer_scratch), ehid_width, rhid_width);
    const std::size_t D = std::size_t(c.hidden_dim), Nc = std::size_t(c.context_tokens());
    auto add = [&](Buf& b, std::size_t n, const char* what) { arena.reserve(b, n, what); };
    add(qkv, Nc * 3 * D, "fusion qkv");
    add(attn_o, Nc * D, "fusion attention output");
    add(hidden, Nc * 4 * D, "fusion mlp hidden");
    add(C, Nc * D, "C");
    mask.assign(Nc, 0);
    const std::size_t ldkt = std::size_t(kernels::packed_ld(int(Nc)));
    const std::size_t cross = std::size_t(c.decoder_depth);
    kv.resize(cross);
    kt.resize(cross);
    for (std::size_t i = 0; i < cross; ++i) {
      add(kv[std::size_t(i)], Nc * 3 * D, "cross-attention K/V");
      add(kt[std::size_t(i)], D * ldkt, "cross-attention K^T");  // zeroed: the padding columns stay 0
    }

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
    point_scene();
    for (Buf& s : scratch) scratch_ptrs.push_back(s.data());
  }
};

}  // namespace dfp
