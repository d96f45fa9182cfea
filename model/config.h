// The runtime's view of a DFP, DP or Flow Planner network beyond the public
// Config (<dfp/config.h>): the widths their code fixes, the tensors a model
// must have, the size table, the readers of args.json. The expectations the
// loader checks a model file against come from here, never from the file.
// Internal (not installed).
#pragma once

#include <dfp/config.h>

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace dfp {

// Widths DP's code fixes rather than configures (encoder.py, dit.py).
inline constexpr int kMixerTokens = 64;     // agent/lane token_pre_project out
inline constexpr int kMixerChannels = 128;  // agent/lane channel_pre_project out
inline constexpr int kRouteTokens = 32;
inline constexpr int kRouteChannels = 64;
inline constexpr int kPreprojHidden = 512;
inline constexpr int kTimeFeatures = 256;   // sinusoidal features of the timestep embedder
inline constexpr int kAgentFeatures = 11, kStaticFeatures = 10, kLaneFeatures = 12, kEgoFeatures = 10;
// Flow Planner's constants that live only in its code (FLOW_PLANNER.md 1).
inline constexpr int kFpPreprojHidden = 256;    // preproj Mlp(4L -> 256 -> D)
inline constexpr int kFpPoolHidden = 256;       // PostFusion's pooled Mlp(D -> 256 -> D), not D
inline constexpr double kFpTimePeriod = 10.0;   // the time embedding's max_period
inline constexpr double kFpActionPeBase = 100.0;
inline constexpr int kFpFutureLen = 80;         // the encoder counts its chunk tokens with this default

// A mixer encoder's depth, token and channel widths (DP's code fixes the
// widths; Flow Planner's config sets them). The route has one mixer block.
struct MixerDims {
  int depth, tokens, channels;
};
inline MixerDims agent_mixer(const Config& c) {
  return c.arch == Arch::fp ? MixerDims{c.agent_mixer_depth, c.agent_mixer_tokens, c.agent_mixer_channels}
                            : MixerDims{c.encoder_depth, kMixerTokens, kMixerChannels};
}
inline MixerDims lane_mixer(const Config& c) {
  return c.arch == Arch::fp ? MixerDims{c.lane_mixer_depth, c.lane_mixer_tokens, c.lane_mixer_channels}
                            : MixerDims{c.encoder_depth, kMixerTokens, kMixerChannels};
}
inline MixerDims route_mixer(const Config& c) {
  return c.arch == Arch::fp ? MixerDims{1, c.route_mixer_tokens, c.route_mixer_channels}
                            : MixerDims{1, kRouteTokens, kRouteChannels};
}

// A view of a static table. A C++17 stand-in for std::span (the header is
// part of the installed API).
template <class T>
struct StaticTable {
  const T* first;
  std::size_t count;
  const T* begin() const { return first; }
  const T* end() const { return first + count; }
  std::size_t size() const { return count; }
};

// One entry of include/dfp/sizes.inc, for code that walks the sizes at run time
// (validation, args.json, dfp-export's flags, dfp-codegen's sizes=).
enum class SizeArch { all, dfp, dp, fp, dfp_dp };
struct SizeField {
  const char* name;
  int Config::*member;
  int dflt, min, max;
  SizeArch arch;
  const char* sig;  // Config::signature() prints sig, then value + sig_add
  int sig_add;
  bool used_by(Arch a) const {
    switch (arch) {
      case SizeArch::all: return true;
      case SizeArch::dfp: return a == Arch::dfp;
      case SizeArch::dp: return a == Arch::dp;
      case SizeArch::fp: return a == Arch::fp;
      case SizeArch::dfp_dp: return a != Arch::fp;
    }
    return false;
  }
};
StaticTable<SizeField> size_fields();
const SizeField* find_size(std::string_view name);  // nullptr if there is none of that name

// Bounds of what the sizes may need together (docs/reliability.md, "Limits"):
// the weights of a model must fit one FlatBuffers buffer.
inline constexpr std::uint64_t kMaxWeightBytes = (std::uint64_t(1) << 31) - (std::uint64_t(1) << 24);

// Reads DP's args.json (plus the DFP keys). Missing sizes, unknown
// architecture, diffusion_model_type other than x_start, misshaped normaliser
// statistics: dfp::Error naming the key and the expected value.
Config parse_args_json(const std::string& text, const std::string& name);
Config read_args_json(const std::string& path);

// Observation keys in the order of MODEL.md section 2, with their feature count.
struct ObservationKey {
  const char* key;
  int features;
  bool normalized;  // has stats in args.json
};
// A view of a static table: no allocation (plan() validates scenes with it).
using ObservationKeys = StaticTable<ObservationKey>;
ObservationKeys observation_keys(Arch a);

struct TensorSpec {
  std::string name;
  std::vector<std::int64_t> shape;
};
inline bool operator==(const TensorSpec& a, const TensorSpec& b) { return a.name == b.name && a.shape == b.shape; }
// Every tensor of a network of these sizes, in PyTorch's state_dict() order
// (the model file's order, and its weights checksum's): a walk over the
// tensors the ops of build_graph(c) read (model/graph.h).
std::vector<TensorSpec> expected_tensors(const Config& c);
// Their fp32 bytes together (sizes within their limits: no overflow).
std::uint64_t weight_bytes(const Config& c);

}  // namespace dfp
