// What a DFP or DP network is: its sizes, normalisers and sampler defaults
// (MODEL.md sections 1, 2, 5, 7), the tensors it must have and its graph.
// The expectations the loader checks a model file against come from here,
// never from the file.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace dfp {

// DFP, DP, and Flow Planner (FLOW_PLANNER.md: a flow-matching planner on
// DP's sub-encoders with a three-modality joint-attention decoder).
enum class Arch { dfp, dp, fp };
const char* arch_name(Arch a);  // "dfp" / "dp" / "fp"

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

struct Normalizer {
  std::vector<float> mean, std;
};

inline constexpr int kMaxSteps = 1000;  // denoising steps, a model's default or a plan's

// Flow Planner's ODE integrator, chunk assembly and CFG drop (FLOW_PLANNER.md 5).
enum class OdeMethod { midpoint = 0, euler = 1 };
enum class Assembly { average = 0, linear = 1 };
enum class CfgDrop { neighbors = 0, lanes = 1 };

struct SamplerDefaults {
  int steps = 10;
  float cfg_weight = 0.2f;
  float history_anneal_beta = 2.0f;
  float init_noise_std = 0.5f;   // DFP/DP sigma_init; Flow Planner: sample_temperature
  double t_0 = 1e-3;
  double t_max = 1.0;
  // Flow Planner only.
  OdeMethod ode_method = OdeMethod::midpoint;
  Assembly assembly = Assembly::average;
  CfgDrop cfg_drop = CfgDrop::neighbors;
  int cfg_neighbor_num = 10;     // the neighbour rows the unconditional branch drops
  // Whether the checkpoint saw normalised observations (upstream 5e8a46e and
  // later) or raw ones (before it): FLOW_PLANNER.md 3, "Raw switch".
  bool obs_normalized = true;
};

struct Config {
  Arch arch = Arch::dfp;
  // hidden_dim, num_heads, ... predicted_neighbor_num (model/sizes.inc).
#define DFP_SIZE(name, dflt, ...) int name = dflt;
#include "model/sizes.inc"
  // DFP: one entry (ego). DP: one per predicted agent (P entries).
  std::vector<Normalizer> state_normalizer;
  // Keyed by the .npz key.
  std::map<std::string, Normalizer, std::less<>> observation_normalizer;
  SamplerDefaults sampler;

  // Derived sizes.
  int context_tokens() const { return agent_num + static_objects_num + lane_num; }  // Nc
  int history_chunks() const { return history_len / chunk_len; }                     // N_H
  int future_chunks() const { return (future_len - chunk_len) / chunk_stride + 1; }  // N_F
  int dfp_tokens() const { return history_chunks() + 1 + future_chunks(); }          // N
  int dp_agents() const { return 1 + predicted_neighbor_num; }                       // P
  int fp_chunks() const { return (future_len - action_overlap) / (action_len - action_overlap); }  // K
  int fp_tokens() const { return context_tokens() + fp_chunks(); }                   // Flow Planner's N
  int token_dim() const {
    return arch == Arch::dfp ? 4 * chunk_len : arch == Arch::fp ? 4 * action_len : (1 + future_len) * 4;
  }
  int denoiser_tokens() const {
    return arch == Arch::dfp ? dfp_tokens() : arch == Arch::fp ? fp_chunks() : dp_agents();
  }
  // The encoder's token width: Flow Planner's E, else D.
  int encoder_width() const { return arch == Arch::fp ? encoder_dim : hidden_dim; }
  // A mixer encoder's depth, token and channel widths (DP's code fixes the
  // widths; Flow Planner's config sets them). The route has one mixer block.
  struct MixerDims {
    int depth, tokens, channels;
  };
  MixerDims agent_mixer() const {
    return arch == Arch::fp ? MixerDims{agent_mixer_depth, agent_mixer_tokens, agent_mixer_channels}
                            : MixerDims{encoder_depth, kMixerTokens, kMixerChannels};
  }
  MixerDims lane_mixer() const {
    return arch == Arch::fp ? MixerDims{lane_mixer_depth, lane_mixer_tokens, lane_mixer_channels}
                            : MixerDims{encoder_depth, kMixerTokens, kMixerChannels};
  }
  MixerDims route_mixer() const {
    return arch == Arch::fp ? MixerDims{1, route_mixer_tokens, route_mixer_channels}
                            : MixerDims{1, kRouteTokens, kRouteChannels};
  }

  // Every size within its limits (model/sizes.inc), heads divide D, chunks
  // divide the history and the future, predicted neighbours <= agents, the
  // weights under kMaxWeightBytes, finite normalisers and sampler defaults;
  // throws dfp::Error naming the size or value otherwise.
  void validate() const;
  // "dfp-D192-H6-E3-L3-A32x21-S5-M70x20-R25x20-F80-h20-c20-s20" — the key of
  // the generated-kernel registry: every size that changes a kernel.
  std::string signature() const;
};

// The default sizes and sampler settings of an architecture: model/sizes.inc's
// defaults (DP's published configuration, DFP's chunks), and for Flow Planner
// its published configuration (D 256, 8 heads, depth 4; FLOW_PLANNER.md 1)
// with its sampler (4 midpoint steps, cfg_weight 1.8, temperature 1).
Config default_config(Arch a);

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

// One entry of model/sizes.inc, for code that walks the sizes at run time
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
