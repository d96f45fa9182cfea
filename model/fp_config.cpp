// Flow Planner's .hydra/config.yaml -> Config (FLOW_PLANNER.md 8), on
// libyaml-cpp.
#include "model/fp_config.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <sstream>

#include <dfp/error.h>

namespace dfp {

namespace {

[[noreturn]] void fail(const std::string& msg) { throw Error(msg); }

}  // namespace

// ---------------------------------------------------------------------------
// .hydra/config.yaml

namespace {

using Path = std::vector<std::string>;

std::string join(const Path& p) {
  std::string s;
  for (const auto& k : p) s += (s.empty() ? "" : ".") + k;
  return s.empty() ? "<root>" : s;
}

Path split(const std::string& dotted) {
  Path p;
  std::string k;
  for (char ch : dotted) {
    if (ch == '.') {
      p.push_back(k);
      k.clear();
    } else {
      k += ch;
    }
  }
  p.push_back(k);
  return p;
}

// A resolved value: the node and where it really lives (an interpolation's
// relative keys are relative to their own place, not to the key that led
// there).
struct Found {
  YAML::Node node;
  Path at;
};

class Hydra {
 public:
  Hydra(const std::string& text, const std::string& name) : name_(name) {
    try {
      root_ = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      fail(name + ": not valid YAML: " + e.what());
    }
    if (!root_.IsMap()) fail(name + ": expected a mapping at the top (Hydra's composed config)");
  }

  bool has(const std::string& key) {
    try {
      find(split(key), 0);
      return true;
    } catch (const Missing&) {
      return false;
    }
  }
  YAML::Node node(const std::string& key) {
    try {
      return find(split(key), 0).node;
    } catch (const Missing& m) {
      fail(name_ + ": missing key '" + m.key + "'" + (m.key == key ? "" : " (needed by '" + key + "')"));
    }
  }
  std::string str(const std::string& key) {
    YAML::Node n = node(key);
    if (!n.IsScalar()) fail(name_ + ": '" + key + "' must be a string, got a " + kind(n));
    return n.Scalar();
  }
  std::string str_or(const std::string& key, const std::string& dflt) { return has(key) ? str(key) : dflt; }
  long integer(const std::string& key) {
    YAML::Node n = node(key);
    long v = 0;
    if (!n.IsScalar() || !YAML::convert<long>::decode(n, v))
      fail(name_ + ": '" + key + "' must be an integer, got " + shown(n));
    if (v < -2147483647L || v > 2147483647L) fail(name_ + ": '" + key + "' = " + std::to_string(v) + " does not fit a 32-bit integer");
    return v;
  }
  long integer_or(const std::string& key, long dflt) { return has(key) ? integer(key) : dflt; }
  double number(const std::string& key) {
    YAML::Node n = node(key);
    double v = 0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v)) fail(name_ + ": '" + key + "' must be a number, got " + shown(n));
    return v;
  }
  bool boolean(const std::string& key) {
    YAML::Node n = node(key);
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) fail(name_ + ": '" + key + "' must be true or false, got " + shown(n));
    return v;
  }
  std::vector<float> numbers(const std::string& key) {
    YAML::Node n = node(key);
    if (!n.IsSequence()) fail(name_ + ": '" + key + "' must be a list of numbers, got " + shown(n));
    std::vector<float> out;
    for (std::size_t i = 0; i < n.size(); ++i) {
      double v = 0;
      const YAML::Node& list = n;
      const YAML::Node e = resolve(list[i], split(key + "." + std::to_string(i)), 0).node;
      if (!e.IsScalar() || !YAML::convert<double>::decode(e, v))
        fail(name_ + ": '" + key + "[" + std::to_string(i) + "]' must be a number, got " + shown(e));
      out.push_back(float(v));
    }
    return out;
  }
  const std::string& name() const { return name_; }

 private:
  struct Missing {
    std::string key;
  };
  static constexpr int kMaxDepth = 32;

  static std::string kind(const YAML::Node& n) {
    return n.IsMap() ? "mapping" : n.IsSequence() ? "list" : n.IsNull() ? "null" : "scalar";
  }
  static std::string shown(const YAML::Node& n) {
    if (n.IsScalar()) return "'" + n.Scalar() + "'";
    return "a " + kind(n);
  }

  // yaml-cpp's Node::operator= writes into the node it refers to: every
  // step below rebinds with reset(), and lookups go through const nodes
  // (a non-const operator[] would insert the key).
  Found find(const Path& key, int depth) {
    if (depth > kMaxDepth) fail(name_ + ": '" + join(key) + "': interpolations nest deeper than 32 (a cycle?)");
    YAML::Node cur(root_);
    Path at;
    for (const std::string& k : key) {
      const Found r = resolve(cur, at, depth);
      cur.reset(r.node);
      at = r.at;
      const YAML::Node& here = cur;
      std::size_t i = 0;
      if (here.IsSequence()) {
        try {
          i = std::stoul(k);
        } catch (const std::exception&) {
          throw Missing{join(key)};
        }
        if (i >= here.size()) throw Missing{join(key)};
      } else if (!here.IsMap()) {
        throw Missing{join(key)};
      }
      // A missing key gives an invalid node, which reset() would not take.
      const YAML::Node child = here.IsMap() ? here[k] : here[i];
      if (!child.IsDefined()) throw Missing{join(key)};
      cur.reset(child);
      at.push_back(k);
    }
    return resolve(cur, at, depth);
  }

  // The target of one interpolation `body` (the text between "${" and "}")
  // written at `at`.
  Found target(const std::string& body, const Path& at, int depth) {
    if (body.find(':') != std::string::npos)
      fail(name_ + ": '" + join(at) + "' needs the resolver '${" + body + "}', which the exporter does not evaluate");
    if (body.empty()) fail(name_ + ": '" + join(at) + "': empty interpolation '${}'");
    Path key;
    if (body[0] == '.') {
      std::size_t dots = 0;
      while (dots < body.size() && body[dots] == '.') ++dots;
      // One dot: the node that contains `at`; each further dot one level up.
      if (dots > at.size())
        fail(name_ + ": '" + join(at) + "': '${" + body + "}' goes above the top of the config");
      key.assign(at.begin(), at.end() - std::ptrdiff_t(dots));
      if (dots < body.size()) {
        const Path rest = split(body.substr(dots));
        key.insert(key.end(), rest.begin(), rest.end());
      }
    } else {
      key = split(body);
    }
    for (const std::string& k : key)
      if (k.empty()) fail(name_ + ": '" + join(at) + "': malformed interpolation '${" + body + "}'");
    try {
      return find(key, depth + 1);
    } catch (const Missing& m) {
      fail(name_ + ": '" + join(at) + "' = '${" + body + "}': no key '" + m.key + "'");
    }
  }

  // A scalar that is one interpolation becomes its target; one with
  // interpolations inside text becomes the text with each replaced.
  Found resolve(const YAML::Node& n, const Path& at, int depth) {
    if (!n.IsScalar()) return {n, at};
    const std::string& s = n.Scalar();
    const std::size_t open = s.find("${");
    if (open == std::string::npos) return {n, at};
    if (depth > kMaxDepth) fail(name_ + ": '" + join(at) + "': interpolations nest deeper than 32 (a cycle?)");
    if (open == 0 && s.back() == '}' && s.find("${", 2) == std::string::npos && s.find('}') == s.size() - 1)
      return target(s.substr(2, s.size() - 3), at, depth);
    std::string out;
    std::size_t pos = 0;
    while (pos < s.size()) {
      const std::size_t o = s.find("${", pos);
      if (o == std::string::npos) {
        out += s.substr(pos);
        break;
      }
      const std::size_t c = s.find('}', o);
      if (c == std::string::npos) fail(name_ + ": '" + join(at) + "': unterminated interpolation in '" + s + "'");
      out += s.substr(pos, o - pos);
      const Found t = target(s.substr(o + 2, c - o - 2), at, depth);
      if (!t.node.IsScalar())
        fail(name_ + ": '" + join(at) + "': '${" + s.substr(o + 2, c - o - 2) + "}' is a " + kind(t.node) +
             ", which cannot be part of a string");
      out += t.node.Scalar();
      pos = c + 1;
    }
    return {YAML::Node(out), at};
  }

  std::string name_;
  YAML::Node root_;
};

int size_of(Hydra& h, const std::string& key) { return int(h.integer(key)); }

void expect_equal(Hydra& h, const std::string& key, long got, long want, const std::string& what) {
  if (got != want)
    fail(h.name() + ": " + key + " = " + std::to_string(got) + ", expected " + std::to_string(want) + " (" + what + ")");
}

Normalizer normalizer(Hydra& h, const std::string& key, int features) {
  Normalizer n;
  n.mean = h.numbers(key + ".mean");
  n.std = h.numbers(key + ".std");
  if (int(n.mean.size()) != features || int(n.std.size()) != features)
    fail(h.name() + ": " + key + " has " + std::to_string(n.mean.size()) + " means and " + std::to_string(n.std.size()) +
         " stds, expected " + std::to_string(features) + " of each");
  return n;
}

}  // namespace

Config parse_fp_config(const std::string& text, const std::string& name, const FpConfigOptions& options) {
  Hydra h(text, name);
  Config c = default_config(Arch::fp);
  const std::string m = "model.", enc = "model.model_encoder.", dec = "model.model_decoder.";

  // What the runtime implements, else an error with the numbers.
  const long pred = h.integer_or(m + "neighbor_pred_num", 0);
  if (pred != 0) fail(name + ": model.neighbor_pred_num = " + std::to_string(pred) + ", expected 0 (no predicted neighbours)");
  const std::string type = h.str_or(m + "model_type", "x_start");
  if (type != "x_start") fail(name + ": model.model_type = '" + type + "', expected 'x_start' (x1 prediction)");
  const std::string sched = h.str(m + "flow_ode.path.scheduler._target_");
  if (sched != "flow_matching.path.scheduler.CondOTScheduler")
    fail(name + ": model.flow_ode.path.scheduler._target_ = '" + sched +
         "', expected 'flow_matching.path.scheduler.CondOTScheduler' (x_t = t x1 + (1 - t) x0)");
  if (h.boolean(enc + "with_ego_history")) fail(name + ": model.model_encoder.with_ego_history = true, expected false");
  if (!h.has(dec + "enable_attn_dist") || !h.boolean(dec + "enable_attn_dist"))
    fail(name + ": model.model_decoder.enable_attn_dist is not true, expected true (the distance-biased attention)");
  const std::string pe = h.str_or(dec + "act_pe_type", "learnable");
  if (pe != "fixed_sin") fail(name + ": model.model_decoder.act_pe_type = '" + pe + "', expected 'fixed_sin'");

  // Sizes (FLOW_PLANNER.md 1).
  c.agent_num = size_of(h, m + "neighbor_num");
  c.static_objects_num = size_of(h, m + "static_num");
  c.lane_num = size_of(h, m + "lane_num");
  expect_equal(h, enc + "neighbor_agent_num", h.integer_or(enc + "neighbor_agent_num", 32), c.agent_num, "model.neighbor_num");
  expect_equal(h, enc + "static_objects_num", h.integer_or(enc + "static_objects_num", 5), c.static_objects_num, "model.static_num");
  expect_equal(h, enc + "lane_num", h.integer_or(enc + "lane_num", 70), c.lane_num, "model.lane_num");
  expect_equal(h, enc + "lane_dim", h.integer_or(enc + "lane_dim", 12), kLaneFeatures, "the lane features");
  c.time_len = size_of(h, enc + "neighbor_encoder.past_time_len");
  c.lane_len = size_of(h, enc + "lane_encoder.lane_points_num");
  c.route_num = size_of(h, enc + "route_encoder.route_num");
  c.route_len = size_of(h, enc + "route_encoder.route_points_num");
  expect_equal(h, enc + "static_encoder.static_objects_state_dim", h.integer(enc + "static_encoder.static_objects_state_dim"),
               kStaticFeatures, "the static object features");
  c.encoder_dim = size_of(h, enc + "encoder_hidden_dim");
  c.agent_mixer_depth = int(h.integer_or(enc + "neighbor_encoder.layer_num", 3));
  c.agent_mixer_tokens = int(h.integer_or(enc + "neighbor_encoder.tokens_mlp_dim", 64));
  c.agent_mixer_channels = int(h.integer_or(enc + "neighbor_encoder.channels_mlp_dim", 128));
  c.lane_mixer_depth = int(h.integer_or(enc + "lane_encoder.layer_num", 3));
  c.lane_mixer_tokens = int(h.integer_or(enc + "lane_encoder.tokens_mlp_dim", 64));
  c.lane_mixer_channels = int(h.integer_or(enc + "lane_encoder.channels_mlp_dim", 128));
  c.route_mixer_tokens = int(h.integer_or(enc + "route_encoder.tokens_mlp_dim", 32));
  c.route_mixer_channels = int(h.integer_or(enc + "route_encoder.channels_mlp_dim", 64));
  c.hidden_dim = size_of(h, dec + "hidden_dim");
  c.decoder_depth = size_of(h, dec + "depth");
  c.num_heads = int(h.integer_or(dec + "heads", 6));
  for (const char* sub : {"neighbor_encoder", "static_encoder", "lane_encoder"})
    expect_equal(h, enc + sub + ".hidden_dim", h.integer_or(enc + sub + ".hidden_dim", 192), c.encoder_dim,
                 "model.model_encoder.encoder_hidden_dim: the sub-encoders' tokens take pos_emb of width E");
  expect_equal(h, enc + "route_encoder.hidden_dim", h.integer_or(enc + "route_encoder.hidden_dim", 192), c.hidden_dim,
               "model.model_decoder.hidden_dim: the route condition is added to the time embedding");
  expect_equal(h, dec + "agents_hidden_dim", h.integer_or(dec + "agents_hidden_dim", 192), c.encoder_dim,
               "model.model_encoder.encoder_hidden_dim");
  expect_equal(h, dec + "lane_hidden_dim", h.integer_or(dec + "lane_hidden_dim", 192), c.encoder_dim,
               "model.model_encoder.encoder_hidden_dim");
  if (h.has(dec + "t_embedder.hidden_size"))
    expect_equal(h, dec + "t_embedder.hidden_size", h.integer(dec + "t_embedder.hidden_size"), c.hidden_dim,
                 "model.model_decoder.hidden_dim");
  c.future_len = size_of(h, m + "future_len");
  c.action_len = size_of(h, m + "action_len");
  c.action_overlap = size_of(h, m + "action_overlap");
  expect_equal(h, m + "state_dim", h.integer_or(m + "state_dim", 4), 4, "x, y, cos, sin");
  // Before the divisibility test (fuzz_fp_config: heads = 0 divided by zero);
  // Config::validate bounds every size later.
  if (c.num_heads < 1)
    fail(name + ": model.model_decoder.heads = " + std::to_string(c.num_heads) + ": expected at least 1");
  if (c.hidden_dim % c.num_heads != 0)
    fail(name + ": model.model_decoder.hidden_dim = " + std::to_string(c.hidden_dim) +
         " is not divisible by model.model_decoder.heads = " + std::to_string(c.num_heads));

  // Sampler (FLOW_PLANNER.md 5).
  SamplerDefaults& s = c.sampler;
  s.steps = int(h.integer(m + "flow_ode.sample_steps"));
  const std::string method = h.str(m + "flow_ode.sample_method");
  if (method == "midpoint")
    s.ode_method = OdeMethod::midpoint;
  else if (method == "euler")
    s.ode_method = OdeMethod::euler;
  else
    fail(name + ": model.flow_ode.sample_method = '" + method + "', expected 'midpoint' or 'euler'");
  s.init_noise_std = float(h.number(m + "flow_ode.sample_temperature"));
  s.cfg_weight = float(h.number(m + "flow_ode.cfg_weight"));
  const std::string assemble = h.str_or(m + "assemble_method", "linear");
  if (assemble == "average")
    s.assembly = Assembly::average;
  else if (assemble == "linear")
    s.assembly = Assembly::linear;
  else
    fail(name + ": model.assemble_method = '" + assemble + "', expected 'average' or 'linear'");
  const std::string cfg = h.str(m + "cfg_type");
  if (cfg == "neighbors")
    s.cfg_drop = CfgDrop::neighbors;
  else if (cfg == "lanes")
    s.cfg_drop = CfgDrop::lanes;
  else
    fail(name + ": model.cfg_type = '" + cfg + "', expected 'neighbors' or 'lanes'");
  s.cfg_neighbor_num = int(h.integer(m + "cfg_neighbor_num"));
  s.obs_normalized = options.obs_normalized;

  // Normalisers.
  const std::string ns = "normalization_stats.";
  c.observation_normalizer.clear();
  c.observation_normalizer["neighbor_agents_past"] = normalizer(h, ns + "neighbor_past", kAgentFeatures);
  c.observation_normalizer["static_objects"] = normalizer(h, ns + "map_objects", kStaticFeatures);
  c.observation_normalizer["lanes"] = normalizer(h, ns + "lanes", kLaneFeatures);
  c.observation_normalizer["lanes_speed_limit"] = normalizer(h, ns + "lanes_speedlimit", 1);
  c.observation_normalizer["route_lanes"] = normalizer(h, ns + "routes", kLaneFeatures);
  const std::string down = h.str("data.dataset.train.future_downsampling_method");
  c.state_normalizer.assign(1, normalizer(h, ns + "ego." + down, 4));

  try {
    c.validate();
  } catch (const Error& e) {
    fail(name + ": " + e.what());
  }
  return c;
}

Config read_fp_config(const std::string& path, const FpConfigOptions& options) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path + ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_fp_config(ss.str(), path, options);
}

}  // namespace dfp
