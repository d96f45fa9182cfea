#include "model/config.h"

#include <climits>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string_view>

#include <dfp/error.h>
#include "model/io/json.h"
#include "model/values.h"

namespace dfp {

const char* arch_name(Arch a) { return a == Arch::dfp ? "dfp" : a == Arch::dp ? "dp" : "fp"; }

namespace {

[[noreturn]] void fail(const std::string& msg) { throw Error(msg); }

constexpr SizeField kSizes[] = {
#define DFP_SIZE(name, dflt, min, max, arch, sig, sig_add) {#name, &Config::name, dflt, min, max, SizeArch::arch, sig, sig_add},
#include <dfp/sizes.inc>
};

// Flow Planner: the chunks tile the 80 future points (FLOW_PLANNER.md 1).
void check_fp_sizes(const Config& c) {
  if (c.future_len != kFpFutureLen)
    fail("future_len = " + std::to_string(c.future_len) + ": expected " + std::to_string(kFpFutureLen) +
         " (Flow Planner's encoder counts its chunk tokens with the code default 80)");
  if (c.action_overlap >= c.action_len)
    fail("action_overlap = " + std::to_string(c.action_overlap) + ": expected 0 .. action_len - 1 = " +
         std::to_string(c.action_len - 1));
  const int stride = c.action_len - c.action_overlap;
  if (c.future_len < c.action_len || (c.future_len - c.action_overlap) % stride != 0)
    fail("future_len = " + std::to_string(c.future_len) + " does not divide into chunks: (future_len - action_overlap) = " +
         std::to_string(c.future_len - c.action_overlap) + " is not a positive multiple of action_len - action_overlap = " +
         std::to_string(stride));
  if (c.sampler.cfg_neighbor_num < 0 || c.sampler.cfg_neighbor_num > 1024)
    fail("cfg_neighbor_num = " + std::to_string(c.sampler.cfg_neighbor_num) + ": expected 0 .. 1024");
}

// The sizes part of Config::validate(), which parse_args_json also runs before
// it sizes anything (the state normalisers) by them. Every size is bounded
// first, so the products and relations below cannot overflow int.
void check_sizes(const Config& c) {
  for (const SizeField& f : kSizes) {
    const int v = c.*f.member;
    if (v < f.min || v > f.max)
      fail(std::string("size ") + f.name + " = " + std::to_string(v) + ": expected " + std::to_string(f.min) + " .. " +
           std::to_string(f.max));
  }
#define DFP_SIZE_PRODUCT(a, b, max, what)                                                                 \
  if (std::int64_t(c.a) * c.b > (max))                                                                    \
    fail(#a " * " #b " = " + std::to_string(std::int64_t(c.a) * c.b) + ": expected at most " #max " " what);
#include <dfp/sizes.inc>
  if (c.hidden_dim % c.num_heads != 0)
    fail("hidden_dim = " + std::to_string(c.hidden_dim) + " is not divisible by num_heads = " + std::to_string(c.num_heads));
  if (c.arch == Arch::dfp) {
    if (c.chunk_stride > c.chunk_len)
      fail("chunk_stride = " + std::to_string(c.chunk_stride) + ": expected 1 .. chunk_len = " + std::to_string(c.chunk_len));
    if (c.history_len % c.chunk_len != 0)
      fail("history_len = " + std::to_string(c.history_len) + " does not divide into chunks of chunk_len = " +
           std::to_string(c.chunk_len));
    if (c.history_len >= c.time_len)
      fail("history_len = " + std::to_string(c.history_len) + " needs time_len >= " + std::to_string(c.history_len + 1) +
           ", got time_len = " + std::to_string(c.time_len));
    if (c.future_len < c.chunk_len || (c.future_len - c.chunk_len) % c.chunk_stride != 0)
      fail("future_len = " + std::to_string(c.future_len) + " does not divide into chunks: (future_len - chunk_len) = " +
           std::to_string(c.future_len - c.chunk_len) + " is not a non-negative multiple of chunk_stride = " +
           std::to_string(c.chunk_stride));
  } else if (c.arch == Arch::fp) {
    check_fp_sizes(c);
  } else {
    if (c.predicted_neighbor_num > c.agent_num)
      fail("predicted_neighbor_num = " + std::to_string(c.predicted_neighbor_num) + ": expected 0 .. agent_num = " +
           std::to_string(c.agent_num));
  }
}

}  // namespace

void Config::validate() const {
  check_sizes(*this);
  if (const std::uint64_t bytes = weight_bytes(*this); bytes > kMaxWeightBytes)
    fail("the weights of these sizes need " + std::to_string(bytes) + " bytes: expected at most " +
         std::to_string(kMaxWeightBytes) + " (a model file is one FlatBuffers buffer, under 2 GiB)");
  if (arch != Arch::dp) {
    if (state_normalizer.size() != 1)
      fail(std::string(arch_name(arch)) + ": expected 1 state normaliser (ego), got " +
           std::to_string(state_normalizer.size()));
  } else {
    if (int(state_normalizer.size()) != dp_agents())
      fail("dp: expected " + std::to_string(dp_agents()) + " state normalisers (1 + predicted_neighbor_num), got " +
           std::to_string(state_normalizer.size()));
  }
  for (std::size_t i = 0; i < state_normalizer.size(); ++i)
    if (state_normalizer[i].mean.size() != 4 || state_normalizer[i].std.size() != 4)
      fail("state_normalizer[" + std::to_string(i) + "]: expected 4 values (x, y, cos, sin)");
  for (auto& [key, n] : observation_normalizer)
    for (float s : n.std)
      if (!(s > 0.0f)) fail("observation_normalizer." + key + ".std: expected every value > 0, got " + std::to_string(s));
  for (auto& n : state_normalizer)
    for (float s : n.std)
      if (!(s > 0.0f)) fail("state_normalizer.std: expected every value > 0, got " + std::to_string(s));
  if (sampler.steps < 1 || sampler.steps > kMaxSteps)
    fail("diffusion_steps = " + std::to_string(sampler.steps) + ": expected 1 .. " + std::to_string(kMaxSteps));
  // Non-finite statistics or sampler values would plan NaN trajectories
  // without an error (a model file carries them all).
  auto finite = [](const std::vector<float>& v, const std::string& what) {
    for (float x : v)
      if (!std::isfinite(x)) fail(what + ": expected finite values, got " + std::to_string(x));
  };
  for (auto& [key, n] : observation_normalizer) {
    finite(n.mean, "observation_normalizer." + key + ".mean");
    finite(n.std, "observation_normalizer." + key + ".std");
  }
  for (std::size_t i = 0; i < state_normalizer.size(); ++i) {
    finite(state_normalizer[i].mean, "state_normalizer[" + std::to_string(i) + "].mean");
    finite(state_normalizer[i].std, "state_normalizer[" + std::to_string(i) + "].std");
  }
  if (!std::isfinite(sampler.cfg_weight) || !std::isfinite(sampler.history_anneal_beta))
    fail("sampler: cfg_weight = " + std::to_string(sampler.cfg_weight) + ", history_anneal_beta = " +
         std::to_string(sampler.history_anneal_beta) + ": expected finite numbers");
  if (!(std::isfinite(sampler.init_noise_std) && sampler.init_noise_std >= 0.0f))
    fail("sampler: init_noise_std = " + std::to_string(sampler.init_noise_std) + ": expected a finite number >= 0");
  // Finite is not enough: 1e-38 as a std or -1e30 as beta plan garbage.
  for (auto& [key, n] : observation_normalizer) {
    check_values(n.mean.data(), n.mean.size(), kMaxAbsNormalizerMean, ("observation_normalizer." + key + ".mean").c_str());
    check_values(n.std.data(), n.std.size(), kNormalizerStd, ("observation_normalizer." + key + ".std").c_str());
  }
  for (std::size_t i = 0; i < state_normalizer.size(); ++i) {
    const std::string s = "state_normalizer[" + std::to_string(i) + "]";
    check_values(state_normalizer[i].mean.data(), 4, kMaxAbsNormalizerMean, (s + ".mean").c_str());
    check_values(state_normalizer[i].std.data(), 4, kNormalizerStd, (s + ".std").c_str());
  }
  check_sampler(sampler.cfg_weight, sampler.history_anneal_beta, sampler.init_noise_std, "sampler");
  if (!(sampler.t_0 > 0.0 && sampler.t_0 < sampler.t_max && sampler.t_max <= 1.0))
    fail("sampler: t_0 = " + std::to_string(sampler.t_0) + ", t_max = " + std::to_string(sampler.t_max) +
         ": expected 0 < t_0 < t_max <= 1 (DPM-Solver's times)");
}

std::string Config::signature() const {
  std::string s = arch_name(arch);
  for (const SizeField& f : kSizes)
    if (f.used_by(arch)) s += f.sig + std::to_string(this->*f.member + f.sig_add);
  return s;
}

StaticTable<SizeField> size_fields() { return {kSizes, std::size(kSizes)}; }

const SizeField* find_size(std::string_view name) {
  for (const SizeField& f : kSizes)
    if (name == f.name) return &f;
  return nullptr;
}

ObservationKeys observation_keys(Arch a) {
  // Flow Planner reads no ego key (the current state is not a token).
  static constexpr ObservationKey fp[] = {
      {"neighbor_agents_past", kAgentFeatures, true}, {"static_objects", kStaticFeatures, true},
      {"lanes", kLaneFeatures, true},                 {"lanes_speed_limit", 1, true},
      {"lanes_has_speed_limit", 1, false},            {"route_lanes", kLaneFeatures, true},
  };
  if (a == Arch::fp) return ObservationKeys{fp, std::size(fp)};
  static constexpr ObservationKey k[] = {
      {"ego_current_state", kEgoFeatures, true}, {"neighbor_agents_past", kAgentFeatures, true},
      {"static_objects", kStaticFeatures, true}, {"lanes", kLaneFeatures, true},
      {"lanes_speed_limit", 1, true},            {"lanes_has_speed_limit", 1, false},
      {"route_lanes", kLaneFeatures, true},      {"ego_agent_past", 4, false},  // DFP only: last
  };
  return ObservationKeys{k, a == Arch::dfp ? std::size(k) : std::size(k) - 1};
}

namespace {

using nlohmann::json;

int get_int(const json& j, const char* key, const std::string& name) {
  auto it = j.find(key);
  if (it == j.end()) fail(name + ": missing size '" + key + "' (expected an integer)");
  if (!it->is_number_integer()) fail(name + ": '" + key + "' must be an integer, got " + it->dump());
  // get<int>() would silently wrap 4294967312 to 16.
  if (it->is_number_unsigned() ? it->get<std::uint64_t>() > std::uint64_t(INT_MAX)
                               : it->get<std::int64_t>() < INT_MIN || it->get<std::int64_t>() > INT_MAX)
    fail(name + ": '" + key + "' = " + it->dump() + " does not fit a 32-bit integer");
  return it->get<int>();
}

int get_int_or(const json& j, const char* key, int dflt, const std::string& name) {
  return j.contains(key) ? get_int(j, key, name) : dflt;
}

double get_num_or(const json& j, const char* key, double dflt, const std::string& name) {
  auto it = j.find(key);
  if (it == j.end()) return dflt;
  if (!it->is_number()) fail(name + ": '" + key + "' must be a number, got " + it->dump());
  return it->get<double>();
}

// Flattens nested lists of numbers (the normaliser statistics come as [4],
// [1][1][4] or [P][1][4]).
void flatten(const json& j, std::vector<float>& out, const std::string& what) {
  if (j.is_number()) {
    out.push_back(j.get<float>());
  } else if (j.is_array()) {
    for (auto& e : j) flatten(e, out, what);
  } else {
    fail(what + ": expected numbers, got " + j.dump());
  }
}

Normalizer read_normalizer(const json& j, const std::string& what) {
  if (!j.is_object() || !j.contains("mean") || !j.contains("std"))
    fail(what + ": expected an object with 'mean' and 'std'");
  Normalizer n;
  flatten(j["mean"], n.mean, what + ".mean");
  flatten(j["std"], n.std, what + ".std");
  if (n.mean.size() != n.std.size())
    fail(what + ": mean has " + std::to_string(n.mean.size()) + " values, std has " + std::to_string(n.std.size()));
  return n;
}

}  // namespace

Config parse_args_json(const std::string& text, const std::string& name) {
  json j;
  try {
    // DP's args.json nests 5 deep. Without a bound, a deep one overflows the
    // stack in flatten() or when an error message dumps it. A key given twice
    // is an error, not the last value silently.
    j = io::parse_json(text.data(), text.data() + text.size(), name, "JSON", 64);
  } catch (const json::exception& e) {
    fail(name + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) fail(name + ": expected a JSON object of training arguments");
  Config c;
  std::string arch = "dp";
  if (j.contains("architecture")) {
    if (!j["architecture"].is_string()) fail(name + ": 'architecture' must be a string");
    arch = j["architecture"].get<std::string>();
  }
  if (arch == "dfp")
    c.arch = Arch::dfp;
  else if (arch == "dp")
    c.arch = Arch::dp;
  else if (arch == "fp")
    fail(name + ": architecture 'fp' (Flow Planner) takes its sizes from the run's .hydra/config.yaml, not an "
                "args.json (dfp-export --config config.yaml)");
  else
    fail(name + ": unknown architecture '" + arch + "' (expected 'dfp' or 'dp')");

  if (j.contains("diffusion_model_type")) {
    auto t = j["diffusion_model_type"];
    if (!t.is_string() || t.get<std::string>() != "x_start")
      fail(name + ": diffusion_model_type = " + t.dump() + ", expected \"x_start\"");
  }
  for (const SizeField& f : kSizes) {
    if (f.used_by(c.arch))
      c.*f.member = f.arch == SizeArch::dfp ? get_int_or(j, f.name, f.dflt, name) : get_int(j, f.name, name);
    else if (f.arch == SizeArch::dp)
      c.*f.member = 0;  // a DFP model has no predicted neighbours
  }
  if (c.arch == Arch::dfp && !j.contains("chunk_stride")) c.chunk_stride = c.chunk_len;
  const std::pair<const char*, int> dims[] = {
      {"agent_state_dim", kAgentFeatures}, {"static_objects_state_dim", kStaticFeatures},
      {"lane_state_dim", kLaneFeatures},   {"route_state_dim", kLaneFeatures}};
  for (auto& [key, want] : dims)
    if (j.contains(key) && get_int(j, key, name) != want)
      fail(name + ": " + key + " = " + std::to_string(get_int(j, key, name)) + ", expected " + std::to_string(want));
  if (c.arch == Arch::dfp) {
    c.sampler.cfg_weight = float(get_num_or(j, "cfg_weight", 0.2, name));
    c.sampler.history_anneal_beta = float(get_num_or(j, "history_anneal_beta", 2.0, name));
  }
  c.sampler.steps = get_int_or(j, "diffusion_steps", 10, name);
  c.sampler.init_noise_std = float(get_num_or(j, "init_noise_std", 0.5, name));

  // Sizes first: the state normalisers below are counted by them.
  try {
    check_sizes(c);
  } catch (const Error& e) {
    fail(name + ": " + e.what());
  }
  if (!j.contains("state_normalizer")) fail(name + ": missing 'state_normalizer' (expected mean/std of x, y, cos, sin)");
  Normalizer s = read_normalizer(j["state_normalizer"], name + ": state_normalizer");
  const std::size_t agents = c.arch == Arch::dfp ? 1 : std::size_t(c.dp_agents());
  if (s.mean.size() == 4) {
    c.state_normalizer.assign(agents, s);
  } else if (s.mean.size() == 4 * agents) {
    for (std::size_t p = 0; p < agents; ++p)
      c.state_normalizer.push_back(Normalizer{{s.mean.begin() + 4 * p, s.mean.begin() + 4 * p + 4},
                                              {s.std.begin() + 4 * p, s.std.begin() + 4 * p + 4}});
  } else {
    fail(name + ": state_normalizer has " + std::to_string(s.mean.size()) + " values, expected 4 or " +
         std::to_string(4 * agents) + " (" + std::to_string(agents) + " agents x 4)");
  }

  if (j.contains("observation_normalizer")) {
    const json& o = j["observation_normalizer"];
    if (!o.is_object()) fail(name + ": observation_normalizer must be an object");
    for (const auto& k : observation_keys(c.arch)) {
      if (!k.normalized || !o.contains(k.key)) continue;
      Normalizer n = read_normalizer(o[k.key], name + ": observation_normalizer." + k.key);
      if (int(n.mean.size()) != k.features)
        fail(name + ": observation_normalizer." + k.key + " has " + std::to_string(n.mean.size()) +
             " values, expected " + std::to_string(k.features));
      c.observation_normalizer[k.key] = std::move(n);
    }
  }
  try {
    c.validate();
  } catch (const Error& e) {
    fail(name + ": " + e.what());
  }
  return c;
}

Config read_args_json(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(path + ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_args_json(ss.str(), path);
}

std::uint64_t weight_bytes(const Config& c) {
  std::uint64_t bytes = 0;
  for (const TensorSpec& t : expected_tensors(c)) {
    std::uint64_t n = 4;
    for (std::int64_t d : t.shape) n *= std::uint64_t(d);
    bytes += n;
  }
  return bytes;
}

Config default_config(Arch a) {
  Config c;
  c.arch = a;
  if (a == Arch::dfp) c.predicted_neighbor_num = 0;
  if (a == Arch::fp) {
    c.hidden_dim = 256, c.num_heads = 8, c.decoder_depth = 4;
    c.sampler.steps = 4;
    c.sampler.cfg_weight = 1.8f;
    c.sampler.init_noise_std = 1.0f;
  }
  return c;
}

}  // namespace dfp
