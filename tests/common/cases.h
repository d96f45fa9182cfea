// Shared by the model and runtime tests: the golden cases in tests/data/
// (a copy of ../shared/golden/, never edited) and comparison helpers.
#pragma once

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "model/config.h"
#include "model/export.h"
#include "model/format.h"
#include "model/io/readers.h"
#include "model/model_file.h"
#include <dfp/planner.h>

namespace dfp::test {

inline std::string data(const std::string& rel) { return std::string(DFP_TEST_DATA) + "/" + rel; }

// The model file of a checkpoint folder (args.json and the weights file
// `weights` beside it), exported in memory.
inline std::vector<std::uint8_t> export_dir(const std::string& dir, const std::string& weights = "model.safetensors") {
  Config c = read_args_json(dir + "/args.json");
  auto sd = read_checkpoint(dir + "/" + weights, c);
  Weights w = weights_from_state_dict(c, sd, weights, nullptr);
  return build_model_file(c, w, "test");
}

// The model file of a golden case, exported in memory from its args.json and
// weights ("model.safetensors", "model.pth" or "model_full.pth").
inline std::vector<std::uint8_t> export_case(const std::string& name, const std::string& weights = "model.safetensors") {
  return export_dir(data(name), weights);
}

inline std::shared_ptr<const Model> load_case(const std::string& name) {
  static std::map<std::string, std::shared_ptr<const Model>> cache;
  auto& m = cache[name];
  if (!m) {
    auto bytes = export_case(name);
    m = Model::from_bytes(bytes.data(), bytes.size(), name);
  }
  return m;
}

// Golden tensors of a case, keyed "scene_<i>/<item>", widened to double.
class Golden {
 public:
  explicit Golden(const std::string& name) : m_(io::read_npz(data(name + "/golden.npz"))) {}
  std::vector<double> get(const std::string& key) const {
    auto it = m_.find(key);
    REQUIRE_MESSAGE(it != m_.end(), "golden key " << key);
    return it->second.to_f64();
  }
  std::vector<std::int64_t> shape(const std::string& key) const { return m_.at(key).shape; }

 private:
  io::TensorMap m_;
};

// A noise tape (.npz): DFP's x_T, eps_u, eps_g; DP's eps; Flow Planner's
// x_init (into x_T).
inline NoiseTape read_noise_tape(const std::string& path) {
  auto m = io::read_npz(path);
  NoiseTape t;
  if (m.count("x_init")) {
    t.x_T = m.at("x_init").to_f32();
  } else if (m.count("x_T")) {
    t.x_T = m.at("x_T").to_f32();
    t.eps_u = m.at("eps_u").to_f32();
    t.eps_g = m.at("eps_g").to_f32();
  } else {
    t.eps = m.at("eps").to_f32();
  }
  return t;
}

// A case's noise.npz.
inline NoiseTape noise_tape(const std::string& name) { return read_noise_tape(data(name + "/noise.npz")); }

// Largest |a - b|; a NaN anywhere counts as infinitely wrong.
template <class A>
double max_abs_diff(const A& a, const std::vector<double>& b) {
  REQUIRE(a.size() == b.size());
  double m = 0;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const double d = std::fabs(double(a[i]) - b[i]);
    if (std::isnan(d)) return INFINITY;
    m = std::max(m, d);
  }
  return m;
}

}  // namespace dfp::test
