// The tensor-list builder expected_tensors() and fp_expected_tensors() use:
// PyTorch's state_dict names and shapes of the layers both architectures are
// made of, appended in registration order.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "model/config.h"

namespace dfp::detail {

struct SpecList {
  std::vector<TensorSpec> v;
  void add(const std::string& n, std::vector<std::int64_t> s) { v.push_back({n, std::move(s)}); }
  void linear(const std::string& p, int in, int out, bool bias = true) {
    add(p + "weight", {out, in});
    if (bias) add(p + "bias", {out});
  }
  void norm(const std::string& p, int n) {
    add(p + "weight", {n});
    add(p + "bias", {n});
  }
  void mlp(const std::string& p, int in, int hidden, int out) {
    linear(p + "fc1.", in, hidden);
    linear(p + "fc2.", hidden, out);
  }
  void mha(const std::string& p, int d) {
    add(p + "in_proj_weight", {3 * d, d});
    add(p + "in_proj_bias", {3 * d});
    linear(p + "out_proj.", d, d);
  }
  // DFP's and DP's MixerBlock registers norm1, tokens_mlp, norm2, channels_mlp;
  // Flow Planner's norm1, channels_mlp, norm2, tokens_mlp.
  void mixer(const std::string& p, int tokens, int channels, bool channels_first = false) {
    norm(p + "norm1.", channels);
    if (channels_first) mlp(p + "channels_mlp.", channels, channels, channels);
    else mlp(p + "tokens_mlp.", tokens, tokens, tokens);
    norm(p + "norm2.", channels);
    if (channels_first) mlp(p + "tokens_mlp.", tokens, tokens, tokens);
    else mlp(p + "channels_mlp.", channels, channels, channels);
  }
};

}  // namespace dfp::detail
