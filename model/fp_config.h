// Flow Planner's run config: `<run>/.hydra/config.yaml` (Hydra's composition,
// saved with its interpolations unresolved) read into a Config: the sizes,
// normalisers and sampler settings of FLOW_PLANNER.md sections 1, 3, 5 and 8.
// Built as dfp_fp_config (libyaml-cpp), for the exporter and the generator;
// the runtime reads no YAML.
#pragma once

#include <string>

#include "model/config.h"

namespace dfp {

struct FpConfigOptions {
  // The raw-observation switch: false for checkpoints trained before
  // upstream 5e8a46e, which saw raw observations (FLOW_PLANNER.md 3).
  bool obs_normalized = true;
};

// Interpolations `${a.b}` (absolute), `${.x}` / `${..x}` (relative: one dot
// the node that contains the key, each further dot one level up) and string
// interpolation are resolved only where a key the exporter reads needs
// them, so resolvers (`${oc.env:...}`, `${now:...}`) elsewhere are never
// evaluated; one that is needed is an error naming the key. Rejected with the
// numbers (dfp::Error naming the key): neighbor_pred_num != 0, model_type !=
// x_start, a scheduler other than CondOTScheduler, with_ego_history true,
// enable_attn_dist != true, act_pe_type != fixed_sin, encoder slot counts that
// differ from the model's, widths that do not meet (the sub-encoders'
// hidden_dim and E, the route encoder's and D), future_len != 80, chunks that
// do not tile it, an unknown sample_method, assemble_method or cfg_type;
// nesting deeper than 32 interpolations (a cycle).
Config parse_fp_config(const std::string& text, const std::string& name, const FpConfigOptions& options = {});
Config read_fp_config(const std::string& path, const FpConfigOptions& options = {});

}  // namespace dfp
