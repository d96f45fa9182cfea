// The per-item stack of a mixer encoder (MODEL.md section 3: agents, lanes,
// the route) as one team step: each member takes whole items and runs, per
// item, the channel MLP over its steps, the token MLP to the mixer's tokens,
// every mixer block and the mean over the tokens, with the item's
// activations in the member's scratch (they stay in L1/L2: no [items][T][C]
// buffer goes through memory between the blocks, and no barrier between
// them). A row's result does not depend on the rows beside it, so this gives
// the bits of running each op over every item at once.
//
// The policy M has the sizes (steps, features, tokens, channels) and
// linear<Site>() / layernorm() (runtime/blocks/generic.h or a generated set).
#pragma once

#include <cstddef>

#include "runtime/blocks/blocks.h"
#include "runtime/blocks/sites.h"
#include "runtime/core/team.h"

namespace dfp::blocks {

namespace mixer_detail {

// Slices per team member of the item loop: a member that finishes early
// takes the slices of one that was preempted.
inline constexpr int kSlicesPerMember = 4;

// y [rows][n] = act(W . z + b) (+ y) as a token MLP layer: the weights
// [rows][k] the A side, z [k][n] the row-major B side, b a row bias.
static inline kernels::LinearArgs token_layer(int rows, const float* w, int k, const float* b, const float* z, int n,
                                       kernels::Act act, bool accumulate, float* y) {
  kernels::LinearArgs a = linear_args(rows, w, k, nullptr, kernels::PackedLinear{z, nullptr, k, n, n}, y, n);
  a.e.act = act;
  a.e.row_bias = b;
  a.e.accumulate = accumulate;
  return a;
}

static inline kernels::LinearArgs channel_layer(int rows, const float* x, int ldx, const kernels::RowNorm* norm,
                                         const rt::Lin& l, kernels::Act act, bool accumulate, float* y, int ldy) {
  kernels::LinearArgs a = linear_args(rows, x, ldx, norm, l.p, y, ldy);
  a.e.act = act;
  a.e.accumulate = accumulate;
  return a;
}

// Mean over `tokens` rows of `channels` columns, in row order.
static inline void mean_rows(int tokens, int channels, const float* x, float* out) {
  for (int c = 0; c < channels; ++c) out[c] = 0.0f;
  for (int t = 0; t < tokens; ++t) {
    const float* row = x + std::size_t(t) * channels;
    for (int c = 0; c < channels; ++c) out[c] += row[c];
  }
  for (int c = 0; c < channels; ++c) out[c] /= float(tokens);
}

}  // namespace mixer_detail

// Scratch of one member: pre [steps][C], hid [max(steps, T)][C], x and z [T][C].
template <class M>
void mixer_item(const M& m, const rt::MixerEncoder& w, const float* feat, float* scratch, float* pooled) {
  using namespace mixer_detail;
  using kernels::Act;
  const int S = m.steps, F = m.features, T = m.tokens, C = m.channels;
  float* pre = scratch;
  float* hid = pre + std::size_t(S) * C;
  float* x = hid + std::size_t(S > T ? S : T) * C;
  float* z = x + std::size_t(T) * C;
  // channel_pre_project over the item's steps.
  m.template linear<Site::mix_pre_fc1>(channel_layer(S, feat, F, nullptr, w.channel_pre.fc1, Act::gelu_erf, false, hid, C));
  m.template linear<Site::mix_pre_fc2>(channel_layer(S, hid, C, nullptr, w.channel_pre.fc2, Act::none, false, pre, C));
  // token_pre_project: x = W2 . gelu(W1 . pre + b1) + b2.
  const rt::TokenMlp& tp = w.token_pre;
  m.template linear<Site::mix_tok_pre_fc1>(token_layer(tp.hidden, tp.w1, tp.in, tp.b1, pre, C, Act::gelu_erf, false, hid));
  m.template linear<Site::mix_tok_pre_fc2>(token_layer(tp.out, tp.w2, tp.hidden, tp.b2, hid, C, Act::none, false, x));
  for (const rt::Mixer& b : w.blocks) {
    // Token half: x += tokens_mlp(norm1(x)^T)^T, as W . norm1(x) (no transposes).
    m.layernorm(T, C, x, b.norm1, z);
    const rt::TokenMlp& t = b.tokens;
    m.template linear<Site::mix_tok_fc1>(token_layer(t.hidden, t.w1, t.in, t.b1, z, C, Act::gelu_erf, false, hid));
    m.template linear<Site::mix_tok_fc2>(token_layer(t.out, t.w2, t.hidden, t.b2, hid, C, Act::none, true, x));
    // Channel half: x += channels_mlp(norm2(x)), norm2 on the A side.
    const kernels::RowNorm n2{b.norm2.w, b.norm2.b};
    m.template linear<Site::mix_ch_fc1>(channel_layer(T, x, C, &n2, b.channels.fc1, Act::gelu_erf, false, hid, C));
    m.template linear<Site::mix_ch_fc2>(channel_layer(T, hid, C, nullptr, b.channels.fc2, Act::none, true, x, C));
  }
  mean_rows(T, C, x, pooled);
}

template <class M>
void mixer_items(const M& m, const MixerCall& c) {
  if (c.items <= 0) return;
  const long per_item = long(m.tokens) * m.channels * (m.steps + m.tokens) * 4;
  c.team->split(
      c.items, 1, long(c.items) * per_item,
      [&](int i0, int i1, int member) {
        for (int i = i0; i < i1; ++i)
          mixer_item(m, *c.w, c.feat + std::size_t(i) * m.steps * m.features, c.scratch[member],
                     c.pooled + std::size_t(i) * m.channels);
      },
      mixer_detail::kSlicesPerMember);
}

}  // namespace dfp::blocks
