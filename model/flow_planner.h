// What a Flow Planner network is (FLOW_PLANNER.md, upstream
// DiffusionAD/Flow-Planner at 2325849): its tensors in state_dict() order.
// Its graph is model/graph.cpp's; its .hydra/config.yaml reader is
// model/fp_config.h (a library of its own: the runtime reads no YAML).
#pragma once

#include <string>
#include <vector>

#include "model/config.h"

namespace dfp {

// Every tensor of a Flow Planner checkpoint of these sizes, in the official
// state_dict() order (the `action_pe` buffer included; agents_in_proj and
// lane_in_proj only when E != D).
std::vector<TensorSpec> fp_expected_tensors(const Config& c);

}  // namespace dfp
