// One scene in DP's ego-centric layout (docs/scene.md: every key, shape,
// unit, frame and feature, and what is validated): the raw, un-normalised
// arrays by their .npz key. Fill it from memory with set() or read it from a
// DP .npz; Planner::plan checks every array against the model.
//
// A scene built for a model (Scene(model->config())) holds storage for every
// key the model reads at its expected shape: refreshing it every cycle with
// set() copies into that storage and allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <dfp/config.h>
#include <dfp/export.h>

namespace dfp {

struct SceneArray {
  std::vector<std::int64_t> shape;
  std::vector<float> data;  // C order
};

class DFP_EXPORT Scene {
 public:
  // An empty scene of no particular model: each key gets its storage at its
  // first set() (later set()s of the same size reuse it).
  Scene() = default;
  // A scene sized for the model `c`: storage for every key the model reads
  // (docs/scene.md), at its expected shape. A key counts as missing until it
  // is set.
  explicit Scene(const Config& c);

  // Copies `count` floats (C order, shape shape[0 .. rank)) under `key`.
  // Allocates nothing when the key already has storage for `count` values
  // and `rank` dimensions (a sized scene, or a key set before). A negative
  // dimension or a count other than the shape's product is a dfp::Error
  // naming the key; whether key and shape suit the model is checked by
  // validate() (plan() calls it).
  void set(std::string_view key, const float* data, std::size_t count, const std::int64_t* shape,
           std::size_t rank);
  void set(std::string_view key, const std::vector<float>& data, const std::vector<std::int64_t>& shape) {
    set(key, data.data(), data.size(), shape.data(), shape.size());
  }
  void set(std::string_view key, const std::vector<float>& data, std::initializer_list<std::int64_t> shape) {
    set(key, data.data(), data.size(), shape.begin(), shape.size());
  }
  const SceneArray* find(std::string_view key) const;  // nullptr until set; no allocation
  // Every key set so far.
  const std::map<std::string, SceneArray, std::less<>>& arrays() const { return arrays_; }

  // Reads the keys the architecture uses from a DP .npz into a scene sized
  // for `c`; bool arrays (lanes_has_speed_limit) become 0/1. DP's other keys
  // (map_name, token, the futures, route speed limits; ego_agent_past for a
  // DP model) are skipped; any other key is a dfp::Error naming it (a
  // misspelt or foreign file). A missing key, a key of a dtype the reader
  // does not take, or a shape that does not match `c` is a dfp::Error naming
  // the key, the expected and the actual shape; then validate().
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
  std::map<std::string, SceneArray, std::less<>> arrays_;  // the keys set
  std::map<std::string, SceneArray, std::less<>> spare_;   // storage of a sized scene's keys not set yet
};

// Expected shape of a key for the model's sizes (ego_agent_past: [time_len, 4];
// validate() also takes more than 4 features); dfp::Error for a key no
// architecture reads.
DFP_EXPORT std::vector<std::int64_t> scene_shape(const Config& c, const std::string& key);

// The keys a DP .npz may carry that no model reads (skipped by from_npz).
DFP_EXPORT bool is_ignored_scene_key(std::string_view key);

}  // namespace dfp
