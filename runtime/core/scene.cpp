#include <dfp/scene.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

#include <dfp/error.h>
#include "model/io/readers.h"
#include "runtime/core/input_checks.h"

namespace dfp {

namespace {

// Beyond these a value is no scene DP was trained on: a frame error, a unit
// error (cm, lat/lon) or a corrupted message, never traffic.
constexpr double kMaxPosition = 1000.0;      // metres from the ego, |x| and |y|
constexpr double kHeadingTolerance = 0.1;    // allowed | |(cos, sin)| - 1 |
// Any feature: a position (within kMaxPosition, checked first), an offset
// between two, a speed, a size, a flag, a speed limit. Past this a value is a
// corrupted message: fuzz_c_scene found a lane feature of -3e38 that passed
// every check, and the encoder overflowed to a NaN plan.
constexpr double kMaxFeature = 10000.0;

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

// "neighbor_agents_past[3][20]": the indices of row `row` over every axis but
// the last (the features); a 1-D array is one row and keeps its bare key.
std::string row_name(const std::string& key, const std::vector<std::int64_t>& shape, std::size_t row) {
  std::vector<std::int64_t> idx(shape.size() - 1);
  for (std::size_t d = idx.size(); d-- > 0;) {
    idx[d] = std::int64_t(row % std::size_t(shape[d]));
    row /= std::size_t(shape[d]);
  }
  std::string s = key;
  for (auto i : idx) s += "[" + std::to_string(i) + "]";
  return s;
}

// What validate() checks in the rows of a key beyond finiteness (MODEL.md
// section 2). A row whose first `kinematic` features are all zero is padding
// and skips the heading check: agents and static objects may keep their type
// one-hot on padded steps. Lanes' features 2, 3 are direction vectors, not
// unit headings.
struct RowRule {
  const char* key;
  int kinematic;  // leading features that decide padding; 0 = the whole row
  bool heading;   // features 2, 3 are (cos, sin)
};
constexpr RowRule kRowRules[] = {
    {"ego_current_state", 0, true}, {"ego_agent_past", 0, true}, {"neighbor_agents_past", 8, true},
    {"static_objects", 6, true},    {"lanes", 0, false},          {"route_lanes", 0, false},
};

}  // namespace

namespace {

// The expected shape of `key` into d[0..3); returns the rank (0: unknown key).
// No allocation: validate() runs inside plan().
int scene_dims(const Config& c, std::string_view key, std::int64_t d[3]) {
  auto set = [d](std::initializer_list<std::int64_t> v) {
    int n = 0;
    for (auto x : v) d[n++] = x;
    return n;
  };
  if (key == "ego_current_state") return set({kEgoFeatures});
  if (key == "ego_agent_past") return set({c.time_len, 4});
  if (key == "neighbor_agents_past") return set({c.agent_num, c.time_len, kAgentFeatures});
  if (key == "static_objects") return set({c.static_objects_num, kStaticFeatures});
  if (key == "lanes") return set({c.lane_num, c.lane_len, kLaneFeatures});
  if (key == "lanes_speed_limit") return set({c.lane_num, 1});
  if (key == "lanes_has_speed_limit") return set({c.lane_num, 1});
  if (key == "route_lanes") return set({c.route_num, c.route_len, kLaneFeatures});
  return 0;
}

}  // namespace

std::vector<std::int64_t> scene_shape(const Config& c, const std::string& key) {
  std::int64_t d[3];
  const int n = scene_dims(c, key, d);
  if (n == 0) throw Error("unknown scene key '" + key + "'");
  return std::vector<std::int64_t>(d, d + n);
}

Scene::Scene(const Config& c) {
  for (const auto& k : observation_keys(c.arch)) {
    SceneArray a;
    a.shape = scene_shape(c, k.key);
    std::size_t n = 1;
    for (auto d : a.shape) n *= std::size_t(d);
    a.data.assign(n, 0.0f);
    spare_.emplace(k.key, std::move(a));
  }
}

void Scene::set(std::string_view key, const float* data, std::size_t count, const std::int64_t* shape,
                std::size_t rank) {
  if (rank > 0 && !shape) throw Error("scene key '" + std::string(key) + "': no shape for rank " + std::to_string(rank));
  auto shape_str = [&] { return io::shape_str(std::vector<std::int64_t>(shape, shape + rank)); };
  std::size_t n = 1;
  for (std::size_t i = 0; i < rank; ++i) {
    if (shape[i] < 0)
      throw Error("scene key '" + std::string(key) + "': negative dimension in shape " + shape_str());
    if (shape[i] > 0 && n > SIZE_MAX / std::size_t(shape[i]))
      throw Error("scene key '" + std::string(key) + "': shape " + shape_str() + " has too many values");
    n *= std::size_t(shape[i]);
  }
  if (n != count)
    throw Error("scene key '" + std::string(key) + "': shape " + shape_str() + " needs " + std::to_string(n) +
                " values, got " + std::to_string(count));
  if (count > 0 && !data) throw Error("scene key '" + std::string(key) + "': no data for " + std::to_string(n) + " values");
  auto it = arrays_.find(key);
  if (it == arrays_.end()) {
    // A sized scene's storage moves over without allocating (a map node
    // changes maps); any other key gets its storage now.
    if (auto spare = spare_.find(key); spare != spare_.end())
      it = arrays_.insert(spare_.extract(spare)).position;
    else
      it = arrays_.emplace(std::string(key), SceneArray{}).first;
  }
  // assign() keeps the storage when it is large enough; a key set from its
  // own storage (s.set(k, s.find(k)->data, s.find(k)->shape)) is left as it is.
  SceneArray& a = it->second;
  if (shape != a.shape.data()) a.shape.assign(shape, shape + rank);
  if (data != a.data.data()) a.data.assign(data, data + count);
}

const SceneArray* Scene::find(std::string_view key) const {
  auto it = arrays_.find(key);
  return it == arrays_.end() ? nullptr : &it->second;
}

void Scene::validate(const Config& c) const {
  // Presence, shape and finiteness of every key first, so that the checks
  // below read only well-shaped, finite arrays.
  for (const auto& k : observation_keys(c.arch)) {
    const SceneArray* a = find(k.key);
    std::int64_t want[3];
    const int rank = scene_dims(c, k.key, want);
    const bool ego_past = std::string_view(k.key) == "ego_agent_past";
    if (!a)
      throw Error(std::string("scene: missing key '") + k.key + "' (expected shape " +
                  io::shape_str(scene_shape(c, k.key)) + ")");
    bool ok = int(a->shape.size()) == rank && std::equal(a->shape.begin(), a->shape.end(), want);
    // ego_agent_past may carry more than x, y, cos, sin per step.
    if (!ok && ego_past) ok = a->shape.size() == 2 && a->shape[0] == want[0] && a->shape[1] >= 4;
    if (!ok)
      throw Error(std::string("scene: key '") + k.key + "' has shape " + io::shape_str(a->shape) + ", expected " +
                  io::shape_str(scene_shape(c, k.key)) + (ego_past ? " (or more than 4 features)" : ""));
    for (std::size_t i = 0; i < a->data.size(); ++i)
      if (!std::isfinite(a->data[i]))
        throw Error(std::string("scene: key '") + k.key + "' value " + std::to_string(a->data[i]) +
                    " at flat index " + std::to_string(i) + " is not finite");
  }
  // Values no real scene holds: positions absurdly far away, headings that
  // are not unit vectors, a speed-limit flag that is not a flag.
  for (const RowRule& r : kRowRules) {
    bool read = false;  // only the keys the architecture reads
    for (const auto& k : observation_keys(c.arch)) read = read || std::string_view(r.key) == k.key;
    if (!read) continue;
    const SceneArray& a = *find(r.key);
    const std::size_t nf = std::size_t(a.shape.back());
    const std::size_t kin = r.kinematic ? std::size_t(r.kinematic) : nf;
    for (std::size_t row = 0; row * nf < a.data.size(); ++row) {
      const float* f = &a.data[row * nf];
      if (std::fabs(f[0]) > kMaxPosition || std::fabs(f[1]) > kMaxPosition)
        throw Error("scene: " + row_name(r.key, a.shape, row) + ": position (x, y) = (" + num(f[0]) + ", " +
                    num(f[1]) + ") is more than " + num(kMaxPosition) + " m from the ego");
      if (!r.heading) continue;
      bool padding = true;
      for (std::size_t i = 0; i < kin; ++i) padding = padding && f[i] == 0.0f;
      const double norm = std::hypot(double(f[2]), double(f[3]));
      if (!padding && std::fabs(norm - 1.0) > kHeadingTolerance)
        throw Error("scene: " + row_name(r.key, a.shape, row) + ": heading (cos, sin) = (" + num(f[2]) + ", " +
                    num(f[3]) + ") has length " + num(norm) + ", expected 1 +- " + num(kHeadingTolerance));
    }
  }
  // Then every feature of every key, after the position rules so that a far
  // position keeps its own message.
  for (const auto& k : observation_keys(c.arch)) {
    const SceneArray& a = *find(k.key);
    const std::size_t nf = a.shape.empty() ? 1 : std::size_t(a.shape.back());
    for (std::size_t i = 0; i < a.data.size(); ++i)
      if (std::fabs(a.data[i]) > kMaxFeature)
        throw Error("scene: " + row_name(k.key, a.shape, i / nf) + "[" + std::to_string(i % nf) + "] = " +
                    num(a.data[i]) + ": expected |value| <= " + num(kMaxFeature) +
                    " (no position, offset, speed, size or flag is larger)");
  }
  const SceneArray& has = *find("lanes_has_speed_limit");
  for (std::size_t i = 0; i < has.data.size(); ++i)
    if (has.data[i] != 0.0f && has.data[i] != 1.0f)
      throw Error("scene: " + row_name("lanes_has_speed_limit", has.shape, i) + "[0] = " + num(has.data[i]) +
                  ", expected 0 or 1");
}

bool is_ignored_scene_key(std::string_view key) {
  // What DP's data processing writes besides the observations (and DFP's
  // ego_agent_past, which a DP model does not read).
  static constexpr std::string_view kIgnored[] = {
      "map_name",           "token", "ego_agent_future", "neighbor_agents_future", "route_lanes_speed_limit",
      "route_lanes_has_speed_limit", "ego_agent_past"};
  for (std::string_view k : kIgnored)
    if (k == key) return true;
  return false;
}

Scene Scene::from_npz(const std::string& path, const Config& c) {
  std::vector<std::string> skipped;
  io::TensorMap m = io::read_npz(path, &skipped, scene_read_limits(c));  // only the model's keys are decompressed
  auto reads = [&c](std::string_view key) {
    for (const auto& k : observation_keys(c.arch))
      if (key == k.key) return true;
    return false;
  };
  auto known = [&c] {
    std::string s;
    for (const auto& k : observation_keys(c.arch)) s += std::string(s.empty() ? "" : ", ") + k.key;
    return s;
  };
  std::vector<std::string> keys;
  for (const auto& [key, t] : m) keys.push_back(key);
  keys.insert(keys.end(), skipped.begin(), skipped.end());
  for (const std::string& key : keys)
    // Flow Planner reads no ego key: DP's ego_current_state is skipped.
    if (!reads(key) && !is_ignored_scene_key(key) && !(c.arch == Arch::fp && key == "ego_current_state"))
      throw Error(path + ": unknown scene key '" + key + "' (a " + arch_name(c.arch) + " model reads " + known() +
                  "; DP's map_name, token, futures and route speed limits are skipped)");
  Scene s(c);
  for (const auto& k : observation_keys(c.arch)) {
    auto it = m.find(k.key);
    if (it == m.end()) {
      if (std::find(skipped.begin(), skipped.end(), k.key) != skipped.end())
        throw Error(path + ": key '" + k.key + "' is not a numeric or bool array (expected float32 of shape " +
                    io::shape_str(scene_shape(c, k.key)) + ")");
      throw Error(path + ": missing key '" + k.key + "' (expected shape " + io::shape_str(scene_shape(c, k.key)) + ")");
    }
    const std::vector<float> v = it->second.to_f32();
    s.set(k.key, v, it->second.shape);
  }
  try {
    s.validate(c);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  return s;
}

Scene Scene::worst_case(const Config& c, std::uint64_t seed) {
  // A straight multi-lane road with traffic: every agent, object, lane and
  // route point valid, headings unit length, values in DP's ranges.
  std::uint64_t st = seed * 0x9E3779B97F4A7C15ull + 7;
  auto uni = [&st]() {
    st ^= st << 13, st ^= st >> 7, st ^= st << 17;
    return double(st >> 11) * (1.0 / 9007199254740992.0);
  };
  Scene s(c);
  const int T = c.time_len;
  if (c.arch != Arch::fp) {  // Flow Planner reads no ego key
    std::vector<float> ego(kEgoFeatures, 0.0f);
    ego[2] = 1.0f, ego[4] = 8.0f;
    s.set("ego_current_state", ego, {kEgoFeatures});
    std::vector<float> past(std::size_t(T) * 4, 0.0f);
    for (int t = 0; t < T; ++t) {
      past[std::size_t(t) * 4 + 0] = float(-0.8 * (T - 1 - t));
      past[std::size_t(t) * 4 + 2] = 1.0f;
    }
    s.set("ego_agent_past", past, {T, 4});
  }
  std::vector<float> ag(std::size_t(c.agent_num) * T * kAgentFeatures);
  for (int a = 0; a < c.agent_num; ++a) {
    const double x0 = -30 + 60 * uni(), y0 = -12 + 24 * uni(), v = 2 + 10 * uni(), h = 0.3 * (uni() - 0.5);
    for (int t = 0; t < T; ++t) {
      float* f = &ag[(std::size_t(a) * T + t) * kAgentFeatures];
      const double dt = -0.1 * (T - 1 - t);
      f[0] = float(x0 + v * std::cos(h) * dt), f[1] = float(y0 + v * std::sin(h) * dt);
      f[2] = float(std::cos(h)), f[3] = float(std::sin(h));
      f[4] = float(v * std::cos(h)), f[5] = float(v * std::sin(h));
      f[6] = 2.0f, f[7] = 4.5f;
      f[8 + a % 3] = 1.0f;
    }
  }
  s.set("neighbor_agents_past", ag, {c.agent_num, T, kAgentFeatures});
  std::vector<float> so(std::size_t(c.static_objects_num) * kStaticFeatures);
  for (int i = 0; i < c.static_objects_num; ++i) {
    float* f = &so[std::size_t(i) * kStaticFeatures];
    f[0] = float(5 + 40 * uni()), f[1] = float(-8 + 16 * uni()), f[2] = 1.0f, f[4] = 1.0f, f[5] = 1.0f;
    f[6 + i % 4] = 1.0f;
  }
  s.set("static_objects", so, {c.static_objects_num, kStaticFeatures});
  auto lanes = [&](int n, int len, double spacing) {
    std::vector<float> l(std::size_t(n) * len * kLaneFeatures);
    for (int i = 0; i < n; ++i)
      for (int p = 0; p < len; ++p) {
        float* f = &l[(std::size_t(i) * len + p) * kLaneFeatures];
        const double y = spacing * (i % 7 - 3), x = -20 + 80.0 * (i / 7) / std::max(1, n / 7) + 2.0 * p;
        f[0] = float(x), f[1] = float(y), f[2] = 2.0f, f[3] = 0.0f;
        f[4] = 0.0f, f[5] = 1.75f, f[6] = 0.0f, f[7] = -1.75f;
        f[8 + (i % 4)] = 1.0f;
      }
    return l;
  };
  s.set("lanes", lanes(c.lane_num, c.lane_len, 3.5), {c.lane_num, c.lane_len, kLaneFeatures});
  std::vector<float> sl(std::size_t(c.lane_num)), has(std::size_t(c.lane_num));
  for (int i = 0; i < c.lane_num; ++i) sl[std::size_t(i)] = 13.9f, has[std::size_t(i)] = float(i % 5 != 0);
  s.set("lanes_speed_limit", sl, {c.lane_num, 1});
  s.set("lanes_has_speed_limit", has, {c.lane_num, 1});
  s.set("route_lanes", lanes(c.route_num, c.route_len, 3.5), {c.route_num, c.route_len, kLaneFeatures});
  return s;
}

}  // namespace dfp
