// The public description of a model: its architecture, sizes, normalisers
// and sampler defaults (MODEL.md sections 1, 2, 5, 7; FLOW_PLANNER.md for
// Flow Planner), what Model::config() returns and a Scene is shaped by. The
// runtime's own view of a model (tensors, graph, fixed widths) is
// model/config.h, which is not installed.
#pragma once

#include <dfp/export.h>

#include <map>
#include <string>
#include <vector>

namespace dfp {

// DFP, DP, and Flow Planner (FLOW_PLANNER.md: a flow-matching planner on
// DP's sub-encoders with a three-modality joint-attention decoder).
enum class Arch { dfp, dp, fp };
DFP_EXPORT const char* arch_name(Arch a);  // "dfp" / "dp" / "fp"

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

struct DFP_EXPORT Config {
  Arch arch = Arch::dfp;
  // hidden_dim, num_heads, ... predicted_neighbor_num (include/dfp/sizes.inc).
#define DFP_SIZE(name, dflt, ...) int name = dflt;
#include <dfp/sizes.inc>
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
  // Every size within its limits (include/dfp/sizes.inc), heads divide D, chunks
  // divide the history and the future, predicted neighbours <= agents, the
  // weights under kMaxWeightBytes, finite normalisers and sampler defaults;
  // throws dfp::Error naming the size or value otherwise.
  void validate() const;
  // "dfp-D192-H6-E3-L3-A32x21-S5-M70x20-R25x20-F80-h20-c20-s20" — the key of
  // the generated-kernel registry: every size that changes a kernel.
  std::string signature() const;
};

// The default sizes and sampler settings of an architecture: include/dfp/sizes.inc's
// defaults (DP's published configuration, DFP's chunks), and for Flow Planner
// its published configuration (D 256, 8 heads, depth 4; FLOW_PLANNER.md 1)
// with its sampler (4 midpoint steps, cfg_weight 1.8, temperature 1).
DFP_EXPORT Config default_config(Arch a);

}  // namespace dfp
