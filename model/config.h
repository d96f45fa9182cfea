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

enum class Arch { dfp, dp };
const char* arch_name(Arch a);  // "dfp" / "dp"

// Widths DP's code fixes rather than configures (encoder.py, dit.py).
inline constexpr int kMixerTokens = 64;     // agent/lane token_pre_project out
inline constexpr int kMixerChannels = 128;  // agent/lane channel_pre_project out
inline constexpr int kRouteTokens = 32;
inline constexpr int kRouteChannels = 64;
inline constexpr int kPreprojHidden = 512;
inline constexpr int kTimeFeatures = 256;   // sinusoidal features of the timestep embedder
inline constexpr int kAgentFeatures = 11, kStaticFeatures = 10, kLaneFeatures = 12, kEgoFeatures = 10;

struct Normalizer {
  std::vector<float> mean, std;
};

inline constexpr int kMaxSteps = 1000;  // denoising steps, a model's default or a plan's

struct SamplerDefaults {
  int steps = 10;
  float cfg_weight = 0.2f;
  float history_anneal_beta = 2.0f;
  float init_noise_std = 0.5f;
  double t_0 = 1e-3;
  double t_max = 1.0;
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
  int token_dim() const { return arch == Arch::dfp ? 4 * chunk_len : (1 + future_len) * 4; }
  int denoiser_tokens() const { return arch == Arch::dfp ? dfp_tokens() : dp_agents(); }

  // Every size within its limits (model/sizes.inc), heads divide D, chunks
  // divide the history and the future, predicted neighbours <= agents, the
  // weights under kMaxWeightBytes, finite normalisers and sampler defaults;
  // throws dfp::Error naming the size or value otherwise.
  void validate() const;
  // "dfp-D192-H6-E3-L3-A32x21-S5-M70x20-R25x20-F80-h20-c20-s20" — the key of
  // the generated-kernel registry: every size that changes a kernel.
  std::string signature() const;
};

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
enum class SizeArch { all, dfp, dp };
struct SizeField {
  const char* name;
  int Config::*member;
  int dflt, min, max;
  SizeArch arch;
  const char* sig;  // Config::signature() prints sig, then value + sig_add
  int sig_add;
  bool used_by(Arch a) const { return arch == SizeArch::all || (arch == SizeArch::dfp) == (a == Arch::dfp); }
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
// Every tensor the architecture needs, in a fixed order.
std::vector<TensorSpec> expected_tensors(const Config& c);
// Their fp32 bytes together (sizes within their limits: no overflow).
std::uint64_t weight_bytes(const Config& c);

}  // namespace dfp
