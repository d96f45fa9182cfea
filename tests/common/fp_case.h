// Flow Planner's golden case fp_small (tests/data/fp_small: config.yaml,
// the official-layout model.pth): its config and its model file, built in
// memory. Its noise tape is test::noise_tape("fp_small") (tests/common/cases.h).
// Tests that include this link dfp_fp_config.
#pragma once

#include "model/fp_config.h"
#include "tests/common/cases.h"

namespace dfp::test {

inline Config fp_config(OdeMethod method = OdeMethod::midpoint, bool obs_normalized = true) {
  FpConfigOptions o;
  o.obs_normalized = obs_normalized;
  Config c = read_fp_config(data("fp_small/config.yaml"), o);
  c.sampler.ode_method = method;
  return c;
}

inline std::vector<std::uint8_t> fp_model_bytes(const Config& c) {
  const auto sd = read_checkpoint(data("fp_small/model.pth"), c);
  const Weights w = weights_from_state_dict(c, sd, "model.pth", nullptr);
  return build_model_file(c, w, "test");
}

inline std::shared_ptr<const Model> fp_model(const Config& c) {
  const auto bytes = fp_model_bytes(c);
  return Model::from_bytes(bytes.data(), bytes.size(), "fp_small");
}

}  // namespace dfp::test
