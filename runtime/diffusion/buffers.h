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
  Buf fusion_qkv, fusion_attn_out, fusion_hidden;  // a fusion block's working set
  Buf C;                      // the encoder's output [Nc][D]
  std::vector<std::uint8_t> mask;
  std::vector<Buf> kv;        // per decoder block [Nc][3D]: columns [D, 3D) hold K and V of C
  std::vector<Buf> kt;        // per decoder block K^T [D][packed_ld(Nc)], zero past column Nc
  // Denoiser.
  Buf denoiser_in, denoiser_out;         // the denoiser's input and output rows [M][token_dim]
  Buf tokens_h;                          // its token activations [M][D]
  Buf cond, cond_silu;                   // time conditioning y = r + t_embedder(t) and SiLU(y), per table row
  Buf time_features, time_hidden;        // sinusoidal features and the t_embedder's hidden, per table row
  Buf final_in, final_hidden;            // the final layer's A side [M][D] and MLP hidden [M][4D]
  Buf attn_qkv, cross_q, attn_out, mlp_hidden;  // a DiT block's working set
  Buf preproj_hidden;                    // the preproj MLP's hidden
  Buf block_mod, final_mod, gates;       // modulation tables (per block, final layer), per-row gates
  Buf preproj_in, preproj_out, current_preproj;  // preproj input/output, the current token's cached preproj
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
    add(fusion_qkv, Nc * 3 * D, "fusion qkv");
    add(fusion_attn_out, Nc * D, "fusion attention output");
    add(fusion_hidden, Nc * 4 * D, "fusion mlp hidden");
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
    add(denoiser_in, M * tok, "denoiser input");
    add(denoiser_out, M * tok, "denoiser output");
    add(tokens_h, M * D, "denoiser h");
    add(cond, TR * D, "time conditioning");
    add(cond_silu, TR * D, "SiLU(time conditioning)");
    add(time_features, TR * kTimeFeatures, "timestep features");
    add(time_hidden, TR * D, "timestep embedder hidden");
    add(block_mod, std::size_t(c.decoder_depth) * TR * std::size_t(ada), "modulation tables");
    add(final_mod, TR * 2 * D, "final layer modulation table");
    add(gates, M * 3 * D, "per-row gates");
    add(preproj_in, M * tok, "preproj input");
    add(preproj_out, M * D, "preproj output");
    add(current_preproj, D, "current token preproj");
    add(final_in, M * D, "final layer A side");
    add(attn_qkv, M * 3 * D, "denoiser qkv");
    add(cross_q, M * D, "cross-attention queries");
    add(attn_out, M * D, "attention output");
    add(mlp_hidden, M * 4 * D, "DiT mlp hidden");
    add(preproj_hidden, M * kPreprojHidden, "preproj hidden");
    add(final_hidden, M * 4 * D, "final layer hidden");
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
