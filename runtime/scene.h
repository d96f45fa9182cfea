// One scene in DP's ego-centric layout (MODEL.md section 2): the raw,
// un-normalised arrays by their .npz key. Fill it from memory with set() or
// read it from a DP .npz; Planner::plan checks every array against the model.
#pragma once

#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "model/config.h"

namespace dfp {

struct SceneArray {
  std::vector<std::int64_t> shape;
  std::vector<float> data;  // C order
};

class Scene {
 public:
  // Copies `data` (C order, shape `shape`) under `key`.
  void set(const std::string& key, std::span<const float> data, std::vector<std::int64_t> shape);
  const SceneArray* find(std::string_view key) const;  // no allocation
  const std::map<std::string, SceneArray, std::less<>>& arrays() const { return arrays_; }

  // Reads the keys the architecture uses from a DP .npz; bool arrays
  // (lanes_has_speed_limit) become 0/1, non-numeric ones (map_name, token)
  // and keys the model does not use are skipped. A missing key or a shape
  // that does not match `c` is a dfp::Error naming the key, the expected
  // and the actual shape.
  static Scene from_npz(const std::string& path, const Config& c);
  // A scene with every slot of `c` valid (agents, static objects, lanes,
  // route): the worst case a planner is sized for. Deterministic in `seed`.
  static Scene worst_case(const Config& c, std::uint64_t seed = 1);

  // Throws dfp::Error naming the key, the index and the value when a key is
  // missing or misshaped, holds NaN/Inf, a heading (cos, sin) of a non-padding
  // row is not a unit vector (+- 0.1), a position lies more than 1000 m away,
  // or lanes_has_speed_limit is not 0/1. Allocates nothing when the scene is
  // good (plan() calls it).
  void validate(const Config& c) const;

 private:
  std::map<std::string, SceneArray, std::less<>> arrays_;
};

// Expected shape of every key for the model's sizes.
std::vector<std::int64_t> scene_shape(const Config& c, const std::string& key);

}  // namespace dfp
