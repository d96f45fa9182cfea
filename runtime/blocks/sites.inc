// Every linear layer as the blocks run it (a "site"): how its A side is
// formed, its activation and how it stores, and what its B side is. The one
// list the blocks (Site::name), the generator (which reads K and N of each
// site from the model's graph and emits a fixed-shape kernel per site, row
// count and ISA), the tests and the benchmarks expand.
//
// DFP_SITE(name, a_side, act, store, b)
//   a_side  rows | layernorm (the block's norm, adaLN-modulated where it says)
//   act     none | gelu_erf | gelu_tanh | silu
//   store   store (y = v) | accumulate (y += v) | gated (y += gate (.) v)
//   b       panels (a Linear's packed W^T) | tokens (a token MLP, W . Z: the
//           weight is the A side, the activations the row-major B side)
//
// Mixer encoders (agents, lanes, route), per item:
DFP_SITE(mix_pre_fc1,     rows,      gelu_erf,  store,      panels)  // channel_pre_project.fc1
DFP_SITE(mix_pre_fc2,     rows,      none,      store,      panels)  // channel_pre_project.fc2
DFP_SITE(mix_tok_pre_fc1, rows,      gelu_erf,  store,      tokens)  // token_pre_project.fc1
DFP_SITE(mix_tok_pre_fc2, rows,      none,      store,      tokens)  // token_pre_project.fc2
DFP_SITE(mix_tok_fc1,     rows,      gelu_erf,  store,      tokens)  // blocks.i.tokens_mlp.fc1 (of norm1)
DFP_SITE(mix_tok_fc2,     rows,      none,      accumulate, tokens)  // blocks.i.tokens_mlp.fc2, residual
DFP_SITE(mix_ch_fc1,      layernorm, gelu_erf,  store,      panels)  // norm2 -> blocks.i.channels_mlp.fc1
DFP_SITE(mix_ch_fc2,      rows,      none,      accumulate, panels)  // blocks.i.channels_mlp.fc2, residual
// Encoder fusion blocks (DP's SelfAttentionBlock):
DFP_SITE(fus_q,           layernorm, none,      store,      panels)  // norm1 -> attn.in_proj, Q columns
DFP_SITE(fus_kv,          rows,      none,      store,      panels)  // x -> attn.in_proj, K and V columns
DFP_SITE(fus_out,         rows,      none,      accumulate, panels)  // attn.out_proj, residual
DFP_SITE(fus_fc1,         layernorm, gelu_erf,  store,      panels)  // norm2 -> mlp.fc1
DFP_SITE(fus_fc2,         rows,      none,      accumulate, panels)  // mlp.fc2, residual
// Denoiser DiT blocks (DFP adaLN-Zero; DP where it says):
DFP_SITE(dit_qkv,         layernorm, none,      store,      panels)  // adaLN(norm1) -> attn.in_proj
DFP_SITE(dit_out,         rows,      none,      gated,      panels)  // attn.out_proj, h += gate1 (.)
DFP_SITE(dit_cross_q,     layernorm, none,      store,      panels)  // adaLN(norm2) (DP: norm3) -> cross_attn Q
DFP_SITE(dit_cross_out,   rows,      none,      gated,      panels)  // cross_attn.out_proj, h += gate2 (.)
DFP_SITE(dit_fc1,         layernorm, gelu_tanh, store,      panels)  // adaLN(norm3) (DP: norm2) -> mlp(1).fc1
DFP_SITE(dit_fc2,         rows,      none,      gated,      panels)  // mlp(1).fc2, h += gate (.)
DFP_SITE(dp_cross_out,    rows,      none,      store,      panels)  // DP: cross_attn.out_proj, h = (.)
DFP_SITE(dp_mlp2_fc1,     layernorm, gelu_tanh, store,      panels)  // DP: norm4 -> mlp2.fc1
DFP_SITE(dp_mlp2_fc2,     rows,      none,      store,      panels)  // DP: mlp2.fc2, h = (.)
// Final layer:
DFP_SITE(fin_proj1,       layernorm, gelu_tanh, store,      panels)  // proj.0 -> proj.1 (A: adaLN(norm_final(h)))
DFP_SITE(fin_proj4,       layernorm, none,      store,      panels)  // proj.3 -> proj.4
// Denoiser input:
DFP_SITE(pre_fc1,         rows,      gelu_erf,  store,      panels)  // preproj.fc1
DFP_SITE(pre_fc2,         rows,      none,      store,      panels)  // preproj.fc2
// Flow Planner's MMDiT blocks (runtime/blocks/mmdit.h), per modality: ctx =
// agents + static objects and lanes (width E, one kernel for both), traj =
// the trajectory chunks (width D). The adaLN'd A sides are
// RowNorm::table_affine (LN(x) * gamma + beta), rows known at run time.
DFP_SITE(mm_ctx_qkv,      layernorm, none,      store,      panels)  // joint_attn.in_proj.0/1
DFP_SITE(mm_traj_qkv,     layernorm, none,      store,      panels)  // joint_attn.in_proj.2
DFP_SITE(mm_taus,         rows,      none,      store,      panels)  // joint_attn.gen_taus
DFP_SITE(mm_ctx_out,      rows,      none,      gated,      panels)  // joint_attn.out_proj.0/1, H_m += ag (.)
DFP_SITE(mm_traj_out,     rows,      none,      gated,      panels)  // joint_attn.out_proj.2
DFP_SITE(mm_ctx_fc1,      layernorm, gelu_erf,  store,      panels)  // feedforwards.0/1.ffn.0
DFP_SITE(mm_traj_fc1,     layernorm, gelu_erf,  store,      panels)  // feedforwards.2.ffn.0
DFP_SITE(mm_ctx_fc2,      rows,      none,      gated,      panels)  // feedforwards.0/1.ffn.3, H_m += fg (.)
DFP_SITE(mm_traj_fc2,     rows,      none,      gated,      panels)  // feedforwards.2.ffn.3
// Flow Planner's decoder tail (fp_tail; PostFusion's attention block runs the fus_ sites):
DFP_SITE(fp_in_proj,      rows,      none,      store,      panels)  // agents_in_proj / lane_in_proj (E != D)
DFP_SITE(fp_pool_fc1,     layernorm, gelu_erf,  store,      panels)  // post_fusion.norm -> mlp.fc1 (one row)
DFP_SITE(fp_pool_fc2,     rows,      none,      store,      panels)  // post_fusion.mlp.fc2
